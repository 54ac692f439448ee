"""The adaptation's push test (``controller::freeze``): a push below the fixed freeze level,
on a machine whose reference moves, is no longer learnt as friction and offsets once the model's
error has been learnt (docs/estimation.md, "A push below the freeze level")."""

from __future__ import annotations

import numpy as np
import pytest

from stewart.scenario import load_scenario
from stewart.simulate import run

STIFFNESS = 500.0  # N/m, paper-1khz's impedance along x


def _pushed(method: str, force: float, push_level: float | None, start: float = 5.0):
    """paper-1khz (its 5 % friction mismatch) with a step of `force` along x for 4 s from
    `start` (mid-stroke on the z sine: the legs move), instead of its push."""
    sc = load_scenario("paper-1khz").set("estimator.method", method)
    sc = sc.set("duration", start + 10.0)
    sc = sc.set("wrench", [{"start": start, "end": start + 4.0, "value": [force, 0, 0, 0, 0, 0]}])
    if push_level is not None:
        sc = sc.set("estimator.adaptation.push_level", push_level)
    res = run(sc)
    t = res.column("time_s")
    dx = res.column("true_x_m") - res.column("ref_x_m")
    at_end = float(dx[(t > start + 3.8) & (t < start + 4.0)].mean())
    after = float(np.abs(dx[(t > start + 8.0) & (t < start + 9.0)]).max())
    return at_end, after


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_regression_a_push_below_the_freeze_level_was_learnt_away(method):
    # 25 N, below the 30 N freeze level: the adaptation fitted it as per-leg offsets within
    # two seconds (x at the push's end 15-16 mm of the 50 the admittance says, at 6 s 18 mm),
    # and after the release what it had learnt read as a push the other way (9-26 mm).
    expected = 25.0 / STIFFNESS
    at_end, after = _pushed(method, 25.0, None)
    assert at_end == pytest.approx(expected, rel=0.03)
    assert after < 1e-3
    # The same run without the push test: the bug, so that this test can fail.
    old_end, _ = _pushed(method, 25.0, 0.0)
    assert old_end < 0.5 * expected


def test_a_push_at_the_contact_level_s_scale_is_held_too():
    # 15 N, 1.5 times the 10 N contact level, with the paper method.
    at_end, after = _pushed("paper", 15.0, None)
    assert at_end == pytest.approx(15.0 / STIFFNESS, rel=0.03)
    assert after < 1e-3


def test_a_push_above_the_freeze_level_reads_as_before():
    # 40 N: the fixed level held it before the push test, and still does.
    new, _ = _pushed("paper", 40.0, None)
    old, _ = _pushed("paper", 40.0, 0.0)
    assert new == pytest.approx(40.0 / STIFFNESS, rel=0.03)
    assert new == pytest.approx(old, abs=2e-3)


def test_regression_a_push_longer_than_the_hold_was_held_again_at_its_release():
    # 25 N for 35 s: the push test holds it 20 s (two windows), then takes it for the residual
    # and the adaptation learns it. Its release is a step the other way: before the fix it was
    # held as a new push for another 20 s, the learnt push reading as a phantom the other way
    # (x -39 mm 10 s after the release; without the push test -16 mm).
    sc = load_scenario("paper-1khz").set("duration", 50.0)
    sc = sc.set("wrench", [{"start": 5.0, "end": 40.0, "value": [25.0, 0, 0, 0, 0, 0]}])
    res = run(sc)
    t = res.column("time_s")
    dx = res.column("true_x_m") - res.column("ref_x_m")
    held = float(dx[(t > 24.0) & (t < 25.0)].mean())
    assert held == pytest.approx(25.0 / STIFFNESS, rel=0.03)
    after = float(np.abs(dx[(t > 49.0) & (t < 50.0)]).max())
    assert after < 0.02, after
