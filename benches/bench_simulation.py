"""Time closed-loop runs of the shipped paper scenarios (release build from pip install).

Run: python benches/bench_simulation.py [--scenario NAME ...] [--integrator fast|fine ...]
[--repeats N]. Prints wall time and real-time factor (simulated seconds per wall second) as the
median of N runs (3 by default), and the process's CPU time (the run is on one thread) as the
best of the N with its real-time factor per core, which a loaded machine changes less than the
wall time, with each plant integrator (``plant.integrator``, docs/model.md). One run of each
before its N, not timed (the first run after the import pays for loading and warming up).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stewart.scenario import load_scenario
from stewart.simulate import run


def main() -> None:
    """Run the timings and print a Markdown table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", help="shipped scenario (repeatable)")
    parser.add_argument(
        "--integrator", action="append", choices=("fast", "fine"), help="(repeatable)"
    )
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each (default 3)")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    names = args.scenario or ["paper", "paper-1khz"]
    integrators = args.integrator or ["fast", "fine"]
    n = args.repeats
    print(
        f"| scenario | controller period | plant step | simulated | wall, median of {n}"
        f" | real-time factor | CPU, best of {n} | real-time factor per core | integrator |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, integrator in ((s, i) for s in names for i in integrators):
        sc = load_scenario(name).set("plant.integrator", integrator)
        run(sc)
        times, cpu = [], []
        for _ in range(n):
            t0, c0 = time.perf_counter(), time.process_time()
            run(sc)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        wall = float(np.median(times))
        best_cpu = min(cpu)
        dur = float(sc.get("duration"))
        print(
            f"| {name} | {sc.get('controller.period')} s | {sc.get('plant.step')} s | {dur:g} s"
            f" | {wall:.3f} s | {dur / wall:.1f} | {best_cpu:.4f} s | {dur / best_cpu:.1f}"
            f" | {integrator} |"
        )


if __name__ == "__main__":
    main()
