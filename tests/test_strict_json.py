"""Every JSON file the command writes is JSON (RFC 8259): a figure a run does not have is
``null``, never Python's bare ``NaN`` that jq, ``JSON.parse`` and most readers refuse; and a
failed sweep run's yes-or-no figure is empty, not "no"."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import stewart
from stewart.cli import main
from stewart.outputs import json_text
from stewart.scenario import load_scenario
from stewart.simulate import run, write_outputs
from stewart.sweep import run_many, table
from stewart.sweep.table import write_parquet, write_table


def strict(text: str) -> object:
    """``json.loads`` that refuses NaN and Infinity, as a strict reader does."""

    def refuse(name: str) -> object:
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_json_text_writes_non_finite_floats_as_null_and_numpy_as_numbers():
    value = {
        "nan": math.nan,
        "inf": [math.inf, -math.inf, 1.5],
        "numpy": np.array([1.0, np.nan]),
        "scalar": np.float64(2.5),
        "count": np.int64(3),
        "nested": ({"x": np.float32("nan")},),
        "flag": np.bool_(True),
    }
    assert strict(json_text(value)) == {
        "nan": None,
        "inf": [None, None, 1.5],
        "numpy": [1.0, None],
        "scalar": 2.5,
        "count": 3,
        "nested": [{"x": None}],
        "flag": True,
    }
    with pytest.raises(TypeError, match="object has no JSON form"):
        json_text({"x": object()})


def test_regression_run_json_held_bare_nan_for_a_run_always_in_contact(tmp_path):
    # A push over the whole run: no sample outside contact, so the free-motion figures are
    # NaN; run.json wrote them as bare NaN, which no strict JSON reader opens.
    sc = load_scenario("push").set("duration", 0.5)
    sc = sc.set("wrench", [{"start": 0.0, "end": 1.0, "value": [40.0, 0, 0, 0, 0, 0]}])
    result = run(sc)
    free = result.summary["outside_contact"]["servo_tracking_rms_m"]
    assert math.isnan(free["x"])  # what the fix is about: a figure the run does not have
    write_outputs(result, tmp_path / "run", plots=False)
    record = strict((tmp_path / "run" / "run.json").read_text())
    assert record["summary"]["outside_contact"]["servo_tracking_rms_m"]["x"] is None
    # The run's folder still opens as a run (its events, its platform).
    from stewart.view.source import load_log

    assert load_log(tmp_path / "run") is not None


def test_regression_a_failed_sweep_run_read_as_no_leg_at_its_end(tmp_path):
    def short() -> stewart.scenario.Scenario:
        return load_scenario("paper-1khz").set("duration", 0.2)

    points = [{"mismatch.payload_mass": 0.0}, {"mismatch.payload_mass": -1e4}]
    runs = run_many([short(), short().set("mismatch.payload_mass", -1e4)])
    assert runs[0].ok and not runs[1].ok
    rows = table(points, runs)
    assert rows[0]["limit_reached"] is False and rows[1]["limit_reached"] is None
    assert math.isnan(rows[1]["x_servo_rms_m"])
    write_table(rows, tmp_path / "sweep.csv")
    header, fine, failed = (tmp_path / "sweep.csv").read_text().splitlines()
    at = header.split(",").index("limit_reached")
    assert fine.split(",")[at] == "False" and failed.split(",")[at] == ""
    pq = pytest.importorskip("pyarrow.parquet")
    write_parquet(rows, tmp_path / "sweep.parquet")
    column = pq.read_table(tmp_path / "sweep.parquet").column("limit_reached")
    assert str(column.type) == "bool" and column.to_pylist() == [False, None]


def test_regression_sweep_json_held_bare_nan_for_runs_always_in_contact(tmp_path, capsys):
    text = stewart.scenario.scenario_path("paper-1khz").read_text()
    scenario = tmp_path / "s.toml"
    text = text.replace("duration = 15.0", "duration = 0.2")
    scenario.write_text(
        f'platform = "{stewart.preset_path("reference")}"\n'
        + "\n".join(line for line in text.splitlines() if not line.startswith("platform"))
        + "\n[[wrench]]\nstart = 0.0\nend = 1.0\nvalue = [40.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
    )
    out = tmp_path / "sweep"
    rc = main(
        [
            "sweep",
            str(scenario),
            "--vary",
            "plant.seed=1,2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0, capsys.readouterr()
    record = strict((out / "sweep.json").read_text())
    # No sample outside contact: the free-motion figures are null, not NaN.
    for r in record["runs"]:
        assert r["error"] is None
        assert r["summary"]["outside_contact"]["servo_tracking_rms_m"]["x"] is None


def test_regression_write_table_took_only_a_path(tmp_path):
    # A str raised AttributeError (`str.parent`); write_parquet took either.
    write_table([{"a": 1.0, "limit_reached": None}], str(tmp_path / "t.csv"))
    assert (tmp_path / "t.csv").read_text().splitlines() == ["a,limit_reached", "1.0,"]
