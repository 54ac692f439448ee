"""Stable at every rate with every method (issue 11, section 4): the defects found on the
shipped scenarios with a reference, a pose or a current sensor they do not have.

- A ramp's corner at 1 kHz: the rate limiter takes the acceleration limit in one sample, the
  drives answer with their sharpest transient (33 m/s^2 on a 20 m/s^2 command), and the
  estimators read it as a force (the Kalman method stopped on the 140 N contact limit): the
  momentum-type observers' current against a motion window it did not match (from positions),
  and the simulated drives' velocity one servo step older than their position.
- A drive at its current limit: its current no longer tells the force. The supervisor holds
  such samples back (`current_limit`) and stops if the saturation lasts, instead of stopping on
  the false moment the estimate read (at 50 Hz, `moment_z_limit`).
- At 50 Hz the momentum-type observers (momentum, kalman) oscillated once the contact gate let
  their estimate through (with a noise-free current sensor the gate never opened, with a
  1 mA-quantized one it did): the interval's friction was the average of its ends, wrong by up
  to the whole Coulomb force where a leg's rate crosses 1 mm/s within the 20 ms. Now its mean
  over the interval; the Kalman method still ripples (pinned as an expected failure).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from stewart.scenario import Scenario, load_scenario
from stewart.simulate import SimulationResult, run

_RAMP = {"kind": "ramps", "points": [[0.0, 1.6], [0.5, 1.6], [1.5, 1.8]]}


def _stops(res: SimulationResult) -> list[str]:
    return [e["cause"] for e in res.summary["supervisor_events"] if e["state"] == "stopping"]


def _ramp_corner(method: str, **overrides: object) -> tuple[float, list[str]]:
    """The largest estimated force (N) within 0.2 s of a z ramp's corner at 0.5 s on
    paper-1khz (legs from rest to 0.19 m/s), and the stops."""
    sc = (
        load_scenario("paper-1khz")
        .set("estimator.method", method)
        .set("duration", 0.8)
        .set("wrench", [])
        .set("reference.z", _RAMP)
    )
    for key, value in overrides.items():
        sc = sc.set(key, value)
    res = run(sc)
    t = res.column("time_s")
    f = np.linalg.norm(np.column_stack([res.column(f"est_f{a}_n") for a in "xyz"]), axis=1)
    window = (t > 0.45) & (t < 0.7)
    return float(np.nanmax(f[window])), _stops(res)


@pytest.mark.parametrize(
    ("method", "accelerations", "limit_n"),
    [
        ("momentum", "positions", 60.0),
        ("kalman", "positions", 60.0),
        ("momentum", "drive_velocities", 100.0),
        ("kalman", "drive_velocities", 100.0),
    ],
)
def test_regression_a_ramps_corner_at_1khz_read_as_a_contact_force(
    method: str, accelerations: str, limit_n: float
) -> None:
    # Before (0861eae): from positions (the shipped paper-1khz) momentum 77 N, kalman 136 N and
    # a contact_force_limit stop 18 ms after the corner; from the drives' velocities 121 N,
    # and 132 N with a stop. Now 24 / 46 N and 35 / 65 N.
    peak, stops = _ramp_corner(method, **{"estimator.accelerations": accelerations})
    assert stops == []
    assert peak < limit_n, peak


def _saturating(period: float) -> Scenario:
    # psi = 1.2 rad: the reference platform's drives oscillate at this pose and reach their
    # 20 A limit (at 50 Hz after 3.5 s with each gate axis on its own, after 7.4 s since one
    # contact opens every axis: the admittance's answer to the oscillation's estimate changed).
    return (
        load_scenario("paper")
        .set("controller.period", period)
        .set("duration", 9.0)
        .set("wrench", [])
        .set("reference.psi", {"kind": "constant", "value": 1.2})
    )


def test_regression_a_saturated_drive_read_as_a_moment_and_stopped_on_the_moment_limit() -> None:
    # Before: no reaction to the saturation; at 50 Hz the estimate read up to 99 N m about z
    # and the platform stopped on `moment_z_limit` at 3.70 s. At 1 kHz the drives at their
    # limit are reported (CiA 402 "internal limit active", the drive's state at the report's
    # instant) and recorded; five such samples in a row stop the platform (persistent fault).
    res = run(_saturating(0.001))
    causes = [e["cause"] for e in res.summary["supervisor_events"]]
    assert "current_limit" in causes
    assert _stops(res) == ["persistent_fault"]
    assert causes.index("current_limit") < causes.index("persistent_fault")
    # Stopped within five samples of the saturation: what the estimate read stayed below the
    # limits.
    t = res.column("time_s")
    ran = res.column("controller_ok") > 0
    mz = np.abs(res.column("est_mz_nm"))[ran & (t > 1.0)]
    assert np.nanmax(mz) < 100.0
    # At 50 Hz the drives oscillate in and out of the limit between reports: the samples
    # reported at it are recorded (current_limit events before the stop), none five in a row,
    # and the platform stops on the moment the estimate reads (a known limit of an
    # instantaneous report, docs/safety.md).
    slow = run(_saturating(0.02))
    causes = [e["cause"] for e in slow.summary["supervisor_events"]]
    assert "current_limit" in causes and _stops(slow)
    assert causes.index("current_limit") < causes.index(_stops(slow)[0])


def test_without_a_current_limit_in_reach_nothing_is_reported() -> None:
    # The shipped scenario stays far from 20 A: no current_limit event, no hold.
    res = run(load_scenario("paper").set("duration", 3.0))
    causes = [e["cause"] for e in res.summary["supervisor_events"]]
    assert "current_limit" not in causes


def _quantized_sensor(folder: Path) -> Path:
    """The reference platform file with a noise-free current sensor quantized to 1 mA."""
    text = (Path(__file__).resolve().parents[1] / "presets" / "reference.toml").read_text()
    text, n = re.subn(r"(?m)^current_noise_std = .*$", "current_noise_std = 0.0", text)
    assert n == 1 and "current_resolution = 0.001" in text
    path = folder / "quantized.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "method",
    ["paper", "momentum", "kalman"],
)
def test_at_50hz_a_quantized_quiet_current_sensor_leaves_the_loop_still(
    tmp_path: Path, method: str
) -> None:
    # No friction mismatch, no noise, 1 mA resolution, the gate's deadband at zero so that it
    # hides nothing: in free motion along the paper's sine the legs must follow smoothly, through
    # each of its five reversals (t = 2, 6, 10, 14, 18 s). Until 2026-12-24 the run stopped at
    # 6 s, one reversal: the momentum method passed on it and stepped 12 mm/s at the next (since
    # the Coulomb friction along the rate's quadratic, every method passes all five).
    sc = (
        load_scenario("paper")
        .set("platform", str(_quantized_sensor(tmp_path)))
        .set("mismatch.friction_scale", 1.0)
        .set("estimator.method", method)
        .set("estimator.wrench_deadband", [0.0] * 6)
        .set("estimator.noise_sigmas", 0.0)
        .set("duration", 18.5)
        .set("wrench", [])
    )
    res = run(sc)
    assert _stops(res) == []
    t = res.column("time_s")
    after = t > 2.0
    dz = (res.column("true_z_m") - res.column("ref_z_m"))[after]
    rates = np.column_stack([res.column(f"leg_rate_{i}_m_s") for i in range(1, 7)])[after]
    # The sine's own change of leg rate per 20 ms sample is below 2.5 mm/s.
    assert np.abs(np.diff(rates, axis=0)).max() < 5e-3
    assert dz.max() - dz.min() < 1e-3
