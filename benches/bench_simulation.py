"""Time closed-loop runs of the shipped paper scenarios (release build from pip install).

Run: python benches/bench_simulation.py. Prints wall time and real-time factor (simulated
seconds per wall second) as the median of 3 runs, and the process's CPU time (the run is on
one thread) as the best of the 3 with its real-time factor per core, which a loaded machine
changes less than the wall time, with each plant integrator (``plant.integrator``,
docs/model.md).
"""

from __future__ import annotations

import time

import numpy as np

from stewart.scenario import load_scenario
from stewart.simulate import run


def main() -> None:
    """Run the timings and print a Markdown table."""
    print(
        "| scenario | controller period | plant step | simulated | wall, median of 3"
        " | real-time factor | CPU, best of 3 | real-time factor per core | integrator |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, integrator in ((n, i) for n in ("paper", "paper-1khz") for i in ("fast", "fine")):
        sc = load_scenario(name).set("plant.integrator", integrator)
        times, cpu = [], []
        for _ in range(3):
            t0, c0 = time.perf_counter(), time.process_time()
            run(sc)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        wall = float(np.median(times))
        best_cpu = min(cpu)
        dur = float(sc.get("duration"))
        print(
            f"| {name} | {sc.get('controller.period')} s | {sc.get('plant.step')} s | {dur:g} s"
            f" | {wall:.3f} s | {dur / wall:.1f} | {best_cpu:.3f} s | {dur / best_cpu:.1f}"
            f" | {integrator} |"
        )


if __name__ == "__main__":
    main()
