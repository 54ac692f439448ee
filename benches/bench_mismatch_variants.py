"""The harder machine's targets on machines the shipped scenario does not describe.

Run: python benches/bench_mismatch_variants.py [--seeds 1,2,3] [--friction 1.2,1.5,1.8]
[--payload 0,20,40] [--kt 0.97,1.03] [--methods paper,momentum,kalman] [--set KEY=VALUE ...]
(markdown table; ``--set`` overrides a scenario key, the value parsed as TOML, e.g.
``--set estimator.adaptation.static_split=true``)

``scenarios/paper-mismatch.toml`` (warm-up 5 s, start tare 0.3 s, push at 12 s) with its
machine's friction scale, payload and torque-constant factor replaced by every combination
given, over the noise seeds given. Per method, the worst case over the variants and seeds of
issue 11's targets: the largest |true - reference| in z outside contact after the first 5 s
(and from 4 s after the push ends; target < 5 mm), the push's end against the second-order
response in x and z (target within 10 %), and the adapted friction at the end (the file's plus
what was learnt, per leg) against the machine's in the model's units (the machine's friction
over its torque-constant factor: target within 10 %); and how many of the runs meet all of them.
"""

from __future__ import annotations

import argparse
import itertools
from typing import Any

import numpy as np
import tomllib

from stewart.scenario import load_scenario
from stewart.simulate import run


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def measure(
    method: str,
    seed: int,
    friction: float,
    payload: float,
    kt: float,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One run's figures against the targets."""
    sc = load_scenario("paper-mismatch").set("estimator.method", method).set("plant.seed", seed)
    for key, value in (overrides or {}).items():
        sc.set(key, value)
    sc.set("mismatch.friction_scale", friction).set("mismatch.payload_mass", payload)
    sc.set("mismatch.torque_constant_scale", kt)
    res = run(sc)
    col = res.column
    t = col("time_s")
    push = res.summary["pushes"][0]
    free = (t > 5.0) & ((t < push["start_s"]) | (t > push["end_s"] + 4.0))
    dz = np.abs(col("true_z_m") - col("ref_z_m"))[free]
    # The reference platform's file: 20 N Coulomb, 200 N s/m viscous on every leg.
    coulomb = 20.0 + np.array([col(f"adapt_coulomb_{i}_n")[-1] for i in range(1, 7)])
    viscous = 200.0 + np.array([col(f"adapt_viscous_{i}_n_s_m")[-1] for i in range(1, 7)])
    stops = [e["cause"] for e in res.summary["supervisor_events"] if e["state"] == "stopping"]
    return {
        "free_z_mm": float(dz.max() * 1e3),
        "push_x_pct": 100.0 * (push["x_deviation_m"] / push["x_expected_m"] - 1.0),
        "push_z_pct": 100.0 * (push["z_deviation_m"] / push["z_expected_m"] - 1.0),
        "coulomb_pct": float(np.abs(coulomb / (20.0 * friction / kt) - 1.0).max() * 100.0),
        "viscous_pct": float(np.abs(viscous / (200.0 * friction / kt) - 1.0).max() * 100.0),
        "stopped": bool(stops),
    }


def _met(r: dict[str, Any]) -> bool:
    return (
        not r["stopped"]
        and r["free_z_mm"] < 5.0
        and abs(r["push_x_pct"]) <= 10.0
        and abs(r["push_z_pct"]) <= 10.0
        and r["coulomb_pct"] <= 10.0
        and r["viscous_pct"] <= 10.0
    )


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=lambda s: [int(v) for v in s.split(",")], default=[1, 2, 3])
    parser.add_argument("--friction", type=_floats, default=[1.2, 1.5, 1.8])
    parser.add_argument("--payload", type=_floats, default=[0.0, 20.0, 40.0])
    parser.add_argument("--kt", type=_floats, default=[0.97, 1.03])
    parser.add_argument("--methods", default="paper,momentum,kalman")
    parser.add_argument("--rows", action="store_true", help="also print every run")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        overrides[key] = tomllib.loads(f"v = {value}")["v"]
    print(
        "| method | runs meeting all | worst free z mm | push x | push z "
        "| worst Coulomb / viscous error | stops |"
    )
    print("|---|---|---|---|---|---|---|")
    for method in args.methods.split(","):
        runs = []
        for seed, f, m, kt in itertools.product(args.seeds, args.friction, args.payload, args.kt):
            r = measure(method, seed, f, m, kt, overrides)
            runs.append(r)
            if args.rows:
                print(f"<!-- {method} seed {seed} friction x{f} payload {m} kg K_t x{kt}: {r} -->")
        px = [r["push_x_pct"] for r in runs]
        pz = [r["push_z_pct"] for r in runs]
        print(
            f"| {method} | {sum(map(_met, runs))} / {len(runs)} "
            f"| {max(r['free_z_mm'] for r in runs):.1f} "
            f"| {min(px):+.1f} .. {max(px):+.1f} % | {min(pz):+.1f} .. {max(pz):+.1f} % "
            f"| {max(r['coulomb_pct'] for r in runs):.1f} / "
            f"{max(r['viscous_pct'] for r in runs):.1f} % | {sum(r['stopped'] for r in runs)} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
