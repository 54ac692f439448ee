"""Regressions of the twentieth hostile review (the calibration workflow: `stewart identify`,
calibrated platform files, `--save-calibration`)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from stewart import ParameterError
from stewart.cli import main
from stewart.platform import load_platform, preset_path
from stewart.recording import write_recording
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run


@pytest.fixture(scope="module")
def free_motion(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The identify scenario's recording (20 s of free motion at 1 kHz)."""
    path = tmp_path_factory.mktemp("review20") / "recording.csv"
    write_recording(recording_from_result(run(load_scenario("identify"))), path)
    return path


def test_regression_save_calibration_onto_the_out_folder_was_refused_only_after_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: `--out RUN --save-calibration RUN` (a path that did not exist yet) passed the
    # checks made before any work; the run was simulated and written as the folder RUN, and
    # only then was the calibration refused ("is a folder; give a file name").
    run = tmp_path / "run"
    argv = ["simulate", "paper-1khz", "--out", str(run), "--no-plots", "--quiet"]
    assert main([*argv, "--save-calibration", str(run)]) == 2
    err = capsys.readouterr().err
    assert "--save-calibration" in err and "--out folder" in err
    assert not run.exists()  # refused before the run


@pytest.mark.parametrize(
    "name", ["rec\nx = 1.csv", "rec\x01.csv", os.fsdecode(b"Messung_\xe4.csv")]
)
def test_regression_identify_wrote_a_file_its_reader_refuses_from_the_recordings_name(
    name: str, free_motion: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: the header comment took the recording's path as typed. A newline in it ended the
    # comment and the rest of the name became a line of TOML: the file was written, exit 0,
    # and `stewart info` on it said "TOML parse error at line 2"; a control character was
    # refused the same way; a name that is not UTF-8 (a Latin-1 file name) ended in a
    # traceback (UnicodeEncodeError) and no file.
    if sys.platform == "darwin" and "\udce4" in name:
        pytest.skip("macOS file names are UTF-8")
    recording = tmp_path / name
    recording.write_bytes(free_motion.read_bytes())
    out = tmp_path / "calibrated.toml"
    assert main(["identify", str(recording), "--out", str(out)]) == 0
    capsys.readouterr()
    calibrated = load_platform(out)  # read back as the user reads it
    assert "calibration" in calibrated.parameters()
    header = out.read_text(encoding="utf-8").splitlines()[0]
    assert header.startswith("# Calibrated by `stewart identify ")
    assert main(["info", str(out)]) == 0


def test_regression_replay_refused_to_save_a_calibration_for_a_newline_in_the_recordings_name(
    free_motion: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: the replay ran and wrote its CSV, then the calibration, read back with its header,
    # was refused as "TOML parse error at line 2" (exit 2, no file): the name's newline.
    recording = tmp_path / "rec\nx = 1.csv"
    recording.write_bytes(free_motion.read_bytes())
    saved = tmp_path / "saved.toml"
    argv = ["replay", str(recording), "--scenario", "paper-1khz", "--out", str(tmp_path / "r.csv")]
    assert main([*argv, "--save-calibration", str(saved)]) == 0
    capsys.readouterr()
    assert "calibration" in load_platform(saved).parameters()


def _calibrated_file(
    path: Path, coulomb: float, viscous: float, offsets: list[float], kt_scale: float
) -> Path:
    """Write the reference platform with a ``[calibration]`` of these values on every leg."""
    text = preset_path("reference").read_text(encoding="utf-8")
    text += (
        f"\n[calibration]\ncoulomb_friction = {[coulomb] * 6}\n"
        f"viscous_friction = {[viscous] * 6}\n"
        f"current_offset = {list(offsets)}\n"
        f"torque_constant_scale = {[kt_scale] * 6}\n"
    )
    path.write_text(text, encoding="utf-8")
    return path


def test_regression_info_on_a_calibrated_file_printed_the_nominal_drives_currents(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: `stewart info CALIBRATED.toml` printed, at home and at rest, the current of the
    # actuator section's K_t without the calibration's factors and offsets: 0.555 A on every
    # leg of the identify scenario's file where its model expects 0.621 / 0.521 A (K_t x0.97,
    # offsets +-0.05 A), the numbers to compare with the machine's at rest.
    path = _calibrated_file(tmp_path / "calibrated.toml", 30.0, 300.0, [0.05, -0.05] * 3, 0.97)
    assert main(["info", str(path)]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    rows = [r for r in rows if len(r) == 5 and r[0].isdigit()]
    printed = np.array([float(r[4]) for r in rows])
    p = load_platform(path)
    zero = np.zeros(6)
    forces = p.inverse_dynamics(p.home_position, p.home_rotation, zero, zero)
    scale, offset = np.full(6, 0.97), np.array([0.05, -0.05] * 3)
    expected = p.motor_torque_to_current(p.leg_force_to_motor_torque(forces)) / scale + offset
    np.testing.assert_allclose(printed, expected, atol=1e-5)


def test_regression_docs_said_identify_does_not_fit_a_stribeck_term(
    free_motion: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # docs/formats.md said a Stribeck term "is held at its value in the fit ...: `identify`
    # does not fit it", which `--stribeck V|auto` does: the file then holds it per leg.
    out = tmp_path / "calibrated.toml"
    assert main(["identify", str(free_motion), "--out", str(out), "--stribeck", "0.02"]) == 0
    capsys.readouterr()
    cal = load_platform(out).parameters()["calibration"]
    assert len(cal["stribeck_friction"]) == 6 and cal["stribeck_velocity"] == 0.02


def test_regression_docs_said_a_calibrated_file_is_the_simulated_machine_offsets_included(
    tmp_path: Path,
) -> None:
    # docs/formats.md said the simulated machine is the scenario's platform file with the
    # mismatch; a calibrated file's current offsets are not given to it (the model's reading
    # of the sensors; the machine's are `mismatch.current_offset`), so a controller on the
    # same file subtracts offsets the machine does not have. Now documented, with this run.
    path = _calibrated_file(tmp_path / "offsets.toml", 20.0, 200.0, [0.05] * 6, 1.0)
    sc = load_scenario("paper-1khz").set("duration", 6.0).set("platform", str(path))
    sc = sc.set("mismatch.friction_scale", 1.0)
    alone = run(sc).summary["outside_contact"]
    with_offsets = run(sc.set("mismatch.current_offset", [0.05] * 6)).summary["outside_contact"]
    # Measured: 135 N rms of fz and contact throughout; 4.5 N and none with the mismatch.
    assert alone["false_contact_fraction"] > 0.9 and alone["estimate_rms_n"]["fz"] > 100.0
    assert with_offsets["false_contact_fraction"] < 0.05
    assert with_offsets["estimate_rms_n"]["fz"] < 10.0


@pytest.mark.parametrize(
    ("edit", "said"),
    [
        ("coulomb_friction = [-1.5,", "`calibration.coulomb_friction` of leg 1 = -1.5: must be"),
        ("current_offset = [150.0,", "`calibration.current_offset` of leg 1 = 150: must be"),
        ("torque_constant_scale = [0.4,", "`calibration.torque_constant_scale` of leg 1 = 0.4"),
    ],
)
def test_regression_an_edited_calibration_was_refused_as_must_be_finite_without_its_value(
    edit: str, said: str, tmp_path: Path
) -> None:
    # Before: "invalid parameter `calibration.coulomb_friction` of leg 1: must be finite
    # (friction >= 0, |offset| <= 100 A, scale in (0.5, 2))" for a friction of -1.5 N, an
    # offset of 150 A (a unit mistake, mA) or a K_t factor of 0.4 alike: neither the value nor
    # which rule, where docs/platform-file.md promises both.
    text = preset_path("reference").read_text(encoding="utf-8")
    text += (
        "\n[calibration]\ncoulomb_friction = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]\n"
        "viscous_friction = [200.0, 200.0, 200.0, 200.0, 200.0, 200.0]\n"
        "current_offset = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
        "torque_constant_scale = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n"
    )
    key = edit.split(" =")[0]
    start = text.index(f"\n{key} = [", text.index("[calibration]")) + 1
    text = text[:start] + edit + text[text.index(",", start) + 1 :]
    path = tmp_path / "edited.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError) as err:
        load_platform(path)
    assert said in str(err.value) and str(path) in str(err.value)


def test_regression_a_time_column_of_shape_n_1_was_reported_as_other_shapes():
    # Before: "... got n = 20001, leg_lengths [20001], currents [20001]": the leading
    # dimensions only, the time's shape not at all, for a time array of shape (20001, 1).
    from stewart import InputError
    from stewart.identify import identify_arrays

    n = 2001
    with pytest.raises(InputError) as info:
        identify_arrays(
            load_platform("reference"), np.zeros((n, 1)), np.ones((n, 6)), np.zeros((n, 6))
        )
    assert str(info.value).endswith("got time (2001, 1), leg_lengths (2001, 6), currents (2001, 6)")


def test_regression_a_stribeck_velocity_in_mm_s_was_refused_for_another_reason(tmp_path):
    # `stewart identify REC --stribeck 10` (10 mm/s typed as m/s): before, the fit ran and was
    # refused with "the model does not explain the recording"; now the velocity itself is
    # refused, with the recording's fastest leg speed.
    from stewart import InputError
    from stewart.identify import identify_arrays

    t = np.arange(2001) * 1e-3
    legs = 1.7 + 0.05 * np.sin(2.0 * t)[:, None] * np.ones(6)
    with pytest.raises(
        InputError,
        match=r"`stribeck_velocity` \(--stribeck\) = 10 m/s is above every leg speed .* 0\.1 m/s",
    ):
        identify_arrays(load_platform("reference"), t, legs, np.zeros((2001, 6)), stribeck=10.0)


def test_regression_platform_parameters_left_out_frames_and_limits(tmp_path):
    # Before: `Platform.parameters()` had neither `[frames]` nor `[limits]`, which the file and
    # a written calibration keep: a program rebuilding the file from the dict lost them.
    text = preset_path("reference").read_text()
    text += "\n[frames]\ntool = { position = [0.0, 0.0, 0.12], euler_zxz = [0.0, 0.0, 0.0] }\n"
    path = tmp_path / "p.toml"
    path.write_text(text)
    params = load_platform(path).parameters()
    assert params["frames"] == {
        "tool": {"position": [0.0, 0.0, 0.12], "euler_zxz": [0.0, 0.0, 0.0]}
    }
    assert params["limits"]["max_leg_force"] == 10000.0
    assert "frames" not in load_platform("reference").parameters()
