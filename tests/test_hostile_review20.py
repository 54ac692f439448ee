"""Regressions of the twentieth hostile review (the calibration workflow: `stewart identify`,
calibrated platform files, `--save-calibration`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from stewart.cli import main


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
