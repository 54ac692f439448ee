"""No data lost: the command line never writes onto an input, and replaces a run only whole.

Every output goes through ``stewart.outputs`` (docs/safety.md, "Guarantees").
"""

from __future__ import annotations

import errno
import hashlib
import os
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stewart
import stewart.simulate
from stewart.cli import main
from stewart.scenario import scenario_path


def _digest(paths):
    return {str(p): hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in paths}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A folder with a scenario (its own platform file), that run's recording, and a plain file."""
    root = tmp_path_factory.mktemp("inputs")
    shutil.copy(stewart.preset_path("reference"), root / "platform.toml")
    text = scenario_path("paper").read_text()
    text = text.replace('platform = "../presets/reference.toml"', 'platform = "platform.toml"')
    text = text.replace("duration = 15.0", "duration = 0.4")
    (root / "scenario.toml").write_text(text)
    run_dir = tmp_path_factory.mktemp("run")
    args = ["simulate", str(root / "scenario.toml"), "--out", str(run_dir / "r"), "--quiet"]
    assert main([*args, "--no-plots"]) == 0
    shutil.copy(run_dir / "r" / "recording.csv", root / "recording.csv")
    return {
        "scenario": root / "scenario.toml",
        "platform": root / "platform.toml",
        "recording": root / "recording.csv",
    }


def _commands(f, out):
    """Every command, with ``out`` as each of its output arguments in turn."""
    rec, sc, plat = str(f["recording"]), str(f["scenario"]), str(f["platform"])
    return {
        "estimate --out": ["estimate", rec, "--platform", plat, "--out", out],
        "estimate --plot": ["estimate", rec, "--platform", plat, "--out", "e.csv", "--plot", out],
        "replay --out": ["replay", rec, "--scenario", sc, "--out", out],
        "identify --out": ["identify", rec, "--platform", plat, "--out", out],
        "simulate --out": ["simulate", sc, "--out", out, "--quiet", "--no-plots"],
        "simulate --out --force": ["simulate", sc, "--out", out, "--quiet", "--force"],
        "sweep --out": ["sweep", sc, "--vary", "plant.seed=1", "--out", out, "--quiet"],
    }


INPUTS = {
    "estimate --out": ["recording", "platform"],
    "estimate --plot": ["recording", "platform"],
    "replay --out": ["recording", "scenario", "platform"],
    "identify --out": ["recording", "platform"],
    "simulate --out": ["scenario", "platform"],
    "simulate --out --force": ["scenario", "platform"],
    "sweep --out": ["scenario", "platform"],
}
"""What each command reads (the scenario names the platform file)."""


def _spell(path: Path, how: str, scratch: Path) -> str:
    """The same file, spelled another way: relative, with ``..``, through a link."""
    if how == "absolute":
        return str(path)
    if how == "relative":
        return os.path.relpath(path)
    if how == "dotdot":
        return str(path.parent / ".." / path.parent.name / path.name)
    if how == "symlink":
        link = scratch / f"link-{path.name}"
        link.symlink_to(path)
        return str(link)
    link = scratch / f"hard-{path.name}"
    os.link(path, link)
    return str(link)


@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    command=st.sampled_from(sorted(INPUTS)),
    data=st.data(),
    how=st.sampled_from(["absolute", "relative", "dotdot", "symlink", "hardlink"]),
)
def test_no_output_argument_of_any_command_replaces_an_input(
    files, tmp_path_factory, monkeypatch, capsys, command, data, how
):
    # Property: for every command and output argument, naming any of its inputs (however
    # spelled: the platform file the scenario names too), or the folder holding them, is
    # refused before anything is done.
    which = data.draw(st.sampled_from([*INPUTS[command], "folder"]))
    scratch = tmp_path_factory.mktemp("scratch")
    monkeypatch.chdir(scratch)
    target = files["scenario"].parent if which == "folder" else files[which]
    if which == "folder" and how == "hardlink":
        how = "absolute"  # folders have no hard links
    spelled = _spell(target, how, scratch)
    argv = _commands(files, spelled)[command]
    before = _digest(files.values())
    listing = sorted(os.listdir(target.parent))
    code = main(argv)
    err = capsys.readouterr().err
    if which == "folder" and not command.startswith(("simulate", "sweep")):
        # A file output onto a folder: refused as a folder, nothing written either.
        assert code == 2 and "OutputError" in err, err
    else:
        assert code == 2 and "refusing to overwrite an input" in err, err
    assert _digest(files.values()) == before
    assert sorted(os.listdir(target.parent)) == listing  # no temporary files left behind
    assert len(err.strip().splitlines()) == 1


def test_regression_estimate_out_onto_its_recording_is_refused_and_the_recording_kept(
    files, capsys
):
    before = _digest([files["recording"]])
    rec = str(files["recording"])
    assert main(["estimate", rec, "--out", rec]) == 2
    assert "is the input" in capsys.readouterr().err
    assert _digest([files["recording"]]) == before


def test_regression_replay_out_onto_its_recording_is_refused(files, capsys):
    rec = str(files["recording"])
    assert main(["replay", rec, "--scenario", str(files["scenario"]), "--out", rec]) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err


def test_regression_identify_out_onto_its_recording_or_platform_is_refused(files, capsys):
    rec, plat = str(files["recording"]), str(files["platform"])
    before = _digest(files.values())
    for out in (rec, plat):
        assert main(["identify", rec, "--platform", plat, "--out", out]) == 2
        assert "refusing to overwrite an input" in capsys.readouterr().err
    assert _digest(files.values()) == before


def test_regression_identify_out_onto_a_shipped_preset_is_refused(files, capsys):
    preset = str(stewart.preset_path("reference"))
    assert main(["identify", str(files["recording"]), "--out", preset]) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err


def test_regression_estimate_plot_onto_an_input_or_the_out_file_is_refused(files, tmp_path, capsys):
    rec = str(files["recording"])
    assert main(["estimate", rec, "--out", str(tmp_path / "e.csv"), "--plot", rec]) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err
    out = str(tmp_path / "e.png")
    assert main(["estimate", rec, "--out", out]) == 2  # the default plot is the CSV itself
    assert "is the --out file" in capsys.readouterr().err


def test_regression_simulate_out_holding_its_scenario_is_refused_even_with_force(files, capsys):
    folder = str(files["scenario"].parent)
    assert main(["simulate", str(files["scenario"]), "--out", folder, "--force"]) == 2
    assert "holds the input" in capsys.readouterr().err
    assert files["scenario"].is_file() and files["platform"].is_file()


def _simulate(files, out, *extra):
    return main(["simulate", str(files["scenario"]), "--out", str(out), "--quiet", *extra])


def test_regression_simulate_over_a_previous_run_replaces_it_whole(files, tmp_path):
    out = tmp_path / "run"
    assert _simulate(files, out) == 0
    assert (out / "fig7_z.png").is_file()
    (out / "notes.txt").write_text("mine")  # in a run's folder: replaced with the run
    assert _simulate(files, out, "--no-plots") == 0
    assert sorted(p.name for p in out.iterdir()) == ["log.csv", "recording.csv", "run.json"]
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary folders left


def test_regression_simulate_failing_halfway_leaves_the_previous_run_as_it_was(
    files, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "run"
    assert _simulate(files, out, "--no-plots") == 0
    before = _digest(sorted(out.iterdir()))

    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    # The log is written, then the disk is full when the recording is.
    monkeypatch.setattr(stewart.simulate, "write_recording", full_disk)
    assert _simulate(files, out, "--no-plots") == 2
    err = capsys.readouterr().err
    assert "OutputError" in err and "No space left on device" in err and str(out) in err
    assert _digest(sorted(out.iterdir())) == before
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_regression_simulate_into_a_folder_that_is_not_a_run_is_refused_unless_force(
    files, tmp_path, capsys
):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    assert _simulate(files, out, "--no-plots") == 2
    assert "not a previous run" in capsys.readouterr().err
    assert (out / "thesis.tex").read_text() == "years of work"
    assert _simulate(files, out, "--no-plots", "--force") == 0
    assert (out / "run.json").is_file() and not (out / "thesis.tex").exists()


def test_an_empty_folder_is_used_as_it_is(files, tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    assert _simulate(files, out, "--no-plots") == 0
    assert (out / "run.json").is_file()


def test_sweep_replaces_only_a_previous_sweep(files, tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = ["sweep", str(files["scenario"]), "--vary", "plant.seed=1,2", "--out", str(out)]
    assert main([*argv, "--quiet"]) == 0
    assert main([*argv, "--quiet"]) == 0  # a previous sweep: replaced
    assert (out / "sweep.json").is_file() and (out / "sweep.csv").is_file()
    other = tmp_path / "other"
    other.mkdir()
    (other / "x").write_text("x")
    assert (
        main(["sweep", str(files["scenario"]), "--vary", "plant.seed=1", "--out", str(other)]) == 2
    )
    assert "not a previous" in capsys.readouterr().err


def test_write_file_leaves_the_old_file_when_writing_fails(tmp_path):
    from stewart.outputs import OutputError, write_file

    target = tmp_path / "kept.csv"
    target.write_text("old")

    def fails(p):
        Path(p).write_text("half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OutputError, match="No space left"):
        write_file(target, fails)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["kept.csv"]
