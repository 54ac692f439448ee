"""Sweeps on this machine's threads against a local Dask cluster: wall time and runs per second.

Run: python benches/bench_sweep_cluster.py [--runs 200] [--duration 1.0] [--repeat 1]

Each run is ``scenarios/paper-1khz.toml`` shortened to ``--duration`` s (1 kHz, plant step
0.1 ms), its own ``plant.seed``, through :func:`stewart.sweep.run_many`: on Rust threads (1
and one per core), then on a :class:`distributed.LocalCluster` of 1 and 2 worker processes (one
thread each, default chunks). The cluster's start is timed apart and not in the sweep's wall
time. Every backend's summaries are checked equal to the threads'. With ``--repeat R`` the
four rows are measured R times, interleaved (a machine shared with other jobs loads them alike);
each row gives the 1-minute load average before it. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from datetime import datetime, timezone

from stewart.scenario import load_scenario
from stewart.sweep import run_many
from stewart.sweep.cluster import connect


def main() -> None:
    """Measure and print the table."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    base = load_scenario("paper-1khz").set("duration", args.duration)
    runs = [base.copy().set("plant.seed", 100 + k) for k in range(args.runs)]
    cores = os.cpu_count() or 1
    now = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    print(f"{now}, {platform.processor() or platform.machine()}, {cores} cores")
    print(f"{args.runs} runs of {args.duration:g} s simulated")
    print("| backend | workers | start s | wall s | runs/s | simulated s per wall s | load |")
    print("|---|---|---|---|---|---|---|")
    reference = None

    def row(name: str, workers: int, start: float, client: object = None) -> None:
        nonlocal reference
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        out = run_many(runs, threads=workers, client=client)
        wall = time.perf_counter() - t0
        assert all(r.ok for r in out), [r.error for r in out if not r.ok]
        summaries = [r.summary for r in out]
        if reference is None:
            reference = summaries
        assert summaries == reference, f"{name} gave other results"
        rate = args.runs / wall
        print(
            f"| {name} | {workers} | {start:.1f} | {wall:.2f} | {rate:.1f} "
            f"| {rate * args.duration:.1f} | {load:.1f} |",
            flush=True,
        )

    for _ in range(args.repeat):
        for n in (1, cores):
            row("threads", n, 0.0)
            t0 = time.perf_counter()
            with connect(workers=n) as client:
                start = time.perf_counter() - t0
                row("dask LocalCluster", n, start, client)


if __name__ == "__main__":
    main()
