"""Sweep designs (Latin hypercube, overrides), the Parquet outputs, and the command's refusals."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

import stewart
from stewart._core import simulation_log_columns
from stewart.cli import main
from stewart.extras import MissingDependencyError
from stewart.scenario import load_scenario
from stewart.sweep import latin_hypercube, latin_hypercube_unit, overrides

pq = pytest.importorskip("pyarrow.parquet")


def short(duration: float = 0.3):
    sc = load_scenario("paper-1khz").set("duration", duration)
    return sc.set("wrench", [{"start": 0.05, "end": 0.2, "value": [100.0, 0, 0, 0, 0, 0]}])


@pytest.mark.parametrize(("n", "d", "seed"), [(1, 1, 0), (7, 3, 1), (50, 4, 2), (64, 1, 3)])
def test_latin_hypercube_has_one_point_in_each_stratum_of_each_dimension(n, d, seed):
    u = latin_hypercube_unit(n, d, seed)
    assert u.shape == (n, d) and (u >= 0).all() and (u < 1).all()
    for j in range(d):
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    np.testing.assert_array_equal(u, latin_hypercube_unit(n, d, seed))  # same seed, same points
    if n > 1:
        assert not np.array_equal(u, latin_hypercube_unit(n, d, seed + 1))


def test_latin_hypercube_points_cover_the_ranges_and_set_the_fields():
    base = short()
    points = latin_hypercube(base, {"plant.seed": (1, 5), "impedance.damping_ratio": (0.5, 2)}, 8)
    assert len(points) == 8
    for p, sc in points:
        assert 1 <= p["plant.seed"] < 5 and sc.get("plant.seed") == p["plant.seed"]
        k, m, c = (np.asarray(sc.get(f"impedance.{f}")) for f in ("stiffness", "mass", "damping"))
        np.testing.assert_allclose(c / (2 * np.sqrt(k * m)), p["impedance.damping_ratio"])
    strata = sorted(int((p["impedance.damping_ratio"] - 0.5) / 1.5 * 8) for p, _ in points)
    assert strata == list(range(8))
    with pytest.raises(stewart.InputError, match="low <= high"):
        latin_hypercube(base, {"plant.seed": (5, 1)}, 3)


def test_overrides_set_each_run_s_own_fields():
    base = short()
    items = [{"plant.seed": 3}, {"impedance.stiffness": [400.0] * 6, "plant.seed": 4}]
    (p0, s0), (p1, s1) = overrides(base, items)
    assert p0 == items[0] and s0.get("plant.seed") == 3
    assert s1.get("impedance.stiffness") == [400.0] * 6 and s1.get("plant.seed") == 4
    assert base.get("impedance.stiffness") != [400.0] * 6
    with pytest.raises(stewart.InputError, match="non-empty"):
        overrides(base, [])


@pytest.fixture()
def scenario_file(tmp_path):
    path = tmp_path / "s.toml"
    text = stewart.scenario.scenario_path("paper-1khz").read_text()
    text = text.replace("duration = 15.0", "duration = 0.3")
    platform = stewart.preset_path("reference")
    path.write_text(
        f'platform = "{platform}"\n'
        + "\n".join(line for line in text.splitlines() if not line.startswith("platform"))
    )
    return path


def test_a_sample_sweep_writes_parquet_rows_and_logs_and_its_figures(scenario_file, tmp_path):
    out = tmp_path / "lhs"
    argv = ["sweep", str(scenario_file), "--sample", "impedance.damping_ratio=0.6:1.6"]
    argv += ["--sample", "impedance.natural_frequency=3:8", "--samples", "5", "--seed", "4"]
    rc = main([*argv, "--logs", "--plot", "--quiet", "--out", str(out)])
    assert rc == 0
    rows = pq.read_table(out / "sweep.parquet")
    assert rows.num_rows == 5
    assert rows.column("run").to_pylist() == list(range(5))
    assert rows.schema.field("x_deviation_m").metadata[b"unit"] == b"m"
    assert rows.schema.field("x_settling_s").metadata[b"unit"] == b"s"
    assert all(rows.column("ok").to_pylist())
    csv = (out / "sweep.csv").read_text().splitlines()
    assert len(csv) == 6 and csv[0].startswith("impedance.damping_ratio,impedance.natural_freq")
    logs = pq.read_table(out / "logs.parquet")
    assert logs.num_rows == 5 * 301 and logs.num_columns == 1 + len(simulation_log_columns())
    assert sorted(set(logs.column("run").to_pylist())) == list(range(5))
    assert logs.schema.field("time_s").metadata[b"unit"] == b"s"
    # The logs are the runs' own: run 2's against running its scenario alone.
    record = json.loads((out / "sweep.json").read_text())
    point = record["runs"][2]["point"]
    sc = stewart.sweep.apply_point(load_scenario(scenario_file), point)
    alone = stewart.simulate.run(sc)
    import pyarrow.compute as pc

    mine = logs.filter(pc.equal(logs.column("run"), 2))
    np.testing.assert_array_equal(mine.column("true_x_m").to_numpy(), alone.column("true_x_m"))
    assert record["runs"][2]["summary"] == json.loads(json.dumps(alone.summary))
    for name in ("distributions.png", "samples.png"):
        assert (out / name).stat().st_size > 10_000
    assert not list(tmp_path.glob(".stewart-logs.*"))  # the temporary log file moved in


def test_an_overrides_file_gives_one_run_per_table(scenario_file, tmp_path):
    spec = tmp_path / "runs.toml"
    spec.write_text('[[run]]\nplant.seed = 2\n\n[[run]]\n"plant.seed" = 3\nduration = 0.2\n')
    out = tmp_path / "ov"
    rc = main(["sweep", str(scenario_file), "--overrides", str(spec), "--quiet", "--out", str(out)])
    assert rc == 0
    rows = pq.read_table(out / "sweep.parquet").to_pylist()
    assert [r["plant.seed"] for r in rows] == [2, 3]
    assert [r["duration"] for r in rows] == [None, 0.2] and [r["samples"] for r in rows] == [
        301,
        201,
    ]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--vary", "impedance.natral_frequency=1,2"], "--vary impedance.natral_frequency"),
        (["--vary", "plant.sed=1,2"], "unknown field `sed`"),
        (["--sample", "plant.seed=3:1", "--samples", "2"], "--sample 'plant.seed=3:1'"),
        (["--sample", "plant.seed=1:3"], "--samples must be > 0"),
        (["--vary", "plant.seed=1", "--sample", "plant.seed=1:2"], "give one design"),
        ([], "give one design"),
        (["--vary", "plant.seed=1", "--workers", "0"], "--workers must be > 0"),
        (["--vary", "plant.seed=1", "--workers", "-2"], "--workers must be > 0"),
        (["--vary", "plant.seed=1", "--scheduler", "localhost"], "--scheduler 'localhost'"),
        (["--vary", "plant.seed=1", "--scheduler", "tcp://h:99999"], "tcp://HOST:PORT"),
        (["--vary", "plant.seed=1", "--scheduler", "tcp://a:1", "--workers", "2"], "one of"),
        (["--vary", "plant.seed=1", "--chunk", "2"], "--chunk is for a cluster"),
        (["--vary", "plant.seed=1", "--threads", "-1"], "--threads must be >= 0"),
        (["--overrides", "missing.json"], "--overrides missing.json: cannot read"),
    ],
)
def test_bad_sweep_options_are_refused_naming_them(scenario_file, tmp_path, capsys, extra, message):
    out = tmp_path / "bad"
    assert main(["sweep", str(scenario_file), *extra, "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_a_scheduler_that_does_not_answer_is_named():
    pytest.importorskip("distributed")
    import socket

    from stewart.sweep.cluster import connect

    with socket.socket() as s:  # a free port on the loopback: nobody listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    with (
        pytest.raises(stewart.InputError, match=f"--scheduler {address}: no scheduler answered"),
        connect(scheduler=address, timeout_s=1.0),
    ):
        pass


@pytest.mark.parametrize(
    ("module", "option", "extra"),
    [("distributed", ["--workers", "2"], "dask"), ("pyarrow", ["--logs"], "parquet")],
)
def test_a_missing_extra_is_named_with_what_to_install(
    scenario_file, tmp_path, capsys, monkeypatch, module, option, extra
):
    for name in list(sys.modules):
        if name == module or name.startswith(module + "."):
            monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, module, None)
    out = tmp_path / "o"
    argv = ["sweep", str(scenario_file), "--vary", "plant.seed=1", *option, "--quiet"]
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "MissingDependencyError" in err and f"pip install 'stewart[{extra}]'" in err
    assert "Traceback" not in err and not out.exists()
    with pytest.raises(MissingDependencyError, match=extra):
        if module == "pyarrow":
            stewart.sweep.write_parquet([], tmp_path / "x.parquet")
        else:
            from stewart.sweep.cluster import connect

            with connect(workers=1):
                pass


def test_without_pyarrow_the_csv_is_still_written(scenario_file, tmp_path, capsys, monkeypatch):
    for name in [n for n in sys.modules if n == "pyarrow" or n.startswith("pyarrow.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    out = tmp_path / "o"
    argv = ["sweep", str(scenario_file), "--vary", "plant.seed=1,2", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    assert (out / "sweep.csv").is_file() and not (out / "sweep.parquet").exists()
    assert "pip install 'stewart[parquet]'" in capsys.readouterr().out


def test_regression_ctrl_c_mid_sweep_discarded_every_completed_run(
    scenario_file, tmp_path, capsys, monkeypatch
):
    import importlib
    import signal

    sweep_table = importlib.import_module("stewart.sweep.table")

    written = []
    write_log = sweep_table.LogWriter.write

    def write(self, run, log):  # Ctrl-C while run 1's log is being written: deferred
        written.append(run)
        if len(written) == 2:
            signal.raise_signal(signal.SIGINT)
        write_log(self, run, log)

    write_csv = sweep_table.write_table

    def write_table(rows, path):  # a second Ctrl-C while the results are written: ignored
        signal.raise_signal(signal.SIGINT)
        write_csv(rows, path)

    monkeypatch.setattr(sweep_table.LogWriter, "write", write)
    monkeypatch.setattr(sweep_table, "write_table", write_table)
    out = tmp_path / "int"
    argv = ["sweep", str(scenario_file), "--vary", "plant.seed=1,2,3,4,5,6", "--threads", "1"]
    assert main([*argv, "--logs", "--plot", "--quiet", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "interrupted: 2 of 6 runs completed" in err
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    record = json.loads((out / "sweep.json").read_text())
    assert record["interrupted"] is True and record["runs_planned"] == 6
    assert [r["run"] for r in record["runs"]] == [0, 1]
    assert [r["point"]["plant.seed"] for r in record["runs"]] == [1, 2]
    rows = pq.read_table(out / "sweep.parquet")
    assert rows.column("run").to_pylist() == [0, 1] and all(rows.column("ok").to_pylist())
    assert len((out / "sweep.csv").read_text().splitlines()) == 3
    logs = pq.read_table(out / "logs.parquet", columns=["run"])
    assert sorted(set(logs.column("run").to_pylist())) == [0, 1]
    assert sorted(p.name for p in out.iterdir()) == [
        "logs.parquet",
        "sweep.csv",
        "sweep.json",
        "sweep.parquet",
    ]
    assert not list(tmp_path.glob(".*.part")) and not list(tmp_path.glob(".stewart-logs.*"))


def test_regression_a_grid_reported_a_mass_the_run_did_not_use(scenario_file, tmp_path, capsys):
    base = short()
    w = "impedance.natural_frequency"
    for field, key in (("impedance.mass", w), ("impedance.damping", w)):
        with pytest.raises(stewart.InputError, match=f"`{field}` and `{key}`"):
            stewart.sweep.grid(base, {field: [[5.0] * 6], key: [5.0]})
    ratio = "impedance.damping_ratio"
    with pytest.raises(
        stewart.InputError, match=rf"overrides\[1\]: `impedance.damping` and `{ratio}`"
    ):
        overrides(base, [{"plant.seed": 1}, {"impedance.damping": [1.0] * 6, ratio: 1.0}])
    # A mass next to a damping ratio is no conflict: the run uses that mass, exactly.
    ((p, sc),) = stewart.sweep.grid(base, {"impedance.mass": [[7.0] * 6], ratio: [0.9]})
    assert sc.get("impedance.mass") == p["impedance.mass"] == [7.0] * 6
    k, m, c = (np.asarray(sc.get(f"impedance.{f}")) for f in ("stiffness", "mass", "damping"))
    np.testing.assert_allclose(c / (2 * np.sqrt(k * m)), 0.9)
    out = tmp_path / "o"
    argv = ["sweep", str(scenario_file), "--vary", "impedance.mass=" + json.dumps([5.0] * 6)]
    assert main([*argv, "--vary", f"{w}=3,5", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"`impedance.mass` and `{w}`" in err and "Traceback" not in err and not out.exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--vary", "impedance.natural_frequency=abc"], "got 'abc'"),
        (["--vary", "impedance.natural_frequency=true"], "got True"),
        (["--vary", "impedance.damping_ratio=-1"], "damping_ratio` = -1"),
        (["--overrides", "{ov}"], "overrides[0]: `impedance.damping_ratio`: expected a finite"),
        (["--sample", "plant.seed=1:2", "--samples", "2", "--seed", "-1"], "--seed must be >= 0"),
        (["--sample", "plant.seed=1:2", "--samples", "100000000000"], "at most 100000 runs"),
        (["--vary", "plant.sed=1"], "--vary plant.sed=1: `plant.sed`: unknown field `sed`"),
        (["--vary", "controller.period=0.0015", "--vary", "plant.step=1e-4,1e-3"], "--vary run 1"),
        (["--vary", "plant.seed=1", "--workers", "0"], "--workers must be > 0"),
    ],
)
def test_regression_bad_sweep_values_gave_tracebacks_instead_of_one_line(
    scenario_file, tmp_path, capsys, extra, message
):
    ov = tmp_path / "ov.json"
    ov.write_text('[{"impedance.damping_ratio": "high"}]')
    out = tmp_path / "bad"
    argv = ["sweep", str(scenario_file), *[a.format(ov=ov) for a in extra], "--out", str(out)]
    assert main([*argv, "--quiet"]) == 2
    captured = capsys.readouterr()
    assert message in captured.err and "Traceback" not in captured.err, captured.err
    assert len(captured.err.strip().splitlines()) == 1 and not out.exists()
    assert "platform file" not in captured.err
    if "--workers" in extra:
        assert "threads" not in captured.out  # refused before the sweep is announced


def test_regression_latin_hypercube_arguments_gave_numpy_errors():
    base = short()
    with pytest.raises(stewart.ArgumentTypeError, match="`n` must be an integer"):
        latin_hypercube(base, {"duration": (0.1, 0.2)}, 2.5)
    with pytest.raises(stewart.InputError, match="seed must be >= 0"):
        latin_hypercube(base, {"duration": (0.1, 0.2)}, 2, seed=-1)
    with pytest.raises(stewart.InputError, match="at most 100000"):
        latin_hypercube_unit(10**11, 1, 0)


def test_regression_a_sweep_deleted_input_files_its_points_named_in_out(
    scenario_file, tmp_path, capsys
):
    out = tmp_path / "study"
    argv = ["sweep", str(scenario_file), "--quiet", "--out", str(out)]
    assert main([*argv, "--vary", "plant.seed=1"]) == 0  # a previous sweep there
    mine = out / "mine.toml"
    mine.write_text(stewart.preset_path("reference").read_text())
    ov = tmp_path / "ov.json"
    for field in ("platform", "plant.platform"):
        ov.write_text(json.dumps([{"plant.seed": 2}, {field: str(mine)}]))
        for design in (["--overrides", str(ov)], ["--vary", f"{field}={json.dumps(str(mine))}"]):
            assert main([*argv, *design]) == 2
            err = capsys.readouterr().err
            assert f"holds the input {mine}" in err and mine.is_file()
    assert (out / "sweep.json").is_file()


def test_regression_logs_failed_when_the_out_parent_did_not_exist(scenario_file, tmp_path):
    out = tmp_path / "new" / "parent" / "sweep"
    argv = ["sweep", str(scenario_file), "--vary", "plant.seed=1", "--logs", "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / "logs.parquet").is_file() and (out / "sweep.json").is_file()
    assert not list(out.parent.glob(".stewart-logs.*"))


@pytest.mark.parametrize(
    "design",
    [
        ["--vary", "plant.seed=1,2", "--vary", "plant.seed=3,4"],
        ["--sample", "plant.seed=1:2", "--sample", "plant.seed=3:4", "--samples", "2"],
    ],
)
def test_regression_a_field_given_twice_dropped_the_first(scenario_file, tmp_path, capsys, design):
    out = tmp_path / "o"
    assert main(["sweep", str(scenario_file), *design, "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{design[0]} plant.seed: given twice" in err and not out.exists()


def test_regression_overrides_toml_keys_outside_run_were_ignored(scenario_file, tmp_path, capsys):
    spec = tmp_path / "runs.toml"
    spec.write_text(
        "duration = 1.0\n[mismatch]\nfriction_scale = 2.0\n\n[[run]]\nplant.seed = 1\n"
        "[[runs]]\nplant.seed = 2\n"
    )
    out = tmp_path / "o"
    argv = ["sweep", str(scenario_file), "--overrides", str(spec), "--quiet", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "unknown top-level keys `duration`, `mismatch`, `runs`" in err and not out.exists()


def test_regression_point_fields_had_wrong_units_in_parquet(scenario_file, tmp_path):
    out = tmp_path / "u"
    argv = ["sweep", str(scenario_file), "--vary", "impedance.natural_frequency=3,5"]
    argv += ["--vary", "duration=0.1", "--vary", "impedance.damping_ratio=1"]
    assert main([*argv, "--quiet", "--out", str(out)]) == 0
    schema = pq.read_schema(out / "sweep.parquet")
    units = {n: schema.field(n).metadata[b"unit"].decode() for n in schema.names}
    assert units["impedance.natural_frequency"] == "rad/s" and units["duration"] == "s"
    assert units["impedance.damping_ratio"] == "1" and units["x_deviation_m"] == "m"
    assert units["run"] == "" and units["ok"] == ""
    import importlib

    point_units = importlib.import_module("stewart.sweep.table").POINT_UNITS
    assert point_units["impedance.mass"].startswith("kg") and point_units["plant.step"] == "s"


def test_regression_an_override_could_not_switch_a_reference_axis_to_another_kind(
    tmp_path: Path,
) -> None:
    # A profile table given in an override was merged field by field into the base's sine,
    # then refused for the sine's `offset`, a field the user did not write.
    base = tmp_path / "paper.toml"
    text = (Path(stewart.__file__).parent / "scenarios" / "paper.toml").read_text()
    text = text.replace("duration = 15.0", "duration = 1.0")
    base.write_text(text.replace('"../presets/reference.toml"', '"reference"'))
    toml = tmp_path / "ov.toml"
    toml.write_text('[[run]]\nreference.z = { kind = "constant", value = 1.5 }\n')
    js = tmp_path / "ov.json"
    js.write_text('[{"reference.z": {"kind": "ramps", "points": [[0, 1.6], [1, 1.5]]}}]')
    for i, ov in enumerate((toml, js)):
        out = tmp_path / f"out{i}"
        assert main(["sweep", str(base), "--overrides", str(ov), "--out", str(out), "--quiet"]) == 0
        record = json.loads((out / "sweep.json").read_text())
        assert record["runs"][0]["error"] is None, record["runs"][0]["error"]


def test_regression_sweep_csv_rounded_every_float_to_six_digits(tmp_path: Path) -> None:
    # An LHS point's value is not a short decimal: the CSV must hold it whole.
    base = tmp_path / "short.toml"
    text = (Path(stewart.__file__).parent / "scenarios" / "paper-1khz.toml").read_text()
    text = text.replace("duration = 15.0", "duration = 0.2")
    base.write_text(text.replace('"../presets/reference.toml"', '"reference"'))
    out = tmp_path / "lhs"
    argv = ["sweep", str(base), "--sample", "impedance.damping_ratio=0.5:2", "--samples", "3"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    record = json.loads((out / "sweep.json").read_text())
    with open(out / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    for row, run in zip(rows, record["runs"], strict=True):
        assert float(row["impedance.damping_ratio"]) == run["point"]["impedance.damping_ratio"]
