"""`plant.current_report`: drives that report the current sampled at the cycle, not its mean.

The estimators compare the current with the motion over the cycle; a sampled current aliases
the drives' own dynamics below about 500 Hz (docs/estimation.md, "What the drives must
report"). Pinned here: what the option reports, that 1 kHz holds with either report, and that
where it does not hold (50 Hz) the supervisor stops the platform inside its stroke.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import reference_with_current_sensor

import stewart
from stewart.scenario import load_scenario
from stewart.simulate import SimulationResult, run


def _push_errors(res: SimulationResult) -> tuple[float, float]:
    push = res.summary["pushes"][0]
    return (
        push["x_deviation_m"] / push["x_expected_m"] - 1.0,
        push["z_deviation_m"] / push["z_expected_m"] - 1.0,
    )


def test_the_report_changes_what_the_drives_say_not_what_the_machine_does(tmp_path: Path) -> None:
    # Free motion with a quiet sensor: the gate is shut, the admittance sees zero, and the
    # commands are the reference whatever the estimate, so both runs move the machine alike; only
    # the reported currents differ, by the servo's ripple within each cycle, and agree on average.
    quiet = reference_with_current_sensor(tmp_path, 0.0)
    runs = {
        report: run(
            load_scenario("paper")
            .set("duration", 3.0)
            .set("platform", str(quiet))
            .set("plant.current_report", report)
        )
        for report in ("period_mean", "sample")
    }
    mean, sample = runs["period_mean"], runs["sample"]
    assert np.array_equal(mean.column("true_z_m"), sample.column("true_z_m"))
    diff = sample.column("current_raw_1_a") - mean.column("current_raw_1_a")
    assert np.abs(diff).max() > 1e-3
    assert abs(diff[5:].mean()) < 1e-3


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_at_1khz_a_sampled_current_serves_as_well_as_its_mean(method: str) -> None:
    base = load_scenario("paper").set("controller.period", 0.001).set("estimator.method", method)
    mean = _push_errors(run(base))
    sampled = run(base.set("plant.current_report", "sample"))
    assert not [e for e in sampled.summary["supervisor_events"] if e["state"] == "stopping"]
    for a, b in zip(mean, _push_errors(sampled), strict=True):
        assert abs(b) < 0.06 and abs(b - a) < 0.01


def test_at_50hz_a_sampled_current_stops_the_platform_inside_its_stroke() -> None:
    res = run(load_scenario("paper").set("plant.current_report", "sample"))
    stops = [e for e in res.summary["supervisor_events"] if e["state"] == "stopping"]
    assert stops and stops[0]["cause"] == "contact_force_limit"
    model = stewart.load_platform("reference")
    lengths = np.column_stack([res.column(f"leg_length_{i}_m") for i in range(1, 7)])
    assert lengths.min() > model.min_length and lengths.max() < model.max_length


def test_an_unknown_current_report_is_refused_naming_it() -> None:
    sc = load_scenario("paper").set("plant.current_report", "instant").set("duration", 0.1)
    with pytest.raises(stewart.StewartError, match="plant.current_report"):
        run(sc)
