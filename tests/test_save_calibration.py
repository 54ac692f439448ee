"""What the online adaptation learnt, saved as a calibrated platform file (issue 11, section 2):
``stewart simulate|replay ... --save-calibration FILE`` and a controller started from the file.

The loop closed: paper-1khz (5 % more friction in the machine than in the platform file: 21 N
Coulomb and 210 N s/m per leg) with adaptation on, the calibration saved, and then the same
scenario with the saved file as the controller's platform and adaptation off. The simulated
machine is always the controller's platform file with the scenario's mismatch (docs/formats.md),
so the second run's machine is the saved file itself (friction scale 1): it differs from the
first one by what the adaptation got wrong, which is checked on its own (within 5 % of the
machine's). The same machine exactly is had by replaying the first run's recording through both
controllers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from stewart._core import InputError, ParameterError, Platform, adapted_platform_toml
from stewart.cli import main
from stewart.controller import load_controller
from stewart.platform import load_platform, preset_path
from stewart.replay import replay
from stewart.scenario import load_scenario
from stewart.simulate import SimulationResult, recording_from_result, run

MACHINE_COULOMB_N = 21.0
MACHINE_VISCOUS_N_S_M = 210.0


def _outside_contact(res: SimulationResult) -> np.ndarray:
    """Samples outside contact, after 1 s and from 4 s after each push ends (the return)."""
    t = res.column("time_s")
    applied = np.column_stack([res.column(f"applied_{a}_n") for a in ("fx", "fy", "fz")])
    free = (np.linalg.norm(applied, axis=1) == 0.0) & (t > 1.0)
    for push in res.summary["pushes"]:
        free &= ~((t >= push["end_s"]) & (t < push["end_s"] + 4.0))
    return np.asarray(free)


def _figures(res: SimulationResult) -> dict[str, float]:
    free = _outside_contact(res)
    dz = (res.column("true_z_m") - res.column("ref_z_m"))[free]
    return {
        "z_max_m": float(np.abs(dz).max()),
        "z_rms_m": float(np.sqrt(np.mean(dz**2))),
        "false_contact": float(res.summary["outside_contact"]["false_contact_fraction"]),
    }


@pytest.fixture(scope="module")
def loop(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Run paper-1khz through the CLI saving the calibration; then from the saved file."""
    folder = tmp_path_factory.mktemp("save_calibration")
    saved = folder / "adapted.toml"
    argv = ["simulate", "paper-1khz", "--out", str(folder / "run"), "--no-plots", "--quiet"]
    assert main([*argv, "--save-calibration", str(saved)]) == 0
    scenario = load_scenario("paper-1khz")
    adapted = run(scenario)  # the same run (seeded), for its log
    # The machine is the controller's file with the mismatch: with the saved file, no mismatch.
    second = scenario.copy().set("platform", str(saved)).set("mismatch.friction_scale", 1.0)
    from_file = run(second.set("estimator.adaptation.enabled", False))
    return {"scenario": scenario, "saved": saved, "adapted": adapted, "from_file": from_file}


def test_the_saved_friction_is_the_machines_within_5_percent(loop: dict[str, Any]) -> None:
    cal = load_platform(loop["saved"]).parameters()["calibration"]
    assert np.allclose(cal["coulomb_friction"], MACHINE_COULOMB_N, rtol=0.05)
    assert np.allclose(cal["viscous_friction"], MACHINE_VISCOUS_N_S_M, rtol=0.05)
    # Measured 2026-12-16: Coulomb 20.14-20.88 N, viscous 208.7-217.9 N s/m.


def test_the_saved_file_is_the_platform_file_plus_what_was_learnt(loop: dict[str, Any]) -> None:
    nominal = loop["scenario"].platform()
    saved = load_platform(loop["saved"])
    learnt = loop["adapted"].adaptation()
    n, s = nominal.parameters(), saved.parameters()
    a = n["actuator"]
    cal = s["calibration"]
    assert np.allclose(cal["coulomb_friction"], a["coulomb_friction"] + learnt["coulomb"])
    assert np.allclose(cal["viscous_friction"], a["viscous_friction"] + learnt["viscous"])
    # A constant leg force is a current offset through the leg's force per ampere.
    assert np.allclose(cal["current_offset"], learnt["offset"] / nominal.force_per_amp, atol=1e-12)
    assert cal["torque_constant_scale"] == [1.0] * 6
    for section in ("platform", "actuator", "legs", "base", "home", "sensing"):
        assert s[section] == n[section], section


def test_a_controller_started_from_the_saved_file_estimates_as_well_without_adapting(
    loop: dict[str, Any],
) -> None:
    adapted, from_file = _figures(loop["adapted"]), _figures(loop["from_file"])
    # Measured 2026-12-16: adapting from the nominal file z max 3.6 mm, rms 1.9 mm, false
    # contact 3.2 %; from the saved file, not adapting, 4.6 mm, 1.5 mm, 1.7 % (the nominal file
    # on a machine exactly the file, not adapting: 4.1 mm, 1.5 mm, 1.7 %: the estimate's noise).
    assert from_file["z_max_m"] < adapted["z_max_m"] + 1.5e-3
    assert from_file["z_rms_m"] < 1.3 * adapted["z_rms_m"]
    assert from_file["false_contact"] <= adapted["false_contact"] + 0.005
    # Against the nominal file without adapting: 28 mm and 53 %.
    assert from_file["z_max_m"] < 6e-3
    assert not np.any(loop["from_file"].adaptation()["coulomb"])


def test_on_the_same_machine_the_saved_file_estimates_as_well_as_adapting(
    loop: dict[str, Any],
) -> None:
    # The first run's recording (its machine: 21 N, 210 N s/m) through both controllers.
    res = loop["adapted"]
    rec = recording_from_result(res)
    applied = np.column_stack([res.column(f"applied_{a}_n") for a in ("fx", "fy", "fz")])
    free = _outside_contact(res)
    scenario = loop["scenario"]
    errors = {}
    for name, platform, adapt in [
        ("adapting", None, True),
        ("saved", load_platform(loop["saved"]), False),
    ]:
        sc = scenario.copy().set("estimator.adaptation.enabled", adapt)
        est = replay(load_controller(sc, platform), rec).wrench_est[:, :3]
        errors[name] = (est - applied)[free & np.isfinite(est).all(axis=1), 2]
    rms = {k: float(np.sqrt(np.mean(e**2))) for k, e in errors.items()}
    # Measured 2026-12-16: fz rms 5.08 N adapting, 4.81 N from the saved file; bias 0.42 / 0.02 N.
    assert rms["saved"] <= 1.05 * rms["adapting"]
    assert abs(float(errors["saved"].mean())) < 1.0


def test_replay_saves_what_its_controller_learnt(loop: dict[str, Any], tmp_path: Path) -> None:
    recording = loop["saved"].parent / "run" / "recording.csv"
    saved = tmp_path / "replayed.toml"
    out = tmp_path / "replay.csv"
    argv = ["replay", str(recording), "--scenario", "paper-1khz", "--out", str(out)]
    assert main([*argv, "--save-calibration", str(saved)]) == 0
    assert saved.read_text(encoding="utf-8").startswith("# Calibrated online")
    # The recording holds the run's measurements to 10 digits: the same corrections.
    a = load_platform(saved).parameters()["calibration"]
    b = load_platform(loop["saved"]).parameters()["calibration"]
    for key in ("coulomb_friction", "viscous_friction"):
        assert np.allclose(a[key], b[key], rtol=1e-6), key


def _scenario_file(folder: Path, platform: str, duration: float, extra: str = "") -> Path:
    """paper-1khz, shortened, on ``platform``, with ``extra`` TOML appended."""
    base = Path(load_scenario("paper-1khz").source).read_text(encoding="utf-8")
    text = base.replace('platform = "../presets/reference.toml"', f'platform = "{platform}"')
    path = folder / "scenario.toml"
    path.write_text(text.replace("duration = 15.0", f"duration = {duration}") + extra, "utf-8")
    return path


def test_without_adaptation_the_saved_file_holds_the_platform_files_drive(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # And says so (before: a file headed "Calibrated online" and not a word that nothing was
    # learnt).
    extra = "\n[estimator.adaptation]\nenabled = false\n"
    scenario = _scenario_file(tmp_path, "reference", 1.0, extra)
    saved = tmp_path / "cal.toml"
    argv = ["simulate", str(scenario), "--out", str(tmp_path / "run"), "--no-plots", "--quiet"]
    assert main([*argv, "--save-calibration", str(saved)]) == 0
    assert "the adaptation learnt nothing" in capsys.readouterr().out
    assert "# The adaptation learnt nothing" in saved.read_text()
    a = load_platform("reference").parameters()["actuator"]
    cal = load_platform(saved).parameters()["calibration"]
    assert cal["coulomb_friction"] == [a["coulomb_friction"]] * 6
    assert cal["viscous_friction"] == [a["viscous_friction"]] * 6
    assert cal["current_offset"] == [0.0] * 6


def test_a_file_the_reader_would_refuse_is_refused_naming_the_field(platform: Platform) -> None:
    zeros = np.zeros(6)
    coulomb = np.array([0.0, 0.0, -1e3, 0.0, 0.0, 0.0])
    with pytest.raises(ParameterError, match=r"calibration\.coulomb_friction.*3"):
        adapted_platform_toml(platform, coulomb, zeros, zeros)
    with pytest.raises(ParameterError, match=r"calibration\.current_offset"):
        adapted_platform_toml(platform, zeros, zeros, np.full(6, 1e9))
    with pytest.raises(InputError, match="`viscous` must be finite"):
        adapted_platform_toml(platform, zeros, np.full(6, np.nan), zeros)
    with pytest.raises(InputError, match="`offset` must have shape"):
        adapted_platform_toml(platform, zeros, zeros, np.zeros(5))
    with pytest.raises(InputError, match="`coulomb` must have shape"):
        adapted_platform_toml(platform, np.zeros((2, 6)), zeros, zeros)


def test_the_cli_refuses_a_calibration_it_cannot_write_and_writes_none(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A file without friction, a machine without friction: the adaptation learns noise, some of
    # it negative, and a negative friction is what the reader refuses.
    text = preset_path("reference").read_text(encoding="utf-8")
    frictionless = tmp_path / "frictionless.toml"
    frictionless.write_text(
        text.replace("coulomb_friction = 20.0", "coulomb_friction = 0.0").replace(
            "viscous_friction = 200.0", "viscous_friction = 0.0"
        ),
        encoding="utf-8",
    )
    assert load_platform(frictionless).parameters()["actuator"]["coulomb_friction"] == 0.0
    scenario = _scenario_file(tmp_path, "frictionless.toml", 4.0)
    saved = tmp_path / "cal.toml"
    argv = ["simulate", str(scenario), "--out", str(tmp_path / "run"), "--no-plots", "--quiet"]
    assert main([*argv, "--save-calibration", str(saved)]) == 2
    err = capsys.readouterr().err
    assert "ParameterError" in err and "calibration." in err and "friction" in err
    assert not saved.exists()


@pytest.mark.parametrize("where", ["input", "inside_out", "same_as_out"])
def test_the_cli_refuses_a_calibration_path_onto_an_input_or_the_other_output(
    where: str, loop: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recording = loop["saved"].parent / "run" / "recording.csv"
    before = recording.read_bytes()
    if where == "inside_out":
        argv = ["simulate", "paper-1khz", "--out", str(tmp_path / "run"), "--no-plots"]
        argv += ["--save-calibration", str(tmp_path / "run" / "cal.toml")]
    else:
        out = tmp_path / "replay.csv"
        target = recording if where == "input" else out
        argv = ["replay", str(recording), "--scenario", "paper-1khz", "--out", str(out)]
        argv += ["--save-calibration", str(target)]
    assert main(argv) == 2
    assert "--save-calibration" in capsys.readouterr().err
    assert recording.read_bytes() == before
    assert not (tmp_path / "run").exists()


def test_a_learnt_breakaway_is_saved_as_the_files_stribeck_friction(tmp_path: Path) -> None:
    # A machine whose friction rises to 1.5 times its Coulomb level below 10 mm/s (the file's
    # Stribeck velocity): 10.5 N of breakaway per leg beyond the file, which has none. The
    # adaptation's Stribeck term learns it (measured: 6.1-11.2 N per leg, mean 8.0 N, on this
    # seed; 7.5-14.0 N on seed 2) and the CLI writes it as the file's `stribeck_friction`.
    scenario = _scenario_file(tmp_path, "reference", 15.0)
    text = scenario.read_text(encoding="utf-8")
    scenario.write_text(
        text.replace("friction_scale = 1.05", "friction_scale = 1.05\nstribeck_ratio = 1.5"),
        encoding="utf-8",
    )
    saved = tmp_path / "cal.toml"
    argv = ["simulate", str(scenario), "--out", str(tmp_path / "run"), "--no-plots", "--quiet"]
    assert main([*argv, "--save-calibration", str(saved)]) == 0
    learnt = run(load_scenario(str(scenario))).adaptation()["stribeck"]
    cal = load_platform(saved).parameters()["calibration"]
    assert np.allclose(cal["stribeck_friction"], learnt, rtol=1e-12, atol=0.0)
    assert 0.5 * 10.5 < learnt.mean() < 1.4 * 10.5 and learnt.min() > 3.0, learnt


def test_a_stribeck_argument_of_the_wrong_shape_is_refused_naming_it(platform: Platform) -> None:
    zeros = np.zeros(6)
    with pytest.raises(InputError, match="`stribeck` must have shape"):
        adapted_platform_toml(platform, zeros, zeros, zeros, np.zeros(7))
    with pytest.raises(InputError, match="`stribeck` must be finite"):
        adapted_platform_toml(platform, zeros, zeros, zeros, np.full(6, np.inf))
    # None or zeros: the file's Stribeck term as it is (none here).
    for none in (None, zeros):
        text = adapted_platform_toml(platform, zeros, zeros, zeros, none)
        assert "stribeck_friction" not in text
