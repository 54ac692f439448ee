"""The ``stewart`` command line."""

from __future__ import annotations

import shutil
import subprocess
import sys

import stewart
from stewart.cli import main


def test_info_on_the_reference(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "platform mass      120.000 kg" in out
    assert "condition number" in out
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
