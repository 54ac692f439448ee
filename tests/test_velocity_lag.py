"""Drives that report a filtered velocity (CiA 402 0x606C is often the velocity loop's filtered
feedback): the simulated drives' `plant.drive.velocity_filter`, and the estimator's measured
and corrected lag, `estimator.velocity_lag` (docs/estimation.md, "The velocities, too, must be
the sample's")."""

from __future__ import annotations

import numpy as np
import pytest
from test_robustness import _ramp_corner

from stewart import StewartError
from stewart.controller import load_controller
from stewart.scenario import load_scenario
from stewart.simulate import column_unit, recording_from_result, run


def _rate_lag_s(time: np.ndarray, lengths: np.ndarray, rates: np.ndarray) -> float:
    """The lag of the reported rates behind the positions' central differences, s: the
    least-squares slope of their difference on the differenced acceleration (independent of
    the core's measurement, which uses the interval's mean motion)."""
    d = (lengths[2:] - lengths[:-2]) / (time[2:] - time[:-2])[:, None]
    a = (d[2:] - d[:-2]) / (time[3:-1] - time[1:-3])[:, None]
    r = d[1:-1] - rates[2:-2]
    return float((r * a).sum() / (a * a).sum())


@pytest.mark.parametrize("tau", [0.0, 1e-3, 3e-3])
def test_the_simulated_drives_report_their_velocity_through_the_filter(tau: float) -> None:
    sc = load_scenario("paper-1khz").set("duration", 4.0).set("plant.drive.velocity_filter", tau)
    rec = recording_from_result(run(sc))
    lag = _rate_lag_s(rec.time, rec.leg_lengths, rec.leg_rates)
    # The drives difference their encoder over a 0.1 ms plant step: half of it is a lag too.
    assert lag == pytest.approx(tau + 5e-5, abs=1e-4)


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_regression_a_drives_velocity_filter_read_a_ramps_corner_as_a_contact(
    method: str,
) -> None:
    # Before: a 0.5 ms filter on the reported velocity read the corner as 147 / 155 / 275 N
    # (paper / momentum / kalman) and stopped on the contact limit; without the filter 25 / 35
    # / 71 N. With the lag measured and the currents filtered alike: 29 / 44 / 80 N, no stop.
    on = {"estimator.accelerations": "drive_velocities", "plant.drive.velocity_filter": 5e-4}
    peak, stops = _ramp_corner(method, **on)
    assert stops == []
    assert peak < 100.0, peak
    # The correction is what mends it: a known lag of 0 (no correction) still stops.
    _, stops = _ramp_corner(method, **on, **{"estimator.velocity_lag": 0.0})
    assert stops == ["contact_force_limit"]


def test_the_lag_corrected_is_logged_and_reported_by_the_controller() -> None:
    sc = (
        load_scenario("paper-1khz")
        .set("duration", 3.0)
        .set("estimator.accelerations", "drive_velocities")
        .set("plant.drive.velocity_filter", 1e-3)
    )
    res = run(sc)
    lag = res.column("velocity_lag_s")
    assert column_unit("velocity_lag_s") == "s"
    assert lag[0] == 0.0
    assert lag[-1] == pytest.approx(1.05e-3, abs=1e-4)
    # The same sample by sample from Python, on what the drives reported.
    ctl = load_controller(sc)
    rec = recording_from_result(res)
    for k, t in enumerate(rec.time):
        ctl.update(t, rec.leg_lengths[k], rec.currents[k], rec.leg_rates[k])
    seen = ctl.velocity_lag
    assert seen["applied"] == pytest.approx(lag[-1], rel=0.05)
    assert seen["measured"] > seen["applied"] and seen["std"] > 0.0


def test_unfiltered_drives_get_no_correction_at_any_rate() -> None:
    # At 50 Hz the drives' answer within each period reads as a 6 ms lag: not corrected there
    # (docs/estimation.md); up to 200 Hz nothing is read.
    for period in (0.001, 0.005, 0.02):
        sc = (
            load_scenario("paper-1khz")
            .set("duration", 6.0)
            .set("estimator.accelerations", "drive_velocities")
            .set("controller.period", period)
        )
        assert run(sc).column("velocity_lag_s").max() == 0.0, period


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("plant.drive.velocity_filter", -1e-3),
        # inf reaches the core as the largest float: it froze the reported velocity.
        ("plant.drive.velocity_filter", float("inf")),
        ("estimator.velocity_lag", 0.05),
    ],
)
def test_a_bad_filter_or_lag_is_refused_naming_it(key: str, value: float) -> None:
    with pytest.raises(StewartError, match=key.replace(".", r"\.")):
        run(load_scenario("paper-1khz").set("duration", 0.1).set(key, value))


def test_regression_at_200_hz_the_lag_correction_switched_on_and_off() -> None:
    # A hostile check: at controller.period = 0.005 the float intervals are 5 ms give or take
    # 1e-15 s; compared sample by sample against the 5 ms bound, the lag was applied at every
    # other sample (and a momentum run with a 10 ms filter stopped on the contact limit).
    sc = (
        load_scenario("paper-1khz")
        .set("duration", 3.0)
        .set("controller.period", 0.005)
        .set("estimator.accelerations", "drive_velocities")
        .set("plant.drive.velocity_filter", 2e-3)
    )
    lag = run(sc).column("velocity_lag_s")
    on = int(np.argmax(lag > 0.0))
    assert lag[on] > 0.0 and np.all(lag[on:] > 0.0)
    assert lag[-1] == pytest.approx(2.05e-3, abs=2e-4)
