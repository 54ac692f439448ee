"""The machine from its own platform file (`plant.platform`): the controller on one file, the
simulated machine on another. The first loop test of a calibrated file against the machine it
was fitted on, not against a copy of itself."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import stewart
from stewart.scenario import ScenarioError, load_scenario
from stewart.simulate import recording_from_result, run

PRESET = Path("presets/reference.toml").resolve()
SMOOTHING = "friction_smoothing_velocity = 1.0e-3"


def _short(**fields):
    sc = load_scenario("scenarios/paper-1khz.toml").set("duration", 2.0)
    for key, value in fields.items():
        sc.set(key.replace("__", "."), value)
    return sc


def _machine_file(tmp_path: Path, friction: float = 1.0, stribeck: str = "") -> Path:
    """The reference with its friction times ``friction`` and an optional Stribeck term."""
    act = stewart.Platform.from_toml(PRESET.read_text()).parameters()["actuator"]
    text = PRESET.read_text()
    for key in ("coulomb_friction", "viscous_friction"):
        text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {act[key] * friction!r}", text, count=1)
    if stribeck:
        assert SMOOTHING in text
        text = text.replace(SMOOTHING, f"{stribeck}\n{SMOOTHING}", 1)
    out = tmp_path / "machine.toml"
    out.write_text(text)
    return out


def test_the_controller_s_own_file_as_the_machine_is_the_same_run():
    alone = run(_short())
    same = run(_short(plant__platform=str(PRESET)))
    np.testing.assert_array_equal(alone.data, same.data)


def test_a_machine_file_with_more_friction_is_the_friction_mismatch(tmp_path):
    # The shipped scenario's 5 % more friction, once as the mismatch, once in the machine's
    # file: the same machine, the same run bit for bit.
    scale = load_scenario("scenarios/paper-1khz.toml").get("mismatch.friction_scale")
    mismatch = run(_short())
    machine = _machine_file(tmp_path, friction=scale)
    file = run(_short(plant__platform=str(machine), mismatch__friction_scale=1.0))
    np.testing.assert_array_equal(mismatch.data, file.data)


def test_the_machine_file_is_resolved_and_read_as_the_platform_file_is(tmp_path):
    machine = _machine_file(tmp_path)
    text = (
        'platform = "reference"\nduration = 0.5\n[controller]\nperiod = 0.001\n'
        '[plant]\nplatform = "machine.toml"\n'
        "[impedance]\nmass = [20,20,20,20,20,20]\ndamping = [300,300,300,300,300,300]\n"
        "stiffness = [500,500,500,500,500,500]\n"
        '[reference.z]\nkind = "constant"\nvalue = 1.6\n'
    )
    (tmp_path / "sc.toml").write_text(text)
    sc = load_scenario(tmp_path / "sc.toml")
    assert sc.plant_platform_path() == machine
    assert machine in sc.files()
    assert len(run(sc).data) == 501
    # Not a string; a file that is not there; a preset that does not exist.
    with pytest.raises(ScenarioError, match="plant.platform"):
        run(sc.copy().set("plant.platform", 3))
    with pytest.raises(stewart.PlatformFileError, match="nowhere.toml"):
        run(sc.copy().set("plant.platform", "nowhere.toml"))
    with pytest.raises(stewart.StewartError, match="no-such-preset"):
        run(sc.copy().set("plant.platform", "no-such-preset"))


def test_a_sweep_runs_the_machine_file_as_a_single_run_does(tmp_path):
    from stewart.sweep.runs import run_many

    machine = _machine_file(tmp_path, friction=1.3)
    scenarios = [
        _short(plant__platform=str(machine), mismatch__friction_scale=1.0),
        _short(mismatch__friction_scale=1.3),
        _short(mismatch__friction_scale=1.0),
    ]
    runs = run_many(scenarios, threads=2, keep_logs=True)
    assert all(r.ok for r in runs), [r.error for r in runs]
    logs = [r.result.data for r in runs if r.result is not None]
    np.testing.assert_array_equal(logs[0], run(scenarios[0]).data)
    np.testing.assert_array_equal(logs[0], logs[1])
    assert not np.array_equal(logs[0], logs[2])


def test_the_core_refuses_a_machine_file_it_was_not_given(tmp_path):
    sc = _short(plant__platform=str(_machine_file(tmp_path)))
    with pytest.raises(stewart.InputError, match="plant.platform"):
        stewart._core.Simulation(sc.platform(), sc.to_json())
    with pytest.raises(stewart.ArgumentTypeError, match="plant_platform"):
        stewart._core.Simulation(sc.platform(), sc.to_json(), "machine.toml")
    with pytest.raises(stewart.StewartError, match="scenario 0.*plant.platform"):
        stewart._core.Batch([sc.platform()], [sc.to_json()], 1)
    with pytest.raises(stewart.ArgumentTypeError, match=r"plant_platforms\[0\]"):
        stewart._core.Batch([sc.platform()], [sc.to_json()], 1, ["machine.toml"])
    with pytest.raises(stewart.InputError, match="plant platform"):
        stewart._core.Batch([sc.platform()], [sc.to_json()], 1, [])


def test_a_file_identified_on_a_machine_holds_the_loop_on_that_machine(tmp_path):
    # The machine (its own file): friction x1.5 (Coulomb 30 N, viscous 300 N s/m) with a
    # 15 N breakaway over 20 mm/s, plus the identify scenario's payload, K_t and offsets.
    # Its free motion (the identify scenario) is recorded, and `identify` fits the controller's
    # file from the nominal one, holding the breakaway (absent from the nominal file) or
    # fitting it (--stribeck auto). Then a slow 20 mm x sine and a 40 N push on the same
    # machine, with each file. Measured (seeds 1, 2): free deviation 180-184 mm with the
    # nominal file, 9.2-10.5 mm held, 0.01 mm fitted.
    from stewart.recording import identify

    machine = _machine_file(
        tmp_path, friction=1.5, stribeck="stribeck_friction = 15.0\nstribeck_velocity = 0.02"
    )
    ident = load_scenario("identify")
    mismatch = dict(ident.get("mismatch"), friction_scale=1.0)
    rec_sc = ident.copy().set("plant.seed", 21).set("plant.platform", str(machine))
    rec_sc.set("mismatch", mismatch)
    rec = recording_from_result(run(rec_sc))
    plain = stewart.Platform.from_toml(PRESET.read_text())
    held, fitted = identify(plain, rec), identify(plain, rec, stribeck="auto")
    assert fitted["calibration"]["stribeck_velocity"] == 0.02
    np.testing.assert_allclose(fitted["calibration"]["coulomb_friction"], 30.0, rtol=0.03)

    def free_deviation(platform_toml: str) -> float:
        path = tmp_path / "controller.toml"
        path.write_text(platform_toml)
        sc = (
            load_scenario("scenarios/paper-1khz.toml")
            .set("duration", 13.0)
            .set("plant.seed", 1)
            .set("platform", str(path))
            .set("plant.platform", str(machine))
            .set("mismatch", mismatch)
            .set(
                "reference.x",
                {"kind": "sine", "offset": 0.0, "amplitude": 0.02, "frequency_hz": 0.2},
            )
            .set("reference.z", {"kind": "constant", "value": 1.6})
            .set("wrench", [{"start": 10.0, "end": 12.0, "value": [0, 0, -40.0, 0, 0, 0]}])
        )
        res = run(sc)
        t = res.column("time_s")
        free = (t > 5.0) & (t < 10.0)
        push = res.summary["pushes"][0]
        if free_deviation.check_push:  # type: ignore[attr-defined]
            assert push["z_deviation_m"] == pytest.approx(push["z_expected_m"], rel=0.1)
        return max(
            float(np.abs(res.column(f"true_{a}_m") - res.column(f"ref_{a}_m"))[free].max())
            for a in "xyz"
        )

    free_deviation.check_push = False  # type: ignore[attr-defined]
    dev_held = free_deviation(held["platform_toml"])
    free_deviation.check_push = True  # type: ignore[attr-defined]
    dev_fitted = free_deviation(fitted["platform_toml"])
    assert dev_held > 0.004
    assert dev_fitted < 0.1 * dev_held


def test_the_simulated_cia402_drives_take_the_machine_file(tmp_path):
    sc = _short(plant__platform=str(_machine_file(tmp_path, friction=1.3)))
    drives = stewart._core.SimulatedCia402Drives
    with pytest.raises(stewart.InputError, match="plant.platform"):
        drives(sc.platform(), 0.001, scenario=sc.to_json())
    assert drives(sc.platform(), 0.001, scenario=sc.to_json(), plant_platform=sc.plant_platform())
