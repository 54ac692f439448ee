"""Batches on Rust threads: the same results as one run at a time, bad input refused up front,
grids that set what they say, and the `stewart sweep` command."""

from __future__ import annotations

import json

import numpy as np
import pytest

import stewart
from stewart._core import Batch
from stewart.cli import main
from stewart.scenario import load_scenario
from stewart.simulate import run
from stewart.sweep import grid, run_many, table


def short(seed: int, duration: float = 0.4):
    sc = load_scenario("paper-1khz").set("duration", duration).set("plant.seed", seed)
    return sc.set("wrench", [{"start": 0.1, "end": 0.3, "value": [100.0, 0, 0, 0, 0, 0]}])


def test_parallel_runs_match_runs_one_at_a_time():
    scenarios = [short(s) for s in (1, 2, 3)]
    runs = run_many(scenarios, threads=2, keep_logs=True)
    for sc, r in zip(scenarios, runs, strict=True):
        alone = run(sc)
        assert r.ok and r.result is not None
        np.testing.assert_array_equal(r.result.data, alone.data)
        assert r.summary == alone.summary
        assert r.events == alone.events


def test_logs_are_dropped_unless_kept():
    (r,) = run_many([short(1)])
    assert r.ok and r.result is None and r.summary["samples"] == 401


def test_an_invalid_scenario_is_refused_with_its_index_before_anything_runs():
    bad = short(2).set("controller.period", -1.0)
    with pytest.raises(stewart.StewartError, match="scenario 1"):
        run_many([short(1), bad])


def test_batch_arguments_are_checked():
    sc = short(1)
    p = sc.platform()
    with pytest.raises(stewart.InputError, match="one platform per scenario"):
        Batch([p, p], [sc.to_json()])
    b = Batch([p], [sc.to_json()], 1)
    with pytest.raises(stewart.InputError, match="out of range"):
        b.take(5)
    with pytest.raises(stewart.InputError, match="timeout"):
        b.wait(-1.0)
    assert b.wait(60.0) == 1 and b.take(0) is not None and b.take(0) is None
    b.close()
    assert b.total == 0 and b.take(0) is None


def test_a_run_that_fails_is_reported_and_the_others_complete():
    # A payload mismatch of -10 t passes the scenario's checks (finite) but leaves the machine
    # with a negative mass: that run fails inside its worker; the other one completes.
    fine = short(1)
    breaking = short(2).set("mismatch.payload_mass", -1e4)
    runs = run_many([fine, breaking, short(3)], threads=2)
    assert runs[0].ok and runs[2].ok
    assert not runs[1].ok and "run 1" in runs[1].error and "mismatch.payload_mass" in runs[1].error
    assert runs[1].summary == {}


def test_the_grid_sets_the_second_order_impedance_keeping_the_stiffness():
    base = short(1)
    points = grid(
        base, {"impedance.natural_frequency": [2.0, 4.0], "impedance.damping_ratio": [0.5]}
    )
    assert len(points) == 2
    for point, sc in points:
        k = np.asarray(sc.get("impedance.stiffness"))
        m = np.asarray(sc.get("impedance.mass"))
        c = np.asarray(sc.get("impedance.damping"))
        np.testing.assert_allclose(np.sqrt(k / m), point["impedance.natural_frequency"])
        np.testing.assert_allclose(c / (2 * np.sqrt(k * m)), 0.5)
    assert base.get("impedance.mass") == [20, 20, 20, 20, 20, 20]  # the base is not changed
    with pytest.raises(stewart.InputError, match="non-empty"):
        grid(base, {"impedance.damping_ratio": []})


def test_table_rows_carry_the_point_and_the_figures():
    points = grid(short(1), {"plant.seed": [1, 2]})
    runs = run_many([sc for _, sc in points])
    rows = table([p for p, _ in points], runs)
    assert [r["plant.seed"] for r in rows] == [1, 2]
    assert all(r["ok"] and r["final_state"] == "running" for r in rows)
    assert all(np.isfinite(r["x_deviation_m"]) for r in rows)


def test_stewart_sweep_writes_the_table_the_record_and_the_heat_maps(tmp_path, capsys):
    out = tmp_path / "sweep"
    # A shipped scenario, shortened through a copy in tmp_path.
    text = (stewart.scenario.scenario_path("paper-1khz")).read_text()
    scenario = tmp_path / "s.toml"
    platform = stewart.preset_path("reference")
    text = text.replace("duration = 15.0", "duration = 0.3")
    scenario.write_text(
        f'platform = "{platform}"\n'
        + "\n".join(line for line in text.splitlines() if not line.startswith("platform"))
    )
    rc = main(
        [
            "sweep",
            str(scenario),
            "--vary",
            "impedance.natural_frequency=3,5",
            "--vary",
            "impedance.damping_ratio=0.7,1.0",
            "--out",
            str(out),
            "--quiet",
            "--plot",
        ]
    )
    assert rc == 0
    lines = (out / "sweep.csv").read_text().splitlines()
    assert lines[0].startswith("impedance.natural_frequency,impedance.damping_ratio,ok")
    assert len(lines) == 5
    record = json.loads((out / "sweep.json").read_text())
    assert len(record["runs"]) == 4 and record["wall_time_s"] > 0
    assert (out / "sweep.png").stat().st_size > 10_000
    assert "4 of 4 runs completed" in capsys.readouterr().out
    assert main(["sweep", str(scenario), "--vary", "nonsense", "--out", str(out)]) == 2
