"""The platform file's Stribeck term (`actuator.stribeck_friction`, `.stribeck_velocity`): the
model's friction law with a breakaway, on the machine and in the controller's model alike."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import stewart
from stewart.scenario import load_scenario
from stewart.simulate import run

PRESET = Path("presets/reference.toml")
SMOOTHING = "friction_smoothing_velocity = 1.0e-3"


def _platform_file(tmp_path: Path, extra: str) -> Path:
    text = PRESET.read_text()
    assert SMOOTHING in text
    out = tmp_path / "stribeck.toml"
    out.write_text(text.replace(SMOOTHING, f"{extra}\n{SMOOTHING}", 1))
    return out


def test_the_platform_s_friction_force_has_the_file_s_breakaway(tmp_path):
    plain = stewart.Platform.from_toml(PRESET.read_text())
    p = stewart.Platform.from_toml(
        _platform_file(tmp_path, "stribeck_friction = 6.0\nstribeck_velocity = 0.01").read_text()
    )
    v = np.repeat(np.array([-0.05, -0.01, -0.002, 0.0, 0.002, 0.01, 0.05])[:, None], 6, axis=1)
    extra = np.asarray(p.friction_force(v)) - np.asarray(plain.friction_force(v))
    want = 6.0 * np.exp(-((v / 0.01) ** 2)) * np.tanh(v / 1e-3)
    assert np.abs(extra - want).max() < 1e-9
    act = p.parameters()["actuator"]
    assert act["stribeck_friction"] == 6.0 and act["stribeck_velocity"] == 0.01
    assert plain.parameters()["actuator"]["stribeck_friction"] == 0.0


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ("stribeck_friction = -25.0", "actuator.stribeck_friction"),
        ("stribeck_velocity = 0.0", "actuator.stribeck_velocity"),
        ('stribeck_velocity = "slow"', "stribeck_velocity"),
    ],
)
def test_a_bad_stribeck_term_in_a_platform_file_is_refused_naming_it(tmp_path, extra, field):
    with pytest.raises(stewart.StewartError, match=field):
        stewart.Platform.from_toml(_platform_file(tmp_path, extra).read_text())


def _slow_x_sine(platform: Path | None, ratio: float):
    # The 20 mm, 0.2 Hz x sine of test_stribeck_plant (legs at 10 mm/s at most) at z = 1.6 m,
    # 10 s, no push, adaptation at its defaults; the machine's rise r (10 mm/s) from the
    # mismatch, or the platform file's own term.
    sc = (
        load_scenario("scenarios/paper-1khz.toml")
        .set("duration", 10.0)
        .set("plant.seed", 1)
        .set("reference.x", {"kind": "sine", "offset": 0.0, "amplitude": 0.02, "frequency_hz": 0.2})
        .set("reference.z", {"kind": "constant", "value": 1.6})
        .set("wrench", [])
        .set("mismatch.stribeck_ratio", ratio)
    )
    if platform is not None:
        sc.set("platform", str(platform))
    return run(sc)


def _free_deviation(res) -> float:
    t = res.column("time_s")
    free = t > 5.0
    return max(
        float(np.abs(res.column(f"true_{a}_m") - res.column(f"ref_{a}_m"))[free].max())
        for a in "xyz"
    )


def test_a_model_that_knows_the_breakaway_holds_a_slow_sine(tmp_path):
    # The same machine twice (Coulomb 20 N x friction_scale, a 30 % breakaway over 10 mm/s):
    # once the rise is the mismatch (the model's law lacks it), once it is in the platform file
    # (the model has it). The scenario's friction_scale scales the file's term with the
    # Coulomb level, so the two machines' laws are the same.
    scale = load_scenario("scenarios/paper-1khz.toml").get("mismatch.friction_scale")
    fst = 0.3 * 20.0
    unknown = _slow_x_sine(None, 1.3)
    known = _slow_x_sine(
        _platform_file(tmp_path, f"stribeck_friction = {fst}\nstribeck_velocity = 0.01"), 1.0
    )
    # Measured: the unknown rise, read as a force against the motion, lags the sine by ~10 mm;
    # known, it is the model's own friction and the platform follows its reference.
    dev_unknown, dev_known = _free_deviation(unknown), _free_deviation(known)
    assert dev_unknown > 0.005
    assert dev_known < 0.1 * dev_unknown
    assert scale > 0.0


@pytest.mark.parametrize("integrator", ["fast", "fine"])
def test_the_file_s_term_and_the_mismatch_s_rise_are_the_same_machine(tmp_path, integrator):
    # In position mode (compliance held off: the controller's model does not steer the motion)
    # the machine with the rise from the mismatch and the one with it in its platform file
    # draw the same currents: the plant evaluates the file's term as the mismatch's factor.
    fst = 0.3 * 20.0
    file = _platform_file(tmp_path, f"stribeck_friction = {fst}\nstribeck_velocity = 0.01")
    runs = []
    for platform, ratio in [(None, 1.3), (file, 1.0)]:
        sc = (
            load_scenario("scenarios/paper-1khz.toml")
            .set("duration", 3.0)
            .set("plant.integrator", integrator)
            .set(
                "reference.x",
                {"kind": "sine", "offset": 0.0, "amplitude": 0.02, "frequency_hz": 0.2},
            )
            .set("estimator.adaptation.warmup", 100.0)
            .set("mismatch.stribeck_ratio", ratio)
        )
        if platform is not None:
            sc.set("platform", str(platform))
        runs.append(run(sc))
    a, b = runs
    for i in range(1, 7):
        da = np.abs(a.column(f"current_raw_{i}_a") - b.column(f"current_raw_{i}_a")).max()
        assert da < 1e-6
    assert np.abs(a.column("true_x_m") - b.column("true_x_m")).max() < 1e-9


def test_identify_holds_the_file_s_term_and_fits_the_rest_around_it(tmp_path):
    # The identify scenario (offsets, K_t, payload mismatched) on a machine with the file's
    # 10 N breakaway, its friction otherwise the file's (20 N, 200 N s/m). Measured (seed 17):
    # held, Coulomb 19.9-20.3 N and viscous 197-201 N s/m; a file without the term absorbs the
    # breakaway: Coulomb 20.5-21.1 N, viscous 188-197 N s/m.
    from stewart.recording import identify
    from stewart.simulate import recording_from_result

    file = _platform_file(tmp_path, "stribeck_friction = 10.0")
    sc = (
        load_scenario("identify")
        .set("plant.seed", 17)
        .set("mismatch.friction_scale", 1.0)
        .set("platform", str(file))
    )
    rec = recording_from_result(run(sc))
    held = identify(sc.platform(), rec)
    plain = identify(stewart.Platform.from_toml(PRESET.read_text()), rec)
    err = {
        name: max(
            np.abs(np.asarray(out["calibration"]["coulomb_friction"]) / 20.0 - 1.0).max(),
            np.abs(np.asarray(out["calibration"]["viscous_friction"]) / 200.0 - 1.0).max(),
        )
        for name, out in (("held", held), ("plain", plain))
    }
    assert err["held"] < 0.03
    assert err["plain"] > 1.5 * err["held"]
    # The calibrated file keeps the term (the actuator section's, none per leg).
    cal = stewart.Platform.from_toml(held["platform_toml"])
    assert cal.parameters()["actuator"]["stribeck_friction"] == 10.0
    assert "stribeck_friction" not in cal.parameters()["calibration"]


@pytest.fixture(scope="module")
def stribeck_recording():
    # The identify scenario's machine (friction x1.5: Coulomb 30 N, viscous 300 N s/m; offsets,
    # K_t x0.97, 24 kg payload) with a 50 % breakaway over 20 mm/s: F_st = 15 N per leg.
    from stewart.simulate import recording_from_result

    sc = (
        load_scenario("identify")
        .set("plant.seed", 17)
        .set("mismatch.stribeck_ratio", 1.5)
        .set("mismatch.stribeck_velocity", 0.02)
    )
    return recording_from_result(run(sc))


def test_identify_fits_the_breakaway_when_asked(stribeck_recording):
    # Measured (seed 17): held (the file has none), Coulomb 30.3-37.1 N and viscous 260-298
    # N s/m absorb it; fitted at the true v_st, Coulomb 29.7-30.7, viscous 295-302, F_st
    # 13.7-16.0 N; `auto` finds 20 mm/s on the grid.
    from stewart.recording import identify

    plain = stewart.Platform.from_toml(PRESET.read_text())
    held = identify(plain, stribeck_recording)
    fitted = identify(plain, stribeck_recording, stribeck=0.02)
    auto = identify(plain, stribeck_recording, stribeck="auto")

    def friction_error(out) -> float:
        cal = out["calibration"]
        return max(
            np.abs(np.asarray(cal["coulomb_friction"]) / 30.0 - 1.0).max(),
            np.abs(np.asarray(cal["viscous_friction"]) / 300.0 - 1.0).max(),
        )

    assert "stribeck_friction" not in held["calibration"]
    assert friction_error(held) > 0.05
    assert friction_error(fitted) < 0.03
    np.testing.assert_allclose(fitted["calibration"]["stribeck_friction"], 15.0, rtol=0.15)
    assert fitted["calibration"]["stribeck_velocity"] == 0.02
    assert fitted["rms_residual"] < held["rms_residual"]
    assert auto["calibration"]["stribeck_velocity"] == 0.02
    assert len(auto["stribeck_search"]) == 9
    # Each leg's uncertainty is reported, and covers the truth within 4 sigma.
    for i, value in enumerate(fitted["calibration"]["stribeck_friction"]):
        sigma = fitted["std"][f"calibration.stribeck_friction[{i + 1}]"]
        assert 0.0 < sigma < 3.0 and abs(value - 15.0) < 4.0 * sigma + 0.5
    # The calibrated file carries the fitted term per leg, with its velocity.
    cal = stewart.Platform.from_toml(fitted["platform_toml"]).parameters()["calibration"]
    np.testing.assert_allclose(cal["stribeck_friction"], fitted["calibration"]["stribeck_friction"])
    assert cal["stribeck_velocity"] == 0.02


def test_the_fitted_breakaway_removes_the_slow_motion_phantom_force(stribeck_recording):
    # An independent recording on the same machine (another seed): a slow 20 mm x sine in
    # position mode, estimated offline (momentum) with each calibrated file. Measured: the
    # slow part of the estimate (0.25 s mean) 4.4-4.6 N RMS with the breakaway held, 1.4-1.7 N
    # fitted, as on a machine without one (1.3-1.7 N);
    # `python benches/bench_stribeck_model.py --part identify`.
    from stewart.recording import estimate, identify
    from stewart.simulate import recording_from_result

    plain = stewart.Platform.from_toml(PRESET.read_text())
    sine = (
        load_scenario("identify")
        .set("plant.seed", 117)
        .set("mismatch.stribeck_ratio", 1.5)
        .set("mismatch.stribeck_velocity", 0.02)
        .set("controller.compliance", False)
        .set("duration", 10.0)
        .set(
            "reference",
            {
                "x": {"kind": "sine", "offset": 0.0, "amplitude": 0.02, "frequency_hz": 0.2},
                "z": {"kind": "constant", "value": 1.6},
            },
        )
    )
    rec = recording_from_result(run(sine))
    keep = (rec.time > 2.0) & (rec.time < 9.5)

    def slow_rms(out) -> float:
        w = np.nan_to_num(estimate(stewart.Platform.from_toml(out["platform_toml"]), rec).wrench)
        k = np.ones(250) / 250
        slow = np.column_stack([np.convolve(w[:, j], k, mode="same") for j in range(3)])
        return float(np.sqrt(np.mean(slow[keep] ** 2)))

    held = slow_rms(identify(plain, stribeck_recording))
    fitted = slow_rms(identify(plain, stribeck_recording, stribeck=0.02))
    assert fitted < 2.5 and held > 1.8 * fitted


@pytest.mark.parametrize("bad", [0.0, -0.01, 20.0, float("nan")])
def test_a_bad_stribeck_velocity_to_fit_at_is_refused_naming_it(stribeck_recording, bad):
    from stewart.recording import identify

    with pytest.raises(stewart.StewartError, match="stribeck_velocity"):
        identify(stewart.Platform.from_toml(PRESET.read_text()), stribeck_recording, stribeck=bad)


def test_cli_identify_stribeck(stribeck_recording, tmp_path, capsys):
    from stewart.cli import main
    from stewart.recording import write_recording

    path = tmp_path / "rec.csv"
    write_recording(stribeck_recording, path)
    out = tmp_path / "cal.toml"
    assert main(["identify", str(path), "--out", str(out), "--stribeck", "0.02"]) == 0
    text = capsys.readouterr().out
    assert "Stribeck friction at v_st = 20 mm/s" in text
    assert "stribeck_friction" in out.read_text()
    assert main(["identify", str(path), "--out", str(out), "--stribeck", "fast"]) == 2
    assert "--stribeck" in capsys.readouterr().err


def test_the_stribeck_grid_is_identify_at_each_velocity(stribeck_recording):
    # `stribeck="auto"` prepares the recording once (the core's grid): each entry is exactly
    # what `identify` returns at that velocity, a refused velocity its error (not raised).
    from stewart._core import identify as core_identify
    from stewart._core import identify_stribeck_grid

    plain = stewart.Platform.from_toml(PRESET.read_text())
    rec = stribeck_recording
    args = (plain, rec.time, rec.leg_lengths, rec.currents)
    grid = identify_stribeck_grid(*args, [0.02, 0.0, 0.005], band_filter=0.02)
    assert len(grid) == 3
    for v, entry in zip((0.02, 0.005), (grid[0], grid[2]), strict=True):
        alone = core_identify(*args, stribeck_velocity=v, band_filter=0.02)
        assert isinstance(entry, dict) and repr(entry) == repr(alone)
    assert isinstance(grid[1], stewart.StewartError)
    with pytest.raises(type(grid[1])) as alone_error:
        core_identify(*args, stribeck_velocity=0.0, band_filter=0.02)
    assert str(grid[1]) == str(alone_error.value) and "stribeck_velocity" in str(grid[1])
    assert identify_stribeck_grid(*args, []) == []
    for bad in (0.02, [[0.02]]):
        with pytest.raises(stewart.InputError, match="velocities"):
            identify_stribeck_grid(*args, bad)
    with pytest.raises(stewart.InputError, match="band_filter"):
        identify_stribeck_grid(*args, [0.02], band_filter=-1.0)
    # What every velocity would refuse alike is raised, as `identify` raises it.
    with pytest.raises(stewart.StewartError, match="at least 200 samples"):
        identify_stribeck_grid(
            plain, rec.time[:150], rec.leg_lengths[:150], rec.currents[:150], [0.02]
        )
