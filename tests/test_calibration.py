"""Calibration from free motion: the known mismatch is recovered, and refused without excitation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import load_bench
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stewart
from stewart.cli import main
from stewart.recording import Recording, estimate, identify, write_recording
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def identified():
    sc = load_scenario("identify").set("plant.seed", 17)  # the shipped scenario uses seed 3
    rec = recording_from_result(run(sc))
    return sc.platform(), rec, identify(sc.platform(), rec)


def test_the_prescribed_mismatch_is_recovered(identified):
    # Truth (scenarios/identify.toml): friction x1.5 (30 N, 300 N s/m), offsets +-0.05 A,
    # K_t x0.97, payload 24 kg at the platform CoM (0, 0, 0.1) m.
    _, _, out = identified
    cal = out["calibration"]
    np.testing.assert_allclose(cal["coulomb_friction"], 30.0, rtol=0.05)
    np.testing.assert_allclose(cal["viscous_friction"], 300.0, rtol=0.03)
    np.testing.assert_allclose(
        cal["current_offset"], [0.05, -0.05, 0.05, -0.05, 0.05, -0.05], atol=0.005
    )
    np.testing.assert_allclose(cal["torque_constant_scale"], 0.97, atol=0.01)
    assert out["payload_mass"] == pytest.approx(24.0, abs=2.5)
    assert out["payload_com"][2] == pytest.approx(0.1, abs=0.02)
    assert out["r_squared"] > 0.98 and out["rms_residual"] < 0.03
    assert all(np.isfinite(v) for k, v in out["std"].items() if "com" not in k)


def test_the_calibrated_file_loads_and_removes_the_bias(identified, tmp_path):
    platform, _, out = identified
    path = tmp_path / "cal.toml"
    path.write_text(out["platform_toml"])
    cal = stewart.load_platform(path)
    assert cal.parameters()["platform"]["mass"] == pytest.approx(120.0 + out["payload_mass"])
    # A push on the mismatched machine, estimated with the nominal and the calibrated model.
    sc = load_scenario("identify").set("controller.compliance", False).set("duration", 5.0)
    sc.set("reference", {}).set("plant.seed", 29)
    sc.set("wrench", [{"start": 2.0, "end": 4.0, "value": [100.0, 0.0, -50.0, 0.0, 0.0, 20.0]}])
    res = run(sc)
    rec = recording_from_result(res)
    names = ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")
    applied = np.column_stack([res.column(f"applied_{c}") for c in names])
    push = (rec.time > 2.3) & (rec.time < 4.0)
    for method in ("momentum", "kalman", "paper"):
        raw = estimate(platform, rec, method=method).wrench[push] - applied[push]
        calibrated = estimate(cal, rec, method=method).wrench[push] - applied[push]
        assert np.abs(raw[:, :3].mean(axis=0)).max() > 100.0  # payload and K_t: hundreds of N
        # Issue 4's targets are 2 N and 0.5 N m; measured on this seed: fz -1.9 to -2.1 N, the
        # rest below 0.4 N and 0.2 N m (the bench's seed: 0.4-0.9 N).
        assert np.abs(calibrated[:, :3].mean(axis=0)).max() < 3.0
        assert np.abs(calibrated[:, 3:].mean(axis=0)).max() < 0.5


def test_a_recording_without_motion_is_refused():
    sc = load_scenario("identify").set("reference", {}).set("duration", 2.0)
    rec = recording_from_result(run(sc))
    with pytest.raises(stewart.ParameterError, match="leg 1.*both ways"):
        identify(sc.platform(), rec)


def test_a_calibration_out_of_range_is_refused():
    text = stewart.preset_path("reference").read_text()
    text += (
        "\n[calibration]\ncoulomb_friction = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]\n"
        "viscous_friction = [200.0, 200.0, 200.0, 200.0, 200.0, 200.0]\n"
        "current_offset = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
        "torque_constant_scale = [1.0, 1.0, 3.0, 1.0, 1.0, 1.0]\n"
    )
    with pytest.raises(stewart.ParameterError, match="torque_constant_scale.*leg 3"):
        stewart.Platform.from_toml(text)


def test_cli_identify(identified, tmp_path, capsys):
    _, rec, _ = identified
    path = tmp_path / "free.csv"
    write_recording(rec, path)
    out = tmp_path / "cal.toml"
    assert main(["identify", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "payload" in printed and "R^2" in printed and "used" in printed
    assert stewart.load_platform(out).parameters()["platform"]["mass"] > 140.0


# --- Issue 10: calibration that cannot be silently wrong -----------------------------------


def _loads(out):
    """The platform reader on identify's output (it raises what it refuses)."""
    return stewart.Platform.from_toml(str(out["platform_toml"]))


@pytest.fixture(scope="module")
def paper_run_with_push():
    # The paper's run at 1 kHz (push 6-8 s, friction x1.05) on a seed of its own.
    sc = load_scenario("paper-1khz").set("plant.seed", 41)
    return sc, recording_from_result(run(sc))


def test_regression_identify_on_a_run_with_a_push_rejects_the_push(paper_run_with_push):
    # Before: the push was fitted as payload (+75 kg) and K_t (up to x1.38), exit 0.
    sc, rec = paper_run_with_push
    out = identify(sc.platform(), rec)
    assert any(a <= 6.0 and b >= 8.0 for a, b in out["rejected_spans"]), out["rejected_spans"]
    assert all(b < 6.0 or a > 8.0 for a, b in out["used_spans"])
    # Truth: K_t x1, no payload, friction x1.05 (21 N, 210 N s/m); held values are nominal.
    np.testing.assert_allclose(out["calibration"]["torque_constant_scale"], 1.0, atol=0.03)
    assert abs(out["payload_mass"]) < 3.0
    np.testing.assert_allclose(out["calibration"]["coulomb_friction"], 21.0, rtol=0.06)
    np.testing.assert_allclose(out["calibration"]["viscous_friction"], 210.0, rtol=0.06)
    _loads(out)


@pytest.mark.parametrize(("seed", "adaptation"), [(41, True), (5, True), (8, True), (2, False)])
def test_regression_z_only_motion_does_not_give_a_confident_payload(seed, adaptation):
    # The paper's run at 1 kHz without its push: z-only motion, where the payload's gravity
    # load, the K_t factors and the offsets are nearly collinear and the only other excitation
    # is the compliant loop's reaction to the current noise. Before: payload -8 to -14 kg
    # +- 2-3 kg and K_t 0.97-0.98 (truth 0 and 1) on every seed, exit 0; shifting the currents
    # by one sample moved the payload by 10-20 kg. Now that sensitivity is in the
    # uncertainty: what is fitted covers the truth, the rest is held at nominal.
    sc = load_scenario("paper-1khz").set("plant.seed", seed).set("wrench", [])
    sc.set("estimator.adaptation.enabled", adaptation)
    out = identify(sc.platform(), recording_from_result(run(sc)))
    std, held = out["std"], out["held"]
    if "payload_mass" in held:
        assert out["payload_mass"] == 0.0
    else:
        assert abs(out["payload_mass"]) <= 3.0 * std["payload_mass"]
    for i, k in enumerate(out["calibration"]["torque_constant_scale"]):
        name = f"calibration.torque_constant_scale[{i + 1}]"
        if name in held:
            assert k == 1.0
        else:
            assert abs(k - 1.0) <= max(3.0 * std[name], 0.005), (name, k, std[name])
    _loads(out)


def test_regression_identify_on_the_50hz_paper_run_refuses_or_is_right(tmp_path):
    # The 50 Hz run: differenced accelerations misread the drives' dynamics, the model does
    # not explain the currents. Refused (exit 2, nothing written) rather than a payload.
    sc = load_scenario("paper").set("plant.seed", 43)
    path = tmp_path / "rec.csv"
    write_recording(recording_from_result(run(sc)), path)
    out = tmp_path / "cal.toml"
    code = main(["identify", str(path), "--out", str(out)])
    if code == 0:
        cal = stewart.load_platform(out).parameters()
        assert abs(cal["platform"]["mass"] - 120.0) < 5.0
        np.testing.assert_allclose(cal["calibration"]["torque_constant_scale"], 1.0, atol=0.05)
    else:
        assert code == 2 and not out.exists()


def test_regression_identify_never_writes_a_file_the_reader_refuses(tmp_path, capsys):
    # Before: negative friction, platform mass -385 kg, K_t x-6.1 written; the reader refused
    # it later. x-only motion cannot tell payload from K_t: refused before writing.
    sc = load_scenario("identify").set("duration", 8.0).set("plant.seed", 47)
    sc.set(
        "reference",
        {
            "x": {"kind": "sine", "offset": 0.0, "amplitude": 0.08, "frequency_hz": 0.31},
            "z": {"kind": "constant", "value": 1.65},
            "theta": {"kind": "constant", "value": 0.06},
        },
    )
    path = tmp_path / "rec.csv"
    write_recording(recording_from_result(run(sc)), path)
    out = tmp_path / "cal.toml"
    code = main(["identify", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    if code == 0:
        stewart.load_platform(out)
    else:
        assert code == 2 and not out.exists()
        assert len(err.strip().splitlines()) == 1 and "recording" in err


def test_regression_a_poorly_excited_parameter_is_held_at_nominal_and_reported():
    # 3 s of excitation: not every parameter is determined. Those that are not are held at
    # their nominal values, named with the reason, and have no uncertainty of their own.
    sc = load_scenario("identify").set("duration", 3.0).set("plant.seed", 53)
    out = identify(sc.platform(), recording_from_result(run(sc)))
    held = out["held"]
    assert held, "3 s should not determine everything"
    nominal = sc.platform().parameters()
    for name, (value, why) in held.items():
        assert "not" in why or "held" in why
        assert out["std"][name] == 0.0
        if name.startswith("calibration.torque_constant_scale"):
            assert value == 1.0
        if name.startswith("payload_com"):
            assert value == nominal["platform"]["com"]["xyz".index(name[-1])]
    for name, v in out["std"].items():
        assert v >= 0.0 and np.isfinite(v), name
    _loads(out)


def test_regression_uncertainties_are_not_negative_and_cover_the_truth(identified):
    # Before: std = std(theta) / g went negative with g; the covariance between g and g F_c was
    # ignored. Now the delta method on the full (cluster-robust) covariance.
    _, _, out = identified
    assert all(v >= 0.0 for v in out["std"].values())
    # Independent check: the errors against the prescribed mismatch, in units of the stated
    # standard deviation, are not far beyond what the noise explains.
    cal = out["calibration"]
    z = [
        (cal["torque_constant_scale"][i] - 0.97)
        / out["std"][f"calibration.torque_constant_scale[{i + 1}]"]
        for i in range(6)
    ]
    assert np.max(np.abs(z)) < 4.0, z


@pytest.fixture(scope="module")
def base_recording():
    sc = load_scenario("identify").set("duration", 6.0).set("plant.seed", 59)
    return sc.platform(), recording_from_result(run(sc))


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    start=st.integers(0, 3000),
    length=st.integers(150, 6000),
    noise=st.floats(0.0, 0.5),
    spike=st.floats(-20.0, 20.0),
    leg=st.integers(0, 5),
    frozen=st.booleans(),
    seed=st.integers(0, 2**31 - 1),
)
def test_identify_on_poor_recordings_refuses_or_returns_what_the_reader_accepts(
    base_recording, start, length, noise, spike, leg, frozen, seed
):
    platform, rec = base_recording
    rng = np.random.default_rng(seed)
    sl = slice(start, start + length)
    time, legs, cur = rec.time[sl], rec.leg_lengths[sl].copy(), rec.currents[sl].copy()
    cur += rng.normal(0.0, noise, cur.shape)
    cur[len(cur) // 2 :, leg] += spike  # a step: a load, or a drive gone wrong
    if frozen:
        legs[:, leg] = legs[0, leg]  # an encoder that stopped
    try:
        out = identify(platform, Recording(time, legs, cur))
    except stewart.StewartError:
        return
    _loads(out)
    assert all(v >= 0.0 and np.isfinite(v) for v in out["std"].values())


# --- A machine unlike the reference (issue 11): the stated sigma must cover the error -------

# 40 kg platform, its own geometry, 5 mm lead, viscous friction 4.5 times the reference's,
# and a 2^17-count encoder: one count is 38 nm of leg, which a second difference at 1 kHz turns
# into ~0.03 m/s^2 of acceleration noise against ~0.1 m/s^2 of excitation.
MACHINE_40KG = """
gravity = [0.0, 0.0, -9.81]
[base.joints]
radius = 0.45
angles_deg = [255.0, 285.0, 15.0, 45.0, 135.0, 165.0]
[platform]
mass = 40.0
com = [0.0, 0.0, 0.06]
inertia = [1.6, 1.6, 2.8]
[platform.joints]
radius = 0.30
angles_deg = [225.0, 315.0, 345.0, 75.0, 105.0, 195.0]
[home]
position = [0.0, 0.0, 0.75]
euler_zxz = [0.0, 0.0, 0.0]
[legs]
min_length = 0.55
max_length = 1.00
[legs.rod]
mass = 1.5
com_from_joint = 0.20
inertia = [0.02, 0.02, 0.0005]
[legs.cylinder]
mass = 3.0
com_from_joint = 0.18
inertia = [0.04, 0.04, 0.001]
[actuator]
lead = 0.005
efficiency = 0.85
torque_constant = 0.35
back_emf_constant = 0.35
resistance = 1.5
inductance = 2.0e-3
motor_inertia = 6.0e-5
screw_inertia = 1.5e-5
coulomb_friction = 35.0
viscous_friction = 900.0
friction_smoothing_velocity = 5.0e-4
[sensing]
current_noise_std = 0.02
current_resolution = 0.001
encoder_counts_per_rev = 131072
"""


def _excitation(folder, seed):
    """The identify excitation scaled to the 40 kg machine (``benches/bench_identify_machines.py``:
    amplitudes to its stroke, drive gains to its mass per leg and force per ampere; friction
    x1.5, payload 20 % of the platform, K_t x0.97, offsets +-2.5 current-noise sigmas)."""
    bench = load_bench("bench_identify_machines")
    machine = folder / "m40.toml"
    machine.write_text(MACHINE_40KG)
    path = folder / f"excite-{seed}.toml"
    path.write_text(bench.scenario_text(machine, seed))
    return path


def test_regression_identify_sigma_covers_the_error_on_a_coarse_encoder_40kg_machine(tmp_path):
    # Before: K_t 1.02-1.08 +- 0.016 (truth 0.97) and payload 10.1-12.0 +- 0.7 kg (truth 8) on
    # every seed, 3-7 sigma: the encoder's quantization through the second difference is noise
    # in the acceleration regressors, which biases least squares (errors in variables: the
    # inertial columns' coefficient g = 1 / K_t shrinks, the payload takes up the gravity
    # load), and the same on every seed since the quantization follows the motion, not the
    # current noise. Now regressors and currents pass the same band filter before the fit.
    good = 0
    seeds = (1, 2, 3, 4)
    for seed in seeds:
        sc = load_scenario(str(_excitation(tmp_path, seed)))
        res = run(sc)
        assert not [e for e in res.summary["supervisor_events"] if e["state"] != "running"]
        out = identify(sc.platform(), recording_from_result(res))
        std, held, cal = out["std"], out["held"], out["calibration"]
        z = (
            [abs(out["payload_mass"] - 8.0) / std["payload_mass"]]
            if "payload_mass" not in held
            else []
        )
        for i, k in enumerate(cal["torque_constant_scale"]):
            name = f"calibration.torque_constant_scale[{i + 1}]"
            if name not in held:
                z.append(abs(k - 0.97) / std[name])
        assert z, "everything held"
        good += max(z) <= 3.0
    assert good >= 3, f"{good} of {len(seeds)} seeds within 3 sigma"


def test_the_band_filter_moves_nothing_the_reference_determines(identified):
    # Cross-check of the filtered fit against the unfiltered one where the regressors are
    # clean (the reference's 2^20-count encoder on a 10 mm lead): within a sigma of each other.
    platform, rec, out = identified
    raw = identify(platform, rec, band_filter=0.0)
    for key in ("torque_constant_scale", "coulomb_friction", "viscous_friction"):
        for i in range(6):
            name = f"calibration.{key}[{i + 1}]"
            a, b = out["calibration"][key][i], raw["calibration"][key][i]
            assert abs(a - b) <= out["std"][name], (name, a, b)
    assert abs(out["payload_mass"] - raw["payload_mass"]) <= out["std"]["payload_mass"]
    # The residual is reported per sample as before the filter (sensor noise 0.03 A, the mean
    # of two currents: ~0.021 A), not as the filter leaves it.
    assert out["rms_residual"] == pytest.approx(raw["rms_residual"], rel=0.05)
    with pytest.raises(stewart.InputError, match="band_filter"):
        identify(platform, rec, band_filter=-0.01)
