"""Time closed-loop runs of the shipped paper scenarios (release build from pip install).

Run: python benches/bench_simulation.py. Prints wall time and real-time factor (simulated
seconds per wall second, one core) as the median of 3 runs, with each plant integrator
(``plant.integrator``, docs/model.md).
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
        " | real-time factor | integrator |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, integrator in ((n, i) for n in ("paper", "paper-1khz") for i in ("fast", "fine")):
        sc = load_scenario(name).set("plant.integrator", integrator)
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            run(sc)
            times.append(time.perf_counter() - t0)
        wall = float(np.median(times))
        dur = float(sc.get("duration"))
        print(
            f"| {name} | {sc.get('controller.period')} s | {sc.get('plant.step')} s | {dur:g} s"
            f" | {wall:.3f} s | {dur / wall:.1f} | {integrator} |"
        )


if __name__ == "__main__":
    main()
