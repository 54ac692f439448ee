"""Regressions of the nineteenth hostile review (drives that filter their reported current,
strict JSON, the sweep's table)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from stewart.cli import main
from stewart.outputs import json_text
from stewart.recording import write_recording
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run
from stewart.sweep import run_many
from stewart.sweep.table import POINT_UNITS, table, write_parquet


def test_regression_a_sweep_over_the_current_filter_or_lag_had_no_unit():
    # Before: plant.drive.current_filter and estimator.current_lag (both s, docs/formats.md)
    # were not in POINT_UNITS: a sweep over them wrote a unitless column in sweep.parquet.
    assert POINT_UNITS["plant.drive.current_filter"] == "s"
    assert POINT_UNITS["estimator.current_lag"] == "s"


def test_regression_a_sweep_whose_runs_all_failed_wrote_limit_reached_as_strings(tmp_path):
    # Before: a failed run's limit_reached is None (no answer); with every run failed the
    # Parquet column had no value to type it by and was written as strings, where a sweep
    # with one good run writes bool.
    pq = pytest.importorskip("pyarrow.parquet")
    bad = load_scenario("paper-1khz").set("duration", 0.1).set("mismatch.payload_mass", -1e4)
    runs = run_many([bad, bad])
    assert not any(r.ok for r in runs)
    rows = table([{"p": 1}, {"p": 2}], runs)
    write_parquet(rows, tmp_path / "sweep.parquet")
    schema = pq.read_schema(tmp_path / "sweep.parquet")
    assert str(schema.field("limit_reached").type) == "bool"
    assert str(schema.field("ok").type) == "bool"
    column = pq.read_table(tmp_path / "sweep.parquet").column("limit_reached")
    assert column.to_pylist() == [None, None]


def test_regression_a_bad_current_lag_on_the_command_line_did_not_name_its_flag(tmp_path, capsys):
    # Before: "invalid parameter `estimator.current_lag` = 0.003: ..." and nothing about
    # --current-lag, where every other estimator flag's error says "(given: --flag value)".
    sc = load_scenario("paper-1khz").set("duration", 0.1)
    rec = tmp_path / "rec.csv"
    write_recording(recording_from_result(run(sc)), rec)
    argv = ["estimate", str(rec), "--current-lag", "0.003", "--out", str(tmp_path / "e.csv")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "`estimator.current_lag`" in err and "(given: --current-lag 0.003)" in err


def test_regression_json_text_refused_numpy_dict_keys():
    # Before: TypeError "keys must be str, int, float, bool or None, not int64" for a key
    # that is a NumPy number (a run index from np.arange, say), and ValueError for a NaN key;
    # json_text says NumPy values are written as the numbers they hold.
    text = json_text({np.int64(3): 1.0, np.float64(0.5): [np.nan], math.nan: 2, "a": 3})
    assert json.loads(text) == {"3": 1.0, "0.5": [None], "nan": 2, "a": 3}
