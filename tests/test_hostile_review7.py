"""Regressions of the seventh hostile review (2026-12-25: the controller in a loop with the
tester's own MuJoCo plant): a leg measured past the stroke while running, a current that
overflows, an impedance that overflows, an overrun at a NaN time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import stewart
from stewart.controller import load_controller

CONFIG = """\
[controller]
period = 0.001
[impedance]
mass = [{mass}, 20.0, 20.0, 20.0, 20.0, 20.0]
damping = [300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
stiffness = [{stiffness}, 500.0, 500.0, 500.0, 500.0, 500.0]
[estimator]
method = "paper"
"""
T = 0.001


def _controller(tmp_path: Path, mass: float = 20.0, stiffness: float = 500.0, extra: str = ""):
    path = tmp_path / "c.toml"
    path.write_text(CONFIG.format(mass=repr(mass), stiffness=repr(stiffness)) + extra)
    platform = stewart.load_platform("reference")
    return load_controller(path, platform), platform


def _at_rest(platform):
    hp, hr = platform.home_position, platform.home_rotation
    legs = np.asarray(platform.inverse_kinematics(hp, hr)["lengths"])
    wrench = platform.inverse_dynamics(hp, hr, np.zeros(6), np.zeros(6))
    currents = np.asarray(platform.motor_current(wrench, np.zeros(6), np.zeros(6)))
    return hp, hr, legs, currents


def _run(c, platform, samples, start=0, legs=None, currents=None):
    hp, hr, legs0, currents0 = _at_rest(platform)
    out = None
    for k in range(start, start + samples):
        out = c.update(
            k * T,
            legs0 if legs is None else legs(k),
            currents0 if currents is None else currents,
            np.zeros(6),
            position=hp,
            rotation=hr,
        )
    return out


def test_regression_a_leg_measured_past_the_stroke_while_running_went_unnoticed(tmp_path):
    # The tester ramped leg 1's measurement to 2.35 m (stroke to 2.2 m) while the commands
    # stayed at 1.73 m: Running, no event. Now the supervisor stops, naming the cause. (The
    # currents here stay those at rest: the force limits, which would stop first on the
    # motion they do not show, are lifted.)
    c, platform = _controller(
        tmp_path,
        extra=(
            "[supervisor]\ncontact_force_limit = 1e9\n"
            "wrench_limit = [1e9, 1e9, 1e9, 1e9, 1e9, 1e9]\n"
        ),
    )
    _, _, legs0, _ = _at_rest(platform)
    assert _run(c, platform, 100)["state"] == "running"
    top = platform.parameters()["legs"]["max_length"]

    def drifting(k: int) -> np.ndarray:
        # From rest at 5 m/s^2 up to 0.3 m/s, then on at that speed (a plausible motion).
        t = max(k - 100, 0) * T
        t1 = 0.3 / 5.0
        d = 2.5 * t * t if t < t1 else 2.5 * t1 * t1 + 0.3 * (t - t1)
        legs = legs0.copy()
        legs[0] = legs0[0] + d
        return legs

    out = _run(c, platform, 2500, start=100, legs=drifting)
    assert out["state"] in ("stopping", "stopped")
    causes = [e[1] for e in c.events()]
    assert "outside_stroke" in causes, causes
    # The stop came as the leg passed the stroke, not before.
    t_stop = next(e[0] for e in c.events() if e[1] == "outside_stroke")
    k_stop = round(t_stop / T)
    assert drifting(k_stop)[0] > top >= drifting(k_stop - 1)[0]


def test_regression_a_current_of_1e308_ran_every_other_sample_with_a_zero_estimate(tmp_path):
    # Before: Holding (controller_error) and Running (estimate 1e-13 N) alternated for ever.
    c, platform = _controller(tmp_path)
    _run(c, platform, 500)
    states = []
    for k in range(500, 520):
        hp, hr, legs0, _ = _at_rest(platform)
        out = c.update(k * T, legs0, np.full(6, 1e308), np.zeros(6), position=hp, rotation=hr)
        states.append(out["state"])
    assert "running" not in states, states
    assert states[-1] in ("stopping", "stopped"), states
    assert [e[1] for e in c.events()][:3].count("non_finite_input") <= 1
    assert "non_finite_input" in [e[1] for e in c.events()]


def test_a_large_but_possible_current_is_still_a_measurement(tmp_path):
    # 1e5 A is absurd for this machine but a number: the estimate reads it (and the contact
    # limit stops), as before.
    c, platform = _controller(tmp_path)
    _run(c, platform, 500)
    _run(c, platform, 3, start=500, currents=np.full(6, 1e5))
    assert "contact_force_limit" in [e[1] for e in c.events()]


def test_regression_an_impedance_that_overflows_was_accepted_and_stopped_at_4_ms(tmp_path):
    with pytest.raises(stewart.ParameterError, match=r"impedance\.mass\[x\]"):
        _controller(tmp_path, mass=1e-300, stiffness=1e300)
    # A light but representable one is discretized exactly and accepted.
    _controller(tmp_path, mass=1e-6, stiffness=500.0)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -5.0])
def test_regression_report_overrun_took_a_nan_time_silently(tmp_path, bad):
    c, platform = _controller(tmp_path)
    _run(c, platform, 10)
    with pytest.raises(stewart.InputError, match="time"):
        c.report_overrun(bad)
    c.report_overrun(10 * T)
