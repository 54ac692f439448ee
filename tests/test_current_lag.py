"""Drives that filter the current they report (0x6078): the simulated drives can
(`plant.drive.current_filter`), and the estimator undoes a known filter
(`estimator.current_lag`, docs/estimation.md, "Drives that filter their reported current")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_robustness import _RAMP, _ramp_corner

import stewart
from stewart.recording import estimate
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run


@pytest.mark.parametrize(
    ("method", "limit_n"), [("paper", 30.0), ("momentum", 45.0), ("kalman", 80.0)]
)
def test_regression_a_drives_current_filter_read_a_ramps_corner_as_a_contact(method, limit_n):
    # A 0.5 ms filter on the reported current at 1 kHz: the corner's inertial step read as
    # 153 / 151 / 148 N and stopped every method on the contact limit (undelayed 20 / 22 / 45 N);
    # with the filter's time constant known, 12 / 27 / 50 N and no stop.
    lagging = {"plant.drive.current_filter": 5e-4}
    peak, stops = _ramp_corner(method, **lagging)
    assert stops == ["contact_force_limit"] and peak > 140.0
    peak, stops = _ramp_corner(method, **lagging, **{"estimator.current_lag": 5e-4})
    assert stops == [] and peak < limit_n, peak


def test_without_a_filter_the_correction_is_not_applied_and_the_runs_are_as_before():
    sc = load_scenario("paper-1khz").set("duration", 0.5)
    a = run(sc)
    b = run(load_scenario("paper-1khz").set("duration", 0.5).set("estimator.current_lag", 0.0))
    np.testing.assert_array_equal(a.data, b.data)


@pytest.mark.parametrize(
    ("key", "value", "says"),
    [
        ("estimator.current_lag", -1e-4, "estimator.current_lag"),
        ("estimator.current_lag", 2.5e-3, "at most twice the period"),
        ("estimator.current_lag", float("inf"), "estimator.current_lag"),
        ("plant.drive.current_filter", 2.0, "plant.drive.current_filter"),
        ("plant.drive.current_filter", -1e-3, "plant.drive.current_filter"),
    ],
)
def test_out_of_range_settings_are_refused_by_name(key, value, says):
    sc = load_scenario("paper-1khz").set("duration", 0.1).set(key, value)
    with pytest.raises(stewart.StewartError, match=says):
        run(sc)


def test_at_50_hz_a_current_lag_is_refused_with_the_reason():
    # Measured: at 50 Hz a corrected 2 ms filter drove the loop into an oscillation at half the
    # rate at the push and stopped every method (uncorrected it ran as without a filter).
    sc = load_scenario("paper").set("duration", 0.1).set("estimator.current_lag", 2e-3)
    with pytest.raises(stewart.ParameterError, match="up to 5 ms"):
        run(sc)


def test_offline_the_same_correction_takes_the_corner_out_of_a_recording():
    # A recording of a machine whose drives filter the current by 2 ms, compliance off (the
    # motion as commanded): the corner reads 2.5 kN with the paper method, 26 N
    # corrected (as the loop's front: one correction for both).
    sc = (
        load_scenario("paper-1khz")
        .set("duration", 0.8)
        .set("wrench", [])
        .set("reference.z", _RAMP)
        .set("controller.compliance", False)
        .set("plant.drive.current_filter", 2e-3)
    )
    rec = recording_from_result(run(sc))
    window = (rec.time > 0.45) & (rec.time < 0.7)

    def peak(**settings: float) -> float:
        e = estimate(sc.platform(), rec, method="paper", **settings)
        return float(np.nanmax(np.linalg.norm(e.wrench[window, :3], axis=1)))

    assert peak() > 1000.0
    assert peak(current_lag=2e-3) < 40.0
    with pytest.raises(stewart.StewartError, match="current_lag"):
        estimate(sc.platform(), dataclasses.replace(rec), method="paper", current_lag=-1.0)
