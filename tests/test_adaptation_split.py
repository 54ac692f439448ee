"""The static split in the loop (``estimator.adaptation.static_split``): a tare takes current
offsets (forces along the legs) and a payload (a wrench fixed to the platform) as one wrench at
the tare's pose; a motion that turns the legs tells them apart (docs/estimation.md, "A harder
machine")."""

from __future__ import annotations

import numpy as np

from stewart.scenario import load_scenario
from stewart.simulate import run

# The harder machine's current offsets alone (0.05 A on every leg), on the paper's z sine with
# an x sine of another period: the legs' directions change in x as well as z.
X_SINE = {"kind": "sine", "offset": 0.0, "amplitude": 0.1, "frequency_hz": 0.07}


def _offsets_only(split: bool):
    sc = load_scenario("paper-mismatch").set("reference.x", X_SINE)
    sc.set("mismatch.friction_scale", 1.0).set("mismatch.payload_mass", 0.0)
    sc.set("mismatch.torque_constant_scale", 1.0)
    return run(sc.set("estimator.adaptation.static_split", split))


def _figures(res) -> tuple[float, float]:
    col = res.column
    t = col("time_s")
    push = res.summary["pushes"][0]
    free = (t > 5.0) & ((t < push["start_s"]) | (t > push["end_s"] + 4.0))
    dev_x = float(np.abs(col("true_x_m") - col("ref_x_m"))[free].max())
    return dev_x, push["x_deviation_m"] / push["x_expected_m"] - 1.0


def test_regression_a_wrench_tare_took_per_leg_current_offsets_as_a_fixed_wrench():
    # Before: the tare held the offsets as a wrench fixed in the base frame, wrong by 19 N in fx
    # 0.2 m off in x: the platform strayed 20 mm in x in free motion and the push yielded 13 %
    # less than the second-order response.
    plain, split = _offsets_only(False), _offsets_only(True)
    dev_plain, push_plain = _figures(plain)
    dev_split, push_split = _figures(split)
    assert dev_plain > 0.01 and push_plain < -0.08
    assert dev_split < 0.002, dev_split
    assert abs(push_split) < 0.05, push_split
    # The learnt share against the machine's offsets, as the estimate reads them (N): their
    # common part is what this motion excites most (the legs' differences less: 20-32 N).
    machine = 0.05 * load_scenario("paper-mismatch").platform().force_per_amp
    learnt = split.adaptation()["static_split"]
    assert abs(learnt.mean() - machine) < 0.1 * machine, learnt
    assert np.all(np.abs(learnt - machine) < 0.5 * machine), learnt
    assert not plain.adaptation()["static_split"].any()
    assert not [e for e in split.summary["supervisor_events"] if e["state"] == "stopping"]
