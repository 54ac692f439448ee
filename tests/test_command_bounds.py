"""The command guarantee from Python (issue 10): whatever reference, feedforward and motion a
caller passes to ``Controller.update``, and whatever a scenario asks of the simulation, the leg
commands stay inside the stroke less the margin and within the velocity and acceleration limits,
and the summary's counters say when a limit acted."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stewart
from stewart.controller import load_controller
from stewart.scenario import load_scenario
from stewart.simulate import run

PLATFORM = stewart.load_platform("reference")
HOME_P, HOME_R = PLATFORM.home_position, PLATFORM.home_rotation
HOME_LEGS = PLATFORM.inverse_kinematics(HOME_P, HOME_R)["lengths"]
REST_CURRENTS = PLATFORM.motor_current(
    PLATFORM.inverse_dynamics(HOME_P, HOME_R, np.zeros(6), np.zeros(6)), np.zeros(6), 0.0
)

big = st.floats(-1e9, 1e9, allow_nan=False)
sample = st.fixed_dictionaries(
    {
        "position": st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-1.0, 6.0)),
        "twist": st.lists(big, min_size=6, max_size=6),
        "twist_rate": st.lists(big, min_size=6, max_size=6),
        "repeat": st.integers(1, 60),
    }
)


def _check(out: dict, bounds: dict) -> None:
    if not out["commanding"]:
        return
    p, v, a = out["leg_position_cmd"], out["leg_velocity_cmd"], out["leg_acceleration_cmd"]
    assert np.isfinite(p).all() and np.isfinite(v).all() and np.isfinite(a).all()
    assert (p >= bounds["min_length"] - 1e-12).all() and (p <= bounds["max_length"] + 1e-12).all()
    assert np.abs(v).max() <= bounds["velocity"] * (1 + 1e-12)
    assert np.abs(a).max() <= bounds["acceleration"] * (1 + 1e-12)


@pytest.mark.parametrize("period", [0.02, 0.001, 0.000125])
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=st.lists(sample, min_size=1, max_size=6), start_rate=st.floats(-0.6, 0.6))
def test_python_side_references_and_twists_never_leave_the_bounds(period, plan, start_rate):
    sc = load_scenario("paper-1khz").set("controller.period", period)
    sc.set("plant.step", min(period, 1.25e-4))
    ctl = load_controller(sc)
    bounds = ctl.command_bounds
    legs = HOME_LEGS.copy()
    rates = np.full(6, start_rate)
    k = 0
    prev = None
    for seg in plan:
        for _ in range(seg["repeat"]):
            out = ctl.update(
                k * period,
                legs,
                REST_CURRENTS,
                rates,
                position=np.array(seg["position"]),
                rotation=HOME_R,
                twist=np.array(seg["twist"]),
                twist_rate=np.array(seg["twist_rate"]),
            )
            _check(out, bounds)
            if out["commanding"]:
                p = out["leg_position_cmd"]
                if prev is not None and out["state"] in ("running", "holding", "stopping"):
                    assert np.abs(p - prev).max() <= bounds["velocity"] * period * (1 + 1e-9)
                prev = p
                legs, rates = p, out["leg_velocity_cmd"]
            else:
                legs = legs + rates * period
                rates = rates * 0.9
                prev = None
            if out["state"] in ("stopped", "fault"):
                ctl.reset(k * period)
                prev = None
            k += 1


def test_regression_huge_python_feedforward_reached_the_drives():
    # Issue 10: twist = 1e6 gave 8.5e5 m/s, twist_rate = 1e9 gave 9.3e8 m/s^2 commands.
    ctl = load_controller("paper-1khz")
    bounds = ctl.command_bounds
    for k in range(50):
        out = ctl.update(
            k * 1e-3,
            HOME_LEGS,
            REST_CURRENTS,
            twist=[0, 0, 1e6, 0, 0, 0],
            twist_rate=[0, 0, 1e9, 0, 0, 0],
        )
        _check(out, bounds)
    assert out["limited"]["rate"]
    assert ctl.limit_counts["rate"] > 0


def test_regression_a_far_ramp_reported_no_limit_while_commands_reached_15_m():
    # Issue 10: a ramp from z = 1.6 to 5 m in 0.1 s: leg commands 15 m and 31 m/s, and the
    # summary said "limit reached: no, clamped samples: 0".
    sc = load_scenario("paper").set("duration", 2.0).set("wrench", [])
    sc.set("reference.z", {"kind": "ramps", "points": [[0.0, 1.6], [0.1, 5.0]]})
    res = run(sc)
    g = res.summary["legs"]
    assert g["cmd_max_length_m"] <= PLATFORM.max_length - 0.01 + 1e-12
    assert g["cmd_max_speed_m_s"] <= 0.5 + 1e-12
    assert g["cmd_max_acceleration_m_s2"] <= 20.0 + 1e-12
    assert g["reference_unreachable_samples"] > 0 and g["clamped_samples"] > 0
    assert g["cmd_limited_samples"] == 0  # the stages before the last kept them inside
    assert any(e["cause"] == "reference_unreachable" for e in res.summary["supervisor_events"])


def test_regression_a_reference_step_sent_a_278_m_s_velocity_command():
    sc = load_scenario("paper-1khz").set("duration", 1.0).set("wrench", [])
    sc.set("reference.z", {"kind": "ramps", "points": [[0, 1.6], [0.2, 1.6], [0.201, 1.9]]})
    g = run(sc).summary["legs"]
    assert g["cmd_max_speed_m_s"] <= 0.5 + 1e-12
    assert g["rate_limited_samples"] > 0


def test_regression_a_reference_outside_the_stroke_started_the_machine_there():
    # Issue 10: constant z = 5 m started the simulated machine with 5 m legs, exit 0.
    sc = load_scenario("paper").set("reference.z", {"kind": "constant", "value": 5.0})
    with pytest.raises(stewart.StewartError, match="reference"):
        run(sc)
