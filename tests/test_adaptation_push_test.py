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


def test_regression_a_push_longer_than_the_hold_was_learnt_as_friction_and_left_a_phantom():
    # 25 N for 35 s: the push test holds it 20 s (two windows), then takes it for a static
    # load, with the tare: the platform goes back to its reference while it lasts, and its
    # release is learnt as that load's end. Before, the push was handed to the adaptation (on
    # the sixth hostile review's MuJoCo plant its viscous terms went to +-350 N s/m and the
    # platform swung at 1 Hz by 100-260 mrad), and its release read as a push the other way
    # (here -39 mm for 20 s; without the push test -16 mm 10 s after it).
    sc = load_scenario("paper-1khz").set("duration", 50.0)
    sc = sc.set("wrench", [{"start": 5.0, "end": 40.0, "value": [25.0, 0, 0, 0, 0, 0]}])
    res = run(sc)
    t = res.column("time_s")
    dx = res.column("true_x_m") - res.column("ref_x_m")
    held = float(dx[(t > 24.0) & (t < 25.0)].mean())
    assert held == pytest.approx(25.0 / STIFFNESS, rel=0.03)
    accepted = float(np.abs(dx[(t > 30.0) & (t < 39.0)]).max())
    assert accepted < 2e-3, accepted
    after = float(np.abs(dx[(t > 42.0) & (t < 50.0)]).max())
    assert after < 2e-3, after


def _paper_1khz_with(reference: dict, friction: float, pushes: list) -> object:
    sc = load_scenario("paper-1khz").set("reference", reference).set("wrench", pushes)
    return sc.set("mismatch.friction_scale", friction)


def test_regression_the_push_test_was_off_while_a_leg_the_motion_hardly_uses_crawled():
    # A y sine (5 cm, 0.125 Hz): two legs hardly move along y, and the test counted any leg
    # slower than its reversal rate as reversing, so it never acted (the sixth hostile review:
    # 25 N along x read 40.5 of 50 mm, as without the push test). Now a leg reverses only
    # after it has moved at that rate.
    y_sine = {"y": {"kind": "sine", "offset": 0.0, "amplitude": 0.05, "frequency_hz": 0.125}}
    push = [{"start": 5.0, "end": 9.0, "value": [25.0, 0, 0, 0, 0, 0]}]
    res = run(_paper_1khz_with(y_sine, 1.05, push).set("duration", 15.0))
    t = res.column("time_s")
    dx = res.column("true_x_m") - res.column("ref_x_m")
    assert float(dx[(t > 8.8) & (t < 9.0)].mean()) == pytest.approx(0.05, rel=0.03)
    assert float(np.abs(dx[(t > 13.0) & (t < 15.0)]).max()) < 2e-3


def test_regression_a_reference_of_straight_segments_was_held_as_a_push_at_each_corner():
    # A z reference of ramps (its rate changes sign from one sample to the next) on a machine
    # with 1.3 times the file's friction, no push: the Coulomb error's flip at each corner was
    # never a reversal to the test, so it held the learning (31 % of the moving time) and the
    # platform yielded 68-70 mm to its own model error (without the push test 4 mm).
    points = [
        [0, 1.6],
        [2, 1.7],
        [4, 1.5],
        [5, 1.7],
        [6, 1.5],
        [9, 1.7],
        [10, 1.6],
        [11, 1.7],
        [14, 1.5],
        [15, 1.6],
        [20, 1.75],
        [22, 1.5],
        [25, 1.6],
    ]
    ramps = {"z": {"kind": "ramps", "points": points}}
    res = run(_paper_1khz_with(ramps, 1.3, []).set("duration", 25.0))
    t = res.column("time_s")
    dz = np.abs(res.column("true_z_m") - res.column("ref_z_m"))
    assert float(dz[t > 10.0].max()) < 3e-3
