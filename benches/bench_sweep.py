"""Batched closed-loop runs: real-time factor per core, and how wall time grows with the runs.

Run: python benches/bench_sweep.py [--max-runs 1000]   (about 6 min on 2 cores for 1000)

Each run is ``scenarios/paper-1khz.toml`` (15 s simulated at 1 kHz, plant step 0.1 ms), with
its own noise seed, through :func:`stewart.sweep.run_many` (Rust threads, the Python lock
released, each log summarized and dropped). The real-time factor is simulated seconds per wall
second; per core, it is that divided by the threads. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from datetime import date

from stewart.scenario import load_scenario
from stewart.sweep import run_many


def measure(runs: int, threads: int) -> tuple[float, float]:
    """Return (wall seconds, simulated seconds) for ``runs`` runs on ``threads`` threads."""
    base = load_scenario("paper-1khz")
    scenarios = [base.copy().set("plant.seed", 100 + k) for k in range(runs)]
    start = time.perf_counter()
    out = run_many(scenarios, threads=threads)
    wall = time.perf_counter() - start
    assert all(r.ok for r in out), [r.error for r in out if not r.ok]
    return wall, runs * float(base.get("duration"))


def main() -> None:
    """Measure and print the table."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--max-runs", type=int, default=1000)
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    print(f"{date.today()}, {platform.processor() or platform.machine()}, {cores} cores")
    print("| runs | threads | wall s | simulated s | real-time factor | per core | s per run |")
    print("|---|---|---|---|---|---|---|")
    cases = [(2, 1), (2, cores)] + [(n, cores) for n in (1, 10, 100, 1000) if n <= args.max_runs]
    for runs, threads in cases:
        wall, simulated = measure(runs, threads)
        rtf = simulated / wall
        used = min(threads, runs)
        print(
            f"| {runs} | {used} | {wall:.2f} | {simulated:.0f} | {rtf:.1f} | {rtf / used:.1f} "
            f"| {wall / runs:.3f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
