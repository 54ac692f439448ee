"""Errors, not tracebacks: what a user can get wrong on the command line exits 2 with one line.

The line names the file, the field or the argument (docs/safety.md, "Guarantees").
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import stewart
from stewart.cli import main
from stewart.scenario import scenario_path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("in")
    text = scenario_path("paper").read_text()
    text = text.replace('platform = "../presets/reference.toml"', 'platform = "reference"')
    text = text.replace("duration = 15.0", "duration = 0.3")
    (root / "scenario.toml").write_text(text)
    assert (
        main(["simulate", str(root / "scenario.toml"), "--out", str(root / "run"), "--quiet"]) == 0
    )
    return {"scenario": root / "scenario.toml", "recording": root / "run" / "recording.csv"}


def _fails(capsys, argv, *needles):
    """Run ``argv``: exit 2, one line on stderr naming each needle, no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stewart: error: "), err
    for n in needles:
        assert str(n) in err, err
    return err


def test_regression_simulate_out_is_a_file(files, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    _fails(capsys, ["simulate", str(files["scenario"]), "--out", str(f)], "is a file", f)


def test_regression_estimate_out_is_a_folder(files, tmp_path, capsys):
    _fails(capsys, ["estimate", str(files["recording"]), "--out", str(tmp_path)], "is a folder")


def test_regression_identify_out_is_a_folder(files, tmp_path, capsys):
    _fails(capsys, ["identify", str(files["recording"]), "--out", str(tmp_path)], "is a folder")


def test_regression_an_output_inside_a_file_is_refused(files, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    rec = str(files["recording"])
    _fails(capsys, ["estimate", rec, "--out", str(f / "e.csv")], "is not a folder")
    _fails(capsys, ["replay", rec, "--scenario", str(files["scenario"]), "--out", str(f / "r")])
    _fails(capsys, ["simulate", str(files["scenario"]), "--out", str(f / "run")], "not a folder")
    _fails(capsys, ["estimate", rec, "--out", str(tmp_path / "e.csv"), "--plot", str(f / "p.png")])


def test_missing_parents_of_outputs_are_created(files, tmp_path):
    rec = str(files["recording"])
    plot = tmp_path / "a" / "b" / "p.svg"
    assert main(["estimate", rec, "--out", str(tmp_path / "c" / "e.csv"), "--plot", str(plot)]) == 0
    assert plot.is_file() and plot.read_text().lstrip().startswith("<?xml")


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_regression_a_full_disk_is_an_error_not_a_traceback(files, capsys):
    _fails(capsys, ["estimate", str(files["recording"]), "--out", "/dev/full"], "No space left")
    assert Path("/dev/full").is_char_device()  # written in place, never replaced


def test_regression_an_unknown_plot_suffix_is_refused_before_the_work(files, tmp_path, capsys):
    rec = str(files["recording"])
    out = tmp_path / "e.csv"
    _fails(capsys, ["estimate", rec, "--out", str(out), "--plot", str(tmp_path / "p.xyz")], ".xyz")
    assert not out.exists()


@pytest.mark.parametrize(
    ("find", "replace", "field"),
    [
        ('platform = "../presets/reference.toml"', "platform = 5", "`platform`"),
        ('platform = "../presets/reference.toml"', 'platform = ""', "`platform`"),
        ('platform = "../presets/reference.toml"', "platform = [1, 2]", "`platform`"),
        ("z = { kind", "csv = 5\nz = { kind", "`reference.csv`"),
        ("z = { kind", "csv = true\nz = { kind", "`reference.csv`"),
        ("duration = 15.0", "duration = 'long'", "`duration`"),
        ("period = 0.02", "period = [0.02]", "`controller.period`"),
        ("seed = 1", "seed = 'one'", "`plant.seed`"),
        ("friction_scale = 1.05", "friction_scale = {}", "`mismatch.friction_scale`"),
    ],
)
def test_regression_wrong_toml_types_in_a_scenario_name_the_field(
    tmp_path, capsys, find, replace, field
):
    text = scenario_path("paper").read_text()
    if "platform" not in replace:
        text = text.replace('"../presets/reference.toml"', '"reference"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(find, replace))
    _fails(
        capsys, ["simulate", str(bad), "--out", str(tmp_path / "o"), "--quiet"], "bad.toml", field
    )


def test_regression_a_recording_in_other_units_is_refused_naming_the_column(
    tmp_path, files, capsys
):
    lines = files["recording"].read_text().splitlines()
    lines[0] = lines[0].replace("motor_current_3 [A]", "motor_current_3 [mA]")
    rec = tmp_path / "ma.csv"
    rec.write_text("\n".join(lines) + "\n")
    _fails(
        capsys, ["estimate", str(rec), "--out", str(tmp_path / "e.csv")], "motor_current_3", "[mA]"
    )


def test_no_traceback_from_the_console_script(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("platform = 5\nduration = 1.0\n")
    exe = shutil.which("stewart")
    cmd = [exe] if exe else [sys.executable, "-m", "stewart.cli"]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    done = subprocess.run(
        [*cmd, "simulate", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        check=False,
        env=env,
    )
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and "`platform`" in done.stderr


def test_a_missing_optional_extra_says_what_to_install(monkeypatch):
    import builtins

    from stewart.extras import MissingDependencyError, require

    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name.split(".")[0] == "pandas":
            raise ModuleNotFoundError("No module named 'pandas'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    monkeypatch.delitem(sys.modules, "pandas", raising=False)
    with pytest.raises(MissingDependencyError, match=r"pip install 'stewart\[pandas\]'"):
        require("pandas", "pandas")
    assert issubclass(MissingDependencyError, stewart.StewartError)


def test_the_plain_install_has_what_the_main_job_needs():
    # The README's first command writes PNGs: matplotlib is a base dependency, not an extra
    # (.ci/run runs that command in a fresh environment with nothing but `pip install .`).
    import tomllib

    meta = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    deps = [d.split(">")[0].split("=")[0].strip() for d in meta["project"]["dependencies"]]
    assert "matplotlib" in deps and "numpy" in deps


def test_regression_simulate_without_matplotlib_says_so_before_the_run(
    files, tmp_path, monkeypatch, capsys
):
    import stewart.extras
    from stewart.extras import MissingDependencyError

    def missing(module, extra=None):
        raise MissingDependencyError(f"{module} is not installed; pip install {module}")

    monkeypatch.setattr(stewart.extras, "require", missing)
    out = tmp_path / "o"
    _fails(
        capsys, ["simulate", str(files["scenario"]), "--out", str(out)], "pip install matplotlib"
    )
    assert not out.exists()
    assert (
        main(["simulate", str(files["scenario"]), "--out", str(out), "--no-plots", "--quiet"]) == 0
    )
