"""Regressions of the twenty-first hostile review: recordings written by other tools."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stewart.recording import RecordingError, read_recording

HEADER = ["time"] + [f"leg_length_{i}" for i in range(1, 7)]
HEADER += [f"motor_current_{i}" for i in range(1, 7)]


def _rows(n: int = 50, dt: float = 0.02) -> list[list[str]]:
    t = np.arange(n) * dt
    legs = 1.7 + 0.01 * np.sin(t)[:, None] * np.ones(6)
    cur = 0.5 + 0.01 * np.cos(t)[:, None] * np.ones(6)
    return [[repr(float(x)) for x in row] for row in np.column_stack([t, legs, cur])]


def _write(path: Path, header: list[str], rows: list[list[str]]) -> Path:
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n", encoding="utf-8")
    return path


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "stewart", *args], capture_output=True, text=True, check=False
    )


@pytest.mark.parametrize("scale", [1e3, 1e6, 1e9])
def test_time_in_ms_without_unit_is_refused(tmp_path: Path, scale: float) -> None:
    rows = _rows()
    for r in rows:
        r[0] = repr(float(r[0]) * scale)
    path = _write(tmp_path / "rec.csv", HEADER, rows)
    with pytest.raises(RecordingError, match=r"rec.csv: column 'time': samples .* s apart"):
        read_recording(path)
    out = _cli("estimate", str(path), "--out", str(tmp_path / "est.csv"))
    assert out.returncode == 2 and "in ms, us or ns" in out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "est.csv").exists()


def test_time_at_1_khz_in_seconds_is_read(tmp_path: Path) -> None:
    rec = read_recording(_write(tmp_path / "rec.csv", HEADER, _rows(dt=1e-3)))
    assert rec.time[1] == pytest.approx(1e-3)
