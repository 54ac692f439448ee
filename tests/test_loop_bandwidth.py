"""A quiet current sensor must not make the loop unstable (issue 11, section 4).

The estimators' filters are as fast as their process noise against the current noise allows; a
drive with a quieter current measurement than the reference platform's 0.03 A made the paper
method stop on a false contact from 100 Hz up (within 2 ms of the start at 1 kHz) and the Kalman
method diverge at 50 Hz (also at 0.003 A). In a loop the front now bounds every filter at
0.15 rad per sample (`ObserverParams::in_loop`), and a momentum bandwidth above 0.5 per sample
is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import reference_with_current_sensor

import stewart
from stewart.scenario import load_scenario
from stewart.simulate import SimulationResult, run


def _figures(res: SimulationResult) -> tuple[list[str], float, float]:
    t = res.column("time_s")
    stops = [e["cause"] for e in res.summary["supervisor_events"] if e["state"] == "stopping"]
    push = res.summary["pushes"][0]
    push_x = push["x_deviation_m"] / push["x_expected_m"] - 1.0
    free = (t > 1.0) & ((t < 6.0) | (t > 12.0))
    free_z = float(np.abs(res.column("true_z_m") - res.column("ref_z_m"))[free].max())
    return stops, push_x, free_z


@pytest.mark.parametrize(
    ("method", "period", "noise"),
    [("paper", 0.005, 0.0), ("paper", 0.001, 0.0), ("kalman", 0.02, 0.0), ("kalman", 0.02, 0.003)],
)
def test_regression_a_quiet_current_sensor_made_the_loop_unstable(
    tmp_path: Path, method: str, period: float, noise: float
) -> None:
    sc = (
        load_scenario("paper")
        .set("platform", str(reference_with_current_sensor(tmp_path, noise)))
        .set("controller.period", period)
        .set("mismatch.friction_scale", 1.0)
        .set("estimator.method", method)
    )
    stops, push_x, free_z = _figures(run(sc))
    assert stops == []
    assert abs(push_x) < 0.05
    assert free_z < 1e-3


def test_a_momentum_bandwidth_near_a_sample_is_refused_with_the_reason() -> None:
    sc = load_scenario("paper").set("estimator.method", "momentum").set("duration", 0.1)
    run(sc.set("estimator.bandwidth", 0.5 / 0.02))
    with pytest.raises(stewart.ParameterError, match=r"estimator.bandwidth.*period <= 0.5"):
        run(sc.set("estimator.bandwidth", 0.6 / 0.02))
