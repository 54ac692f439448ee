"""Regressions of a hostile tester's findings: files and interfaces (docs/safety.md, "Guarantees").

Numbers refer to the tester's report: 7 (``--force`` deleted an input linked into the run's
folder), 8 (``identify --out`` not named, not written whole), 9 (``load_controller`` with a wrong
type), 11 (scenario type errors named as a platform file's, with a JSON position), 14 (counts
and fault times accepted silently), 15 (``Platform.from_toml`` on several lines), 16 (recording
CSV: duplicated columns, extra cells, a byte order mark).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stewart
from stewart.cli import main
from stewart.controller import load_controller
from stewart.outputs import OutputError, path_entries, refuse_inputs, replace_folder
from stewart.recording import Recording, RecordingError, read_recording, write_recording
from stewart.scenario import ScenarioError, load_scenario, read_reference_csv

PRESET = Path(stewart.preset_path("reference"))

SCENARIO = """\
platform = "{platform}"
duration = 0.05
[controller]
period = 0.001
[impedance]
mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
damping = [300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
stiffness = [500.0, 500.0, 500.0, 500.0, 500.0, 500.0]
[supervisor]
contact_force_limit = 1e5
"""


def _one_error_line(capsys, *needles: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stewart: error: "), err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def _tree(root: Path) -> dict[str, str]:
    """Every entry under ``root``: links by their target, files by their bytes."""
    out = {}
    for p in sorted(root.rglob("*")):
        key = str(p.relative_to(root))
        if p.is_symlink():
            out[key] = "-> " + os.readlink(p)
        elif p.is_file():
            out[key] = p.read_text()
        else:
            out[key] = "dir"
    return out


# 7 ------------------------------------------------------------------------------------------


def _linked_layout(root: Path) -> None:
    """The tester's layout: the inputs in data/, linked into run/; the scenario names run/'s."""
    (root / "data").mkdir()
    (root / "run").mkdir()
    shutil.copy(PRESET, root / "data" / "plat.toml")
    (root / "data" / "sc.toml").write_text(SCENARIO.format(platform="../run/plat.toml"))
    (root / "run" / "plat.toml").symlink_to("../data/plat.toml")
    (root / "run" / "sc.toml").symlink_to("../data/sc.toml")


def test_regression_force_never_deletes_a_symlinked_input_inside_the_run_folder(
    tmp_path, capsys, monkeypatch
):
    _linked_layout(tmp_path)
    monkeypatch.chdir(tmp_path)
    before = _tree(tmp_path)
    argv = ["simulate", "run/sc.toml", "--out", "run", "--force", "--no-plots", "--quiet"]
    assert main(argv) == 2
    _one_error_line(capsys, "OutputError", "--out run", "holds the input", "sc.toml")
    assert _tree(tmp_path) == before
    # The scenario given outside the folder: the platform it names is still inside (a link).
    argv[1] = "data/sc.toml"
    assert main(argv) == 2
    _one_error_line(capsys, "OutputError", "holds the input", "run/plat.toml")
    assert _tree(tmp_path) == before


def test_regression_a_folder_link_on_the_way_to_an_input_is_held_by_the_folder(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "run").mkdir()
    (tmp_path / "data" / "rec.csv").write_text("x")
    (tmp_path / "run" / "datalink").symlink_to("../data", target_is_directory=True)
    given = tmp_path / "run" / "datalink" / "rec.csv"
    assert tmp_path.resolve() / "run" / "datalink" in path_entries(given)
    with pytest.raises(OutputError, match="holds the input"):
        refuse_inputs(tmp_path / "run", [given], folder=True)
    # A folder that only a link points into holds nothing of the input's: allowed.
    refuse_inputs(tmp_path / "other", [given], folder=True)


def test_regression_run_json_records_no_path_the_run_deleted(tmp_path, monkeypatch):
    _linked_layout(tmp_path)
    (tmp_path / "run" / "plat.toml").unlink()
    (tmp_path / "data" / "sc.toml").write_text(SCENARIO.format(platform="plat.toml"))
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "sc.toml").symlink_to("../data/sc.toml")
    monkeypatch.chdir(tmp_path)
    argv = ["simulate", "elsewhere/sc.toml", "--out", "run", "--force", "--no-plots", "--quiet"]
    assert main(argv) == 0
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert Path(record["scenario_file"]).is_file()
    assert Path(record["scenario"]["platform"]).is_file()


_FORMS = ("data", "link_in_run", "dotdot_through_run", "dirlink_in_run", "link_into_run")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    forms=st.lists(st.sampled_from(_FORMS), min_size=1, max_size=4),
    relative=st.booleans(),
    out_is_link=st.booleans(),
)
def test_force_never_removes_a_given_input_property(forms, relative, out_is_link):
    """Whatever the links, replacing a folder with force leaves every input's path working."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp).resolve()
        data, run = root / "data", root / ("runreal" if out_is_link else "run")
        data.mkdir()
        run.mkdir()
        (run / "old.txt").write_text("previous")
        if out_is_link:
            (root / "run").symlink_to("runreal", target_is_directory=True)
        inputs = []
        for i, form in enumerate(forms):
            name = f"f{i}.txt"
            if form == "link_into_run":  # a link in data/ to a file kept in run/
                (run / name).write_text(f"input {i}")
                (data / name).symlink_to(f"../run/{name}")
            else:
                (data / name).write_text(f"input {i}")
            given = {
                "data": f"data/{name}",
                "link_in_run": f"run/l{i}",
                "dotdot_through_run": f"run/../data/{name}",
                "dirlink_in_run": f"run/d{i}/{name}",
                "link_into_run": f"data/{name}",
            }[form]
            if form == "link_in_run":
                (run / f"l{i}").symlink_to(f"../data/{name}")
            if form == "dirlink_in_run":
                (run / f"d{i}").symlink_to("../data", target_is_directory=True)
            inputs.append(given if relative else str(root / given))
        contents = {g: (Path(g) if not relative else root / g).read_text() for g in inputs}
        cwd = os.getcwd()
        os.chdir(root)
        try:
            try:
                replace_folder("run", lambda f: [], "run.json", inputs, force=True)
            except OutputError:
                pass
            for g, text in contents.items():
                assert Path(g).read_text() == text, g
        finally:
            os.chdir(cwd)


# 8 ------------------------------------------------------------------------------------------


@pytest.fixture
def quick_identify(monkeypatch, tmp_path):
    """``identify`` without the fit: the CLI's file handling only."""
    import stewart.identify
    import stewart.recording

    text = PRESET.read_text()
    monkeypatch.setattr(stewart.recording, "read_recording", lambda path: None)
    monkeypatch.setattr(stewart.recording, "identify", lambda *a, **k: {"platform_toml": text})
    monkeypatch.setattr(stewart.identify, "report", lambda result: "report")
    rec = tmp_path / "rec.csv"
    rec.write_text("time\n")
    return rec


def test_regression_identify_out_on_a_full_disk_names_out_and_the_path(quick_identify, capsys):
    assert main(["identify", str(quick_identify), "--out", "/dev/full"]) == 2
    _one_error_line(capsys, "OutputError: --out /dev/full", "No space left on device")


def test_regression_identify_writes_its_file_whole_or_not_at_all(
    quick_identify, tmp_path, capsys, monkeypatch
):
    import stewart.outputs

    out = tmp_path / "cal.toml"
    out.write_text("the previous calibration")

    def full(src, dst):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(stewart.outputs.os, "replace", full)
    assert main(["identify", str(quick_identify), "--out", str(out)]) == 2
    _one_error_line(capsys, f"OutputError: --out {out}", "No space left")
    assert out.read_text() == "the previous calibration"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.toml", "rec.csv"]
    monkeypatch.undo()


# 9 ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("platform", [np.zeros(3), "reference", 5, [1.0]])
def test_regression_load_controller_with_a_wrong_platform_type_raises_argument_type_error(
    platform,
):
    with pytest.raises(stewart.ArgumentTypeError, match="`platform` must be a Platform"):
        load_controller("paper-1khz", platform)
    with pytest.raises(stewart.ArgumentTypeError, match="`source`"):
        load_controller(5)


# 11, 14 -------------------------------------------------------------------------------------


def test_scenario_error_is_a_parameter_error_not_a_platform_file_error():
    assert issubclass(ScenarioError, stewart.ParameterError)
    assert not issubclass(ScenarioError, stewart.PlatformFileError)


@pytest.mark.parametrize(
    ("find", "replace", "message"),
    [
        ("duration = 0.05", 'duration = "4"', '`duration` must be a number, got string "4"'),
        ("mass = [20.0, ", "mass = [1.0, 20.0, ", "`impedance.mass` must have 6 values, got 7"),
        ("mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]", "mass = [20.0, 20.0, 20.0]", "got 3"),
        (
            "mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]",
            "mass = 20.0",
            "`impedance.mass` must be an array of 6 numbers, got float 20.0",
        ),
        ("mass = [20.0, ", 'mass = ["x", ', "`impedance.mass[0]` must be a number, got str 'x'"),
        ("period = 0.001", 'period = "fast"', "`controller.period` must be a number"),
        ("[supervisor]", "[plant]\nseed = 1.5\n[supervisor]", "`plant.seed` must be an integer"),
        (
            "[supervisor]",
            "[reference]\nx = { kind = 'sine', offset = 0.0, amplitude = 'big', "
            "frequency_hz = 1.0 }\n[supervisor]",
            "`reference.x.amplitude` must be a number",
        ),
        (
            "[supervisor]",
            "[reference]\nx = { kind = 'ramps', points = [[1.0, 0.0, 3.0]] }\n[supervisor]",
            "`reference.x.points[0]` must have 2 values, got 3",
        ),
        (
            "contact_force_limit = 1e5",
            "contact_force_limit = 1e5\nwrench_limit = [1.0, 2.0]",
            "`supervisor.wrench_limit` must have 6 values, got 2",
        ),
        (
            "contact_force_limit = 1e5",
            "contact_force_limit = 1e5\nmax_consecutive_faults = -1",
            "`supervisor.max_consecutive_faults` must be an integer in [0, ",
        ),
    ],
)
def test_regression_scenario_type_errors_name_the_scenario_file_and_the_field(
    tmp_path, capsys, find, replace, message
):
    text = SCENARIO.format(platform="reference")
    assert find in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(find, replace, 1))
    assert main(["simulate", str(bad), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    line = _one_error_line(capsys, f"ScenarioError: {bad}: ", message)
    assert "platform file" not in line and "column" not in line.split(": ", 3)[-1]
    assert line.count(str(bad)) == 1
    assert not (tmp_path / "o").exists()


def test_regression_load_controller_names_the_scenario_and_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        SCENARIO.format(platform="reference").replace("mass = [20.0, ", "mass = [1, 2, ")
    )
    with pytest.raises(ScenarioError, match=r"bad\.toml: `impedance\.mass` must have 6 values"):
        load_controller(bad)
    sc = load_scenario(bad).set("impedance.mass", [20.0] * 6).set("controller.perod", 1.0)
    with pytest.raises(ScenarioError, match=r"bad\.toml: `controller\.perod`: unknown field"):
        load_controller(sc)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("watchdog_periods = 2.5", "`supervisor.watchdog_periods` must be a whole number of"),
        ("watchdog_periods = 0", "`supervisor.watchdog_periods` must be a whole number of"),
        ("watchdog_periods = 99999999999999999999", "`supervisor.watchdog_periods`: 9999"),
    ],
)
def test_regression_counts_given_as_floats_or_out_of_range_are_refused(tmp_path, extra, message):
    sc = tmp_path / "sc.toml"
    text = SCENARIO.format(platform="reference")
    sc.write_text(text.replace("[supervisor]", f"[supervisor]\n{extra}"))
    with pytest.raises(ScenarioError, match=rf"sc\.toml: {message}"):
        load_scenario(sc).to_json()
    with pytest.raises(ScenarioError, match=rf"sc\.toml: {message}"):
        load_controller(sc)


def test_regression_a_fault_before_time_zero_is_refused(tmp_path):
    sc = tmp_path / "sc.toml"
    text = SCENARIO.format(platform="reference")
    sc.write_text(text + '\n[[faults]]\nkind = "stop_request"\nat = -1.0\n')
    with pytest.raises(ScenarioError, match=r"`faults\[0\]\.at` must be a time >= 0 s"):
        load_scenario(sc).to_json()
    sc.write_text(text + '\n[[faults]]\nkind = "dropout"\nstart = -0.5\nend = 0.1\n')
    with pytest.raises(ScenarioError, match=r"`faults\[0\]\.start` must be a time >= 0 s"):
        load_scenario(sc).to_json()


def test_whole_counts_and_numpy_values_still_pass():
    sc = load_scenario("paper-1khz").set("supervisor.watchdog_periods", 3.0)
    sc.set("impedance.mass", np.full(6, 20.0)).set("plant.seed", np.int64(4))
    json.loads(sc.to_json())
    load_controller(sc)


# 15 -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("text", ["1.7", "[legs\n", 'x = "a'])
def test_regression_platform_from_toml_syntax_errors_are_one_line(text):
    with pytest.raises(stewart.PlatformFileError) as info:
        stewart.Platform.from_toml(text)
    message = str(info.value)
    assert "\n" not in message and "^" not in message and "``" not in message
    assert message.startswith("platform file: TOML parse error at line ")


def test_regression_from_toml_1_7_names_line_column_and_the_problem():
    with pytest.raises(stewart.PlatformFileError, match=r"line 1, column 4: key with no value"):
        stewart.Platform.from_toml("1.7")


# 16 -----------------------------------------------------------------------------------------


@pytest.fixture
def recording_csv(tmp_path) -> Path:
    n = 5
    rec = Recording(np.arange(n) * 1e-3, np.full((n, 6), 1.7), np.full((n, 6), 0.5))
    path = tmp_path / "rec.csv"
    write_recording(rec, path)
    return path


def test_regression_a_recording_with_a_duplicated_column_is_refused(recording_csv):
    lines = recording_csv.read_text().splitlines()
    lines = [lines[0] + ",time [s]"] + [line + ",9" for line in lines[1:]]
    recording_csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        RecordingError, match=r"line 1, column 14: 'time' again \(first in column 1"
    ):
        read_recording(recording_csv)


def test_regression_a_recording_row_with_extra_cells_is_refused(recording_csv):
    lines = recording_csv.read_text().splitlines()
    lines[3] += ",1.0,2.0"
    recording_csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=r"rec\.csv: line 4: 15 cells, the header has 13"):
        read_recording(recording_csv)


def test_trailing_empty_cells_of_a_spreadsheet_pass(recording_csv):
    lines = recording_csv.read_text().splitlines()
    recording_csv.write_text(
        "\n".join(line + ",," for line in lines[:1])
        + "\n"
        + "\n".join(line + ",,," for line in lines[1:])
        + "\n"
    )
    assert read_recording(recording_csv).time.size == 5


def test_regression_a_recording_with_a_utf8_bom_is_read(recording_csv):
    plain = read_recording(recording_csv)
    recording_csv.write_bytes(b"\xef\xbb\xbf" + recording_csv.read_bytes())
    rec = read_recording(recording_csv)
    np.testing.assert_array_equal(rec.time, plain.time)
    np.testing.assert_array_equal(rec.currents, plain.currents)


def test_regression_reference_csv_bom_duplicates_and_extra_cells(tmp_path):
    path = tmp_path / "ref.csv"
    rows = "0,0,0,1.6,0,0,0\n1,0,0,1.6,0,0,0\n"
    path.write_bytes(b"\xef\xbb\xbftime,x,y,z,phi,theta,psi\n" + rows.encode())
    assert read_reference_csv(path).shape == (2, 7)
    path.write_text("time,x,y,z,phi,theta,psi,x\n" + rows)
    with pytest.raises(stewart.PlatformFileError, match="column 8: 'x' again"):
        read_reference_csv(path)
    path.write_text("time,x,y,z,phi,theta,psi\n" + rows + "2,0,0,1.6,0,0,0,5\n")
    with pytest.raises(stewart.PlatformFileError, match="line 4: 8 cells"):
        read_reference_csv(path)


@pytest.mark.parametrize(
    "field, value",
    [
        ("controller.max_tilt", -0.1),
        ("supervisor.jerk_limit", -1.0),
        ("supervisor.velocity_limit", -1.0),
        ("estimator.contact_filter", -1.0),
    ],
)
def test_regression_core_refusals_named_internal_fields(field, value):
    # Hostile test 12: these were reported as `controller.workspace`, `supervisor.rate.jerk`,
    # `supervisor.rate.velocity` and `estimator.contact_time_constant`.
    from stewart.scenario import load_scenario
    from stewart.simulate import run

    sc = load_scenario("paper-1khz").set(field, value).set("duration", 0.01)
    with pytest.raises(stewart.StewartError, match=field.replace(".", r"\.")):
        run(sc)


@pytest.mark.parametrize(
    "flags, named",
    [
        (["--contact-on", "-1"], "--contact-on -1.0"),
        (["--bandwidth", "-5"], "--bandwidth -5.0"),
    ],
)
def test_regression_estimate_errors_named_the_field_not_the_flag(
    recording_csv, tmp_path, capsys, flags, named
):
    # Second hostile pass: `--contact-on -1` was reported as `estimator.contact_off` = 5.
    out = tmp_path / "e.csv"
    assert main(["estimate", str(recording_csv), "--out", str(out), *flags]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()
