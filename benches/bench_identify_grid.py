"""Cost of ``identify(stribeck="auto")``: the core's grid against nine fits one by one.

Run: python benches/bench_identify_grid.py [--repeat 3]   (about 30 s)

On two recordings of free motion: the identify scenario's (20 s at 1 kHz, simulated here) and
the same scenario with a 1.5 x breakaway over 20 mm/s and another seed. Each is fitted at
every velocity of ``stewart.identify.STRIBECK_GRID_M_S`` once by ``identify_stribeck_grid``
(one preparation of the recording) and once by nine ``identify(..., stribeck_velocity=v)``
calls, alternated, ``--repeat`` times; the fastest of each and their ratio, and one fit
without the Stribeck term for scale. The grid's entries are checked against the calls'.
"""

from __future__ import annotations

import argparse
import time

import stewart
from stewart._core import identify, identify_stribeck_grid
from stewart.identify import STRIBECK_GRID_M_S
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run


def main() -> None:
    """Time both ways on each recording and print a markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    platform = stewart.load_platform("reference")
    cases = {
        "identify scenario": load_scenario("identify"),
        "with a 1.5 x breakaway, seed 17": load_scenario("identify")
        .set("plant.seed", 17)
        .set("mismatch.stribeck_ratio", 1.5)
        .set("mismatch.stribeck_velocity", 0.02),
    }
    grid = list(STRIBECK_GRID_M_S)
    print(
        "| recording | samples | nine fits one by one | the grid | ratio | one fit, no Stribeck |"
    )
    print("|---|---|---|---|---|---|")
    for name, scenario in cases.items():
        rec = recording_from_result(run(scenario))
        arrays = (platform, rec.time, rec.leg_lengths, rec.currents)
        one_by_one, together = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            alone = []
            for v in grid:
                try:
                    alone.append(repr(identify(*arrays, stribeck_velocity=v)))
                except stewart.StewartError as e:
                    alone.append(str(e))
            one_by_one.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            fits = identify_stribeck_grid(*arrays, grid)
            together.append(time.perf_counter() - t0)
            assert [str(f) if isinstance(f, Exception) else repr(f) for f in fits] == alone
        t0 = time.perf_counter()
        identify(*arrays)
        single = time.perf_counter() - t0
        a, b = min(one_by_one), min(together)
        print(
            f"| {name} | {len(rec.time)} | {a:.3f} s | {b:.3f} s | {a / b:.2f} | {single:.3f} s |",
            flush=True,
        )


if __name__ == "__main__":
    main()
