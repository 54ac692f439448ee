"""Regressions of the twenty-first hostile review: recordings written by other tools."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stewart.recording import RecordingError, read_recording, write_recording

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


def _recording_with(tmp_path: Path, extra: list[str]) -> Path:
    rows = [r + ["0.0"] * len(extra) for r in _rows()]
    return _write(tmp_path / "rec.csv", HEADER + extra, rows)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["ref_x", "ref_y", "ref_z"], r"ref_x, ref_y, ref_z without ref_phi, ref_theta, ref_psi"),
        (
            ["ref_x", "ref_y", "ref_z", "ref_phi (deg)", "ref_theta (deg)", "ref_psi (deg)"],
            r"without ref_phi.*column 17, 'ref_phi \(deg\)', is not read as 'ref_phi'",
        ),
        ([f"leg_rate_{i}" for i in range(1, 6)], r"leg_rate_5 without leg_rate_6"),
        (
            [f"leg_rate_{i}" for i in range(6)],
            r"numbered 1 to 6, not from 0: the file has leg_rate_0",
        ),
    ],
)
def test_partial_optional_group_is_refused_not_dropped(
    tmp_path: Path, extra: list[str], message: str
) -> None:
    with pytest.raises(RecordingError, match=message):
        read_recording(_recording_with(tmp_path, extra))


@pytest.mark.parametrize(
    ("header", "message"),
    [
        (["time (s)", *HEADER[1:]], r"missing column\(s\): time \(column 1, 'time \(s\)', is not"),
        (["%time", *HEADER[1:]], r"column 1, '%time', is not read as 'time'"),
        (
            ["time", *(f"leg_length_{i}_mm" for i in range(1, 7)), *HEADER[7:]],
            r"column 2, 'leg_length_1_mm', is not read as 'leg_length_1'",
        ),
        (
            [
                "time",
                *(f"leg_length_{i}" for i in range(6)),
                *(f"motor_current_{i}" for i in range(6)),
            ],
            r"missing column\(s\): leg_length_6, motor_current_6 \(legs are numbered 1 to 6",
        ),
    ],
)
def test_missing_column_names_the_cell_meant_as_it(
    tmp_path: Path, header: list[str], message: str
) -> None:
    with pytest.raises(RecordingError, match=message):
        read_recording(_write(tmp_path / "rec.csv", header, _rows()))


def test_epoch_times_survive_estimate_replay_and_write(tmp_path: Path) -> None:
    rows = _rows(n=300)
    for r in rows:
        r[0] = repr(1.7e9 + float(r[0]))
        r += [repr(0.01 * math.cos(float(r[0]) - 1.7e9))] * 6  # d/dt of the legs' 0.01 sin t
    rates = [f"leg_rate_{i}" for i in range(1, 7)]
    path = _write(tmp_path / "rec.csv", HEADER + rates, rows)
    rec = read_recording(path)
    est = _cli("estimate", str(path), "--out", str(tmp_path / "est.csv"))
    assert est.returncode == 0, est.stderr
    rep = _cli("replay", str(path), "--scenario", "paper", "--out", str(tmp_path / "rep.csv"))
    assert rep.returncode == 0, rep.stderr
    write_recording(rec, tmp_path / "again.csv")
    for name in ("est.csv", "rep.csv", "again.csv"):
        t = np.loadtxt(tmp_path / name, delimiter=",", skiprows=1, ndmin=2)[:, 0]
        assert np.unique(t).size == t.size, name
        np.testing.assert_allclose(t, rec.time, rtol=0, atol=1e-6, err_msg=name)


def test_underscore_in_a_number_is_not_read_as_digits(tmp_path: Path) -> None:
    rows = _rows()
    rows[10][8] = "0_5"  # float() reads 5.0: a current ten times the cell's
    with pytest.raises(RecordingError, match=r"line 12, column 'motor_current_2': not a number"):
        read_recording(_write(tmp_path / "rec.csv", HEADER, rows))


@pytest.mark.parametrize(("scale", "refused"), [(1.0, False), (1e3, True), (1e-3, True)])
def test_leg_rates_in_mm_per_s_without_unit_are_refused(
    tmp_path: Path, scale: float, refused: bool
) -> None:
    rows = []
    for r in _rows(n=200):
        t = float(r[0])
        rows.append(r + [repr(scale * 0.01 * math.cos(t))] * 6)  # the legs' 0.01 sin t
    path = _write(tmp_path / "rec.csv", HEADER + [f"leg_rate_{i}" for i in range(1, 7)], rows)
    if refused:
        with pytest.raises(RecordingError, match=r"columns leg_rate_1..6: .* times the rate"):
            read_recording(path)
    else:
        assert read_recording(path).leg_rates is not None


@pytest.mark.parametrize("command", ["estimate", "identify"])
def test_regression_currents_in_ma_were_read_as_amperes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    # Before: `stewart estimate` on a recording whose currents were logged in mA (no unit in
    # the header) wrote forces of about 2 MN with exit 0. Now refused, naming the scale; the
    # same file in A is read.
    from stewart.cli import main
    from stewart.scenario import load_scenario
    from stewart.simulate import recording_from_result, run

    rec = recording_from_result(run(load_scenario("paper").set("duration", 2.0)))
    good, bad = tmp_path / "a.csv", tmp_path / "ma.csv"
    write_recording(rec, good)
    rec.currents = rec.currents * 1000.0
    write_recording(rec, bad)
    assert read_recording(bad).currents.max() > 100.0
    name = "out.csv" if command == "estimate" else "cal.toml"
    out = ["--out", str(tmp_path / name)]
    assert main([command, str(bad), *out]) == 2
    err = capsys.readouterr().err
    assert "must be in A (mA? convert them)" in err and "times what this platform" in err
    if command == "estimate":
        assert main([command, str(good), *out]) == 0


def test_regression_the_reference_csv_read_1_5_as_15_and_split_quoted_cells(tmp_path: Path) -> None:
    # The scenario's reference CSV had a reader of its own (`line.split(",")`, `float`): a
    # cell "1_6" was 16 m, and a quoted header or cell was refused as a missing column or
    # not a number. Now it reads its cells as a recording's (`CsvColumns`).
    from stewart import PlatformFileError
    from stewart.scenario import read_reference_csv

    path = tmp_path / "ref.csv"
    path.write_text('"time","x","y","z","phi","theta","psi"\n0,0,0,"1.6",0,0,0\n1,0,0,1.6,0,0,0\n')
    assert read_reference_csv(path)[:, 3].tolist() == [1.6, 1.6]
    path.write_text("time,x,y,z,phi,theta,psi\n0,0,0,1.6,0,0,0\n1,0,0,1_6,0,0,0\n")
    with pytest.raises(PlatformFileError, match=r"line 3, column 'z': not a number: '1_6'"):
        read_reference_csv(path)


def test_regression_a_leg_rate_of_the_opposite_sign_was_read(tmp_path: Path) -> None:
    # A drive whose velocity is signed against its position: the rates' magnitude matches
    # the lengths' change, so the unit check passed it, and the estimate took it as it was.
    t = np.arange(200) * 0.01
    legs = 1.7 + 0.05 * np.sin(t)[:, None] * np.ones(6)
    rates = 0.05 * np.cos(t)[:, None] * np.ones(6)
    rates[:, 3] *= -1.0
    cur = 0.5 + 0.0 * legs
    header = HEADER + [f"leg_rate_{i}" for i in range(1, 7)]
    rows = [[repr(float(x)) for x in row] for row in np.column_stack([t, legs, cur, rates])]
    path = _write(tmp_path / "r.csv", header, rows)
    with pytest.raises(RecordingError, match=r"column leg_rate_4: runs against .* leg_length_4"):
        read_recording(path)
    rates[:, 3] *= -1.0
    rows = [[repr(float(x)) for x in row] for row in np.column_stack([t, legs, cur, rates])]
    assert read_recording(_write(tmp_path / "ok.csv", header, rows)).leg_rates is not None
