"""The freeze's lift (``estimator.adaptation.freeze_lift``, off by default): on a machine far
from its file, with no warm-up, the model's error is above the fixed freeze level from the
first motion on; once the residual held frozen shows itself to be friction (it flips with each
leg's reversal, ``controller::friction_evidence``) the fixed levels are lifted until it is
learnt (docs/estimation.md, "A machine far from its file, without a warm-up")."""

from __future__ import annotations

import numpy as np
import pytest

from stewart.scenario import load_scenario
from stewart.simulate import run

LIFT = 4.0  # the lift measured in docs/estimation.md


def _far(method: str, lift: float | None = None):
    """paper-1khz without its push on a machine with 30 % more friction than its file and a
    breakaway of 1.3 times its Coulomb level below 10 mm/s, which the file lacks; no warm-up."""
    sc = (
        load_scenario("paper-1khz")
        .set("estimator.method", method)
        .set("duration", 20.0)
        .set("wrench", [])
        .set("mismatch.friction_scale", 1.3)
        .set("mismatch.stribeck_ratio", 1.3)
        .set("mismatch.stribeck_velocity", 0.01)
    )
    if lift is not None:
        sc = sc.set("estimator.adaptation.freeze_lift", lift)
    res = run(sc)
    t = res.column("time_s")
    dz = np.abs(res.column("true_z_m") - res.column("ref_z_m"))
    return float(dz[t >= 17.0].max()), res


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_regression_a_machine_far_from_its_file_was_never_learnt_without_a_warmup(method):
    # Held frozen by the fixed level from the first motion: 100-120 mm off the free sine for
    # good, nothing learnt, no event (the default, no lift). Lifted once the first reversal
    # has shown the residual to be friction: learnt, 0.0-0.2 mm from 17 s.
    off, _ = _far(method)
    assert off > 50e-3
    dev, res = _far(method, lift=LIFT)
    assert dev < 1e-3
    assert [e["cause"] for e in res.summary["supervisor_events"]] == ["reset"]
    assert np.abs(res.column("adapt_coulomb_1_n")[-1]) > 3.0


@pytest.mark.parametrize("start", [1.0, 2.0])
def test_a_push_before_the_machine_is_learnt_is_held_as_before(start):
    # A 60 N / -50 N push on paper-1khz before its first reversal (1 s) and at it (2 s, where
    # the push test is blind and only the fixed level holds it): no friction in its shape, no
    # lift; the run is the one without the lift to the bit.
    sc = (
        load_scenario("paper-1khz")
        .set("duration", start + 4.0)
        .set("wrench", [{"start": start, "end": start + 1.5, "value": [60, 0, -50, 0, 0, 0]}])
    )
    old = run(sc)
    new = run(sc.set("estimator.adaptation.freeze_lift", LIFT))
    for col in ("true_x_m", "true_z_m", "est_fx_n", "adapt_offset_1_n"):
        np.testing.assert_array_equal(new.column(col), old.column(col))
