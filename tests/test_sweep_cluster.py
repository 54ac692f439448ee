"""The Dask backend: the same results as the threads run by run, failures recorded, and a
worker killed mid-sweep whose runs Dask runs again."""

from __future__ import annotations

import json
import math
import os
import signal

import pytest

from stewart.scenario import load_scenario
from stewart.sweep import grid, run_many, table
from stewart.sweep.cluster import connect, run_on_cluster
from stewart.sweep.runs import make_tasks

pytest.importorskip("distributed")


def scenarios(n: int, duration: float = 0.4):
    base = load_scenario("paper-1khz").set("duration", duration)
    base.set("wrench", [{"start": 0.1, "end": 0.3, "value": [100.0, 0, 0, 0, 0, 0]}])
    return [
        sc for _, sc in grid(base, {"plant.seed": list(range(1, n + 1)), "duration": [duration]})
    ]


def same(a, b) -> bool:
    """Equal rows, NaN equal to NaN."""
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
        for k in a
    )


@pytest.fixture(scope="module")
def client():
    with connect(workers=2) as c:
        yield c


def test_the_cluster_gives_the_threads_results_run_by_run(client):
    runs = scenarios(6)
    runs[3].set("mismatch.payload_mass", -1e4)  # fails in its worker: recorded, others go on
    threads = run_many(runs, threads=2, keep_logs=True)
    cluster = run_many(runs, client=client, chunk_size=2, keep_logs=True)
    assert [r.ok for r in cluster] == [True, True, True, False, True, True]
    assert "run 3" in cluster[3].error and "mismatch.payload_mass" in cluster[3].error
    assert cluster[3].error == threads[3].error
    for t, c in zip(threads, cluster, strict=True):
        assert c.summary == t.summary and c.events == t.events
        if t.ok:
            assert (c.result.data == t.result.data).all()
    points = [{"run": i} for i in range(len(runs))]
    assert all(
        same(a, b) for a, b in zip(table(points, threads), table(points, cluster), strict=True)
    )
    # Different seeds do differ (the comparison above could fail).
    assert threads[0].summary != threads[1].summary


def _processing_starts(dask_scheduler, keys):
    """How often the scheduler sent each task to a worker, and its last state."""
    story = dask_scheduler.story(*keys)
    return {
        k: (
            sum(1 for s in story if s[0] == k and s[2] == "processing"),
            [s[2] for s in story if s[0] == k][-1],
        )
        for k in keys
    }


def test_a_worker_killed_mid_sweep_has_its_runs_run_again():
    runs = scenarios(16, duration=1.0)
    expected = run_many(runs, threads=2)
    with connect(workers=2) as client:
        pids = client.run(os.getpid)
        outcomes = run_on_cluster(client, make_tasks(runs), chunk_size=2)
        got = [next(outcomes)]
        busy = {w: keys for w, keys in client.processing().items() if keys}
        assert busy, "no worker was running a task"
        worker, keys = next(iter(busy.items()))
        os.kill(pids[worker], signal.SIGKILL)
        got += list(outcomes)
        starts = client.run_on_scheduler(_processing_starts, keys=list(keys))
    # The killed worker's tasks were sent to a worker again, and all completed.
    assert any(n >= 2 for n, _ in starts.values()), starts
    assert all(last in ("memory", "forgotten") for _, last in starts.values()), starts
    assert sorted(o.index for o in got) == list(range(16))
    assert all(o.error is None for o in got), [o.error for o in got if o.error]
    assert all(o.summary == expected[o.index].summary for o in got)


def test_stewart_sweep_on_a_local_cluster_writes_what_the_threads_write(tmp_path, capsys):
    from stewart.cli import main

    argv = ["sweep", "paper-1khz", "--vary", "plant.seed=1,2,3", "--vary", "duration=0.3"]
    assert main([*argv, "--quiet", "--out", str(tmp_path / "threads")]) == 0
    assert main([*argv, "--workers", "2", "--chunk", "2", "--out", str(tmp_path / "dask")]) == 0
    out = capsys.readouterr()
    assert "3 runs (grid, dask)" in out.out and "3 of 3 runs completed" in out.out
    assert "3/3 runs" in out.err  # the progress bar
    csv = (tmp_path / "dask" / "sweep.csv").read_text()
    assert csv == (tmp_path / "threads" / "sweep.csv").read_text()
    record = json.loads((tmp_path / "dask" / "sweep.json").read_text())
    assert record["backend"] == "dask" and len(record["runs"]) == 3
