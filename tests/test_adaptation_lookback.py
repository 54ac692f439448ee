"""The adaptation's look-back (`estimator.adaptation.lookback`, issue 11).

On a machine at rest nothing excites the friction terms, so when a push came, its first samples
(the estimate still rising through its filter towards the freeze level while the legs began to
yield) were the most excited the adaptation had seen and it learnt them: on the paper's 50 Hz
scenario held at one pose with a quiet current sensor, 3.0-4.6 N per leg by the push's end, and
the z push read 6-12 % shorter than with the adaptation off (with the reference platform's
0.03 A it depends on the noise: the kalman method learnt 4.5 N, the others nothing). A free
sample is now learnt from only once the look-back has passed (at 50 Hz at least 20 periods,
0.4 s), and a freeze that long discards what waits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import reference_with_current_sensor

from stewart.scenario import load_scenario
from stewart.simulate import SimulationResult, run

AT_REST = {"kind": "constant", "value": 1.6}


def _learnt_n(res: SimulationResult) -> float:
    """The largest Coulomb or offset correction learnt by the push's end, N (after it, the
    platform's return is free motion the adaptation may learn from)."""
    end = res.summary["pushes"][0]["end_s"]
    i = int(np.searchsorted(res.column("time_s"), end - 0.05))
    names = [n for n in res.columns if n.startswith(("adapt_coulomb_", "adapt_offset_"))]
    return float(max(abs(res.column(n)[i]) for n in names))


def _push_z(res: SimulationResult) -> float:
    push = res.summary["pushes"][0]
    return push["z_deviation_m"] / push["z_expected_m"] - 1.0


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_regression_a_push_on_a_machine_at_rest_was_learnt_as_friction_and_offset(
    tmp_path: Path, method: str
) -> None:
    sc = (
        load_scenario("paper")
        .set("platform", str(reference_with_current_sensor(tmp_path, 0.0)))
        .set("reference.z", AT_REST)
        .set("estimator.method", method)
    )
    with_lookback = run(sc)
    without = run(sc.set("estimator.adaptation.lookback", 0.0))
    off = run(sc.set("estimator.adaptation.enabled", False))
    # Without the look-back the push's onset is learnt; with it, nothing the machine at rest
    # could not reveal.
    assert _learnt_n(without) > 1.0
    assert _learnt_n(with_lookback) < 0.1
    # So the push reads as it does with no adaptation at all, and closer to the truth.
    assert abs(_push_z(with_lookback) - _push_z(off)) < 0.01
    assert abs(_push_z(with_lookback)) < abs(_push_z(without))
