"""Regressions of the tenth hostile review (2026-12-25: a user's own platform files, unlike
the reference: a desktop hexapod, a 2 t motion simulator, joints on two radii)."""

from __future__ import annotations

import numpy as np
import pytest

import stewart
from stewart.platform import preset_path
from stewart.scenario import load_scenario
from stewart.simulate import run


@pytest.fixture
def slow_platform(tmp_path):
    """The reference platform declaring legs of at most 50 mm/s."""
    text = preset_path("reference").read_text()
    assert "max_leg_speed = 0.5" in text
    path = tmp_path / "slow.toml"
    path.write_text(text.replace("max_leg_speed = 0.5", "max_leg_speed = 0.05", 1))
    return path


@pytest.mark.parametrize("setting", [None, 0.5])
def test_regression_leg_commands_were_faster_than_the_platform_files_max_leg_speed(
    slow_platform, setting
):
    # Before: the supervisor's 0.5 m/s default (or a setting above the file's limit) let a
    # desktop hexapod declaring 10 mm/s be commanded at 48 mm/s. Now its file bounds them.
    sc = load_scenario("push").set("platform", str(slow_platform)).set("duration", 5.0)
    if setting is not None:
        sc = sc.set("supervisor.velocity_limit", setting)
    fast = run(load_scenario("push").set("duration", 5.0)).summary["legs"]["cmd_max_speed_m_s"]
    assert fast > 0.06  # the push moves the legs faster than the slow file allows
    speed = run(sc).summary["legs"]["cmd_max_speed_m_s"]
    assert speed <= 0.05 * (1 + 1e-9)


def test_regression_identify_on_slow_legs_did_not_say_what_to_change():
    # Before: "the leg must move both ways faster than 20 times friction_smoothing_velocity",
    # with neither the speed it means nor the fix.
    from stewart.identify import identify_arrays

    t = np.arange(3000) * 1e-3
    legs = 1.7 + 0.001 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.ones(6)  # 3 mm/s at most
    currents = np.full((3000, 6), 0.5)
    with pytest.raises(stewart.ParameterError, match=r"20 mm/s.*smoothing velocity"):
        identify_arrays(stewart.load_platform("reference"), t, legs, currents)


def test_regression_the_log_did_not_show_the_estimate_that_stopped_the_platform():
    # Before: the stopping sample's row held the sample before's estimate, under the limit,
    # so neither the log nor run.json said what tripped `contact_force_limit`.
    result = run(load_scenario("push").set("supervisor.contact_force_limit", 50.0))
    stops = [e for e in result.summary["supervisor_events"] if e["cause"] == "contact_force_limit"]
    assert stops, result.summary["supervisor_events"]
    t = result.column("time_s")
    k = int(np.argmin(np.abs(t - stops[0]["time_s"])))
    force = np.linalg.norm([result.column(f"est_f{a}_n")[k] for a in "xyz"])
    before = np.linalg.norm([result.column(f"est_f{a}_n")[k - 1] for a in "xyz"])
    assert before <= 50.0 < force
