"""The simulated machine's Stribeck friction (`mismatch.stribeck_ratio`, `.stribeck_velocity`):
a friction law the controller's model (Coulomb-viscous) does not have."""

from __future__ import annotations

import numpy as np
import pytest

import stewart
from stewart.scenario import load_scenario
from stewart.simulate import run

PRESET = "presets/reference.toml"


def _scenario(duration: float = 5.0):
    # The paper's reference at 1 kHz without its push (it starts at 6 s), the model's friction.
    return (
        load_scenario("scenarios/paper-1khz.toml")
        .set("duration", duration)
        .set("mismatch.friction_scale", 1.0)
    )


def _position_mode(duration: float = 5.0):
    # Compliance held off throughout (a warm-up longer than the run): the two machines then
    # follow the same reference, and their currents differ by their friction alone.
    return _scenario(duration).set("estimator.adaptation.warmup", 100.0)


def _platform() -> stewart.Platform:
    with open(PRESET) as f:
        return stewart.Platform.from_toml(f.read())


def test_a_stribeck_machine_draws_the_breakaway_current_at_low_speed():
    # Against the same machine without the rise, in position mode, through the drives'
    # measured currents (what the estimator sees): the extra current is
    # F_c (r - 1) exp(-(v / v_st)^2) tanh(v / v_s) / k, and nothing above 3 v_st.
    ratio, v_st = 1.5, 0.03
    plain = run(_position_mode())
    rough = run(
        _position_mode()
        .set("mismatch.stribeck_ratio", ratio)
        .set("mismatch.stribeck_velocity", v_st)
    )
    p = _platform()
    k = p.force_per_amp() if callable(p.force_per_amp) else p.force_per_amp
    fc = p.parameters()["actuator"]["coulomb_friction"]
    slow_measured, slow_expected, fast_measured = [], [], []
    for i in range(1, 7):
        v = rough.column(f"leg_rate_{i}_m_s")
        extra_n = (rough.column(f"current_raw_{i}_a") - plain.column(f"current_raw_{i}_a")) * k
        slow = (np.abs(v) > 0.002) & (np.abs(v) < 2 * v_st)
        fast = np.abs(v) > 3 * v_st
        v_s = p.parameters()["actuator"]["friction_smoothing_velocity"]
        law = fc * (ratio - 1.0) * np.exp(-((v / v_st) ** 2)) * np.tanh(v / v_s)
        slow_measured.append(extra_n[slow])
        slow_expected.append(law[slow])
        fast_measured.append(extra_n[fast])
    measured, expected = np.concatenate(slow_measured), np.concatenate(slow_expected)
    assert measured.size > 1000
    # The breakaway share, fitted over the slow samples (the two runs' current noise is the
    # same draw; their motions differ by the drives' tracking): 1.005 measured.
    gain = float(np.dot(measured, expected) / np.dot(expected, expected))
    assert gain == pytest.approx(1.0, abs=0.03)
    # Fast legs see the Coulomb-viscous law only.
    fast_all = np.concatenate(fast_measured)
    assert fast_all.size > 1000
    assert float(np.abs(fast_all).mean()) < 0.5


def test_the_fast_plant_follows_the_fine_one_with_stribeck_friction():
    # Both integrators evaluate the law (the fast one in its leg stages, the fine one in the
    # rigid body's forces). With the compliance loop on, the rise's falling friction makes the
    # loop sensitive: measured (3 s) fast against fine 3.5e-5 m and 3.8 N, the fine plant at
    # half its step against itself 3.2e-5 m and 3.7 N; without the rise 1.6e-9 m, 0.19 N.
    sc = _scenario(3.0).set("mismatch.stribeck_ratio", 1.5)
    fast, fine = run(sc), run(sc.copy().set("plant.integrator", "fine"))
    dp = max(
        float(np.abs(fast.column(f"true_{a}_m") - fine.column(f"true_{a}_m")).max()) for a in "xyz"
    )
    assert dp < 1e-4
    de = float(np.nanmax(np.abs(fast.column("est_fz_n") - fine.column("est_fz_n"))))
    assert de < 10.0
    # In position mode the two agree as without the rise (the loop's sensitivity is the
    # admittance's, not the integrators').
    pm = _position_mode(3.0).set("mismatch.stribeck_ratio", 1.5)
    fast, fine = run(pm), run(pm.copy().set("plant.integrator", "fine"))
    dp = max(
        float(np.abs(fast.column(f"true_{a}_m") - fine.column(f"true_{a}_m")).max()) for a in "xyz"
    )
    assert dp < 1e-7


def test_a_ratio_of_one_is_the_model_s_law_bit_for_bit():
    plain = run(_scenario(1.0))
    one = run(
        _scenario(1.0).set("mismatch.stribeck_ratio", 1.0).set("mismatch.stribeck_velocity", 0.05)
    )
    for c in ("true_z_m", "current_raw_1_a", "est_fz_n"):
        assert np.array_equal(plain.column(c), one.column(c), equal_nan=True)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("stribeck_ratio", -0.5),
        ("stribeck_ratio", float("inf")),
        ("stribeck_ratio", 11.0),
        ("stribeck_velocity", 0.0),
        ("stribeck_velocity", -0.01),
    ],
)
def test_a_bad_stribeck_setting_is_refused_naming_it(field, value):
    with pytest.raises(stewart.StewartError, match=f"mismatch.{field}"):
        run(_scenario(0.1).set(f"mismatch.{field}", value))


def _slow_x_sine(ratio: float, **adaptation: float):
    # 14 s of a 20 mm, 0.2 Hz x sine (legs at 10 mm/s at most) at z = 1.6 m with a 40 N z push
    # at 10-13 s, on a machine with a Stribeck rise (r, 10 mm/s), these adaptation settings.
    sc = (
        load_scenario("scenarios/paper-1khz.toml")
        .set("duration", 14.0)
        .set("plant.seed", 1)
        .set("reference.x", {"kind": "sine", "offset": 0.0, "amplitude": 0.02, "frequency_hz": 0.2})
        .set("reference.z", {"kind": "constant", "value": 1.6})
        .set("wrench", [{"start": 10.0, "end": 13.0, "value": [0.0, 0.0, 40.0, 0.0, 0.0, 0.0]}])
        .set("mismatch.stribeck_ratio", ratio)
    )
    for key, value in adaptation.items():
        sc.set(f"estimator.adaptation.{key}", value)
    return run(sc)


def _push_error(res) -> float:
    # The push's end against the second-order response, %.
    push = res.summary["pushes"][0]
    return 100.0 * (push["z_deviation_m"] / push["z_expected_m"] - 1.0)


def _push_on_a_slow_x_sine(speed_range: float, stribeck: bool) -> float:
    # r = 1.5, the legs adapted down to 0.5 mm/s.
    res = _slow_x_sine(1.5, min_speed=0.0005, speed_range=speed_range, stribeck=stribeck)
    return _push_error(res)


def test_regression_friction_learnt_on_slow_motion_read_as_negative_damping_at_a_fast_yield():
    # Without the adaptation's Stribeck term the slow sine teaches the breakaway friction as
    # Coulomb friction; applied at the yield's 0.1-0.2 m/s, where the machine's friction is
    # back at its Coulomb level, it read as a force along the motion: the platform overshot to
    # 120 mm and swung, and at the push's end stood 82 % short of the second-order response
    # (measured, this seed; -90 .. -73 % over seeds 0-2). Faded beyond twice the learnt RMS
    # speed: -0.3 % (-15 .. -1 %). With the Stribeck term (the default) the rise is learnt as
    # the rise, which is gone at the yield's speeds: -2.2 % without the fade, -6.1 % with it.
    assert _push_on_a_slow_x_sine(0.0, stribeck=False) < -50.0
    assert abs(_push_on_a_slow_x_sine(2.0, stribeck=False)) < 15.0
    assert abs(_push_on_a_slow_x_sine(0.0, stribeck=True)) < 15.0
    assert abs(_push_on_a_slow_x_sine(2.0, stribeck=True)) < 15.0


def _slow_x_sine_free_deviation(slow_motion: float) -> tuple[float, float]:
    # r = 1.3, the defaults but for `slow_motion`: the largest deviation from the reference (m)
    # between 5 s and the push, and the push's end against the second-order response (%).
    res = _slow_x_sine(1.3, slow_motion=slow_motion)
    t = res.column("time_s")
    free = (t > 5.0) & (t < 10.0)
    dev = max(
        float(np.abs(res.column(f"true_{a}_m") - res.column(f"ref_{a}_m"))[free].max())
        for a in "xyz"
    )
    return dev, _push_error(res)


def test_slow_motion_learns_a_slow_sine_on_a_sticking_machine():
    # The legs of a 20 mm, 0.2 Hz x sine move at 10 mm/s at most, half the time below the
    # default min_speed (5 mm/s): with the defaults (`slow_motion` off) the machine's breakaway
    # share is never learnt, reads as a force against the motion, and the platform lags its
    # reference by 11.3 mm (13 mm on seed 0), the push 19 % short (10.5 mm and 11 % without the
    # adaptation's Stribeck term). Learnt below min_speed on a leg that moves slowly
    # throughout (`slow_motion = 5`, opt-in): 0.006 mm, -5.8 % (0.011 mm, +0.5 % without the
    # Stribeck term: docs/estimation.md, "Stribeck friction in the adaptation").
    dev_off, push_off = _slow_x_sine_free_deviation(0.0)
    dev_on, push_on = _slow_x_sine_free_deviation(5.0)
    assert dev_off > 0.008 and push_off < -8.0
    assert dev_on < 0.002 and abs(push_on) < 10.0
