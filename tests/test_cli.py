"""The ``stewart`` command line."""

from __future__ import annotations

import shutil
import subprocess
import sys

import stewart
import stewart.scenario
from stewart.cli import main


def test_info_on_the_reference(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "platform mass      120.000 kg" in out
    assert "condition number" in out
    # The drive gains' rule of thumb (docs/formats.md): printed, as the docs say (before: not).
    assert "mass per leg       103.06 kg" in out
    # Six legs listed with equal forces at the symmetric home pose.
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 6
    assert len({r[2] for r in rows}) == 1


def test_info_on_a_bad_file_exits_2_with_the_field(tmp_path, capsys):
    text = stewart.preset_path("reference").read_text().replace("mass = 120.0", "mass = 0.0")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert main(["info", "--platform", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "ParameterError" in err and "platform.mass" in err


def test_console_script_is_installed():
    exe = shutil.which("stewart")
    cmd = [exe, "info"] if exe else [sys.executable, "-m", "stewart.cli", "info"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "at home, at rest" in done.stdout


def test_simulate_writes_log_plots_and_summary(tmp_path, capsys):
    text = stewart.scenario.scenario_path("paper-1khz").read_text()
    text = text.replace("duration = 15.0", "duration = 6.5").replace(
        'platform = "../presets/reference.toml"', 'platform = "reference"'
    )
    scenario = tmp_path / "short.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    assert main(["simulate", str(scenario), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "push 6-8 s" in printed and "limit reached: no" in printed
    assert (out / "log.csv").is_file() and (out / "fig8_displacement.png").is_file()


def test_simulate_bad_scenario_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = 1.0\n[controller]\nperiod = -1.0\n")
    assert main(["simulate", str(bad), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "bad.toml" in capsys.readouterr().err
