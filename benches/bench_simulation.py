"""Time closed-loop runs of the shipped paper scenarios (release build from pip install).

Run: python benches/bench_simulation.py. Prints wall time and real-time factor (simulated
seconds per wall second, one core) as the median of 3 runs.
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
        " | real-time factor |"
    )
    print("|---|---|---|---|---|---|")
    for name in ("paper", "paper-1khz"):
        sc = load_scenario(name)
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            run(sc)
            times.append(time.perf_counter() - t0)
        wall = float(np.median(times))
        dur = float(sc.get("duration"))
        print(
            f"| {name} | {sc.get('controller.period')} s | {sc.get('plant.step')} s | {dur:g} s"
            f" | {wall:.2f} s | {dur / wall:.1f} |"
        )


if __name__ == "__main__":
    main()
