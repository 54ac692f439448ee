"""The compliance loop on a machine whose friction has a Stribeck rise the model does not know.

Run: python benches/bench_stribeck.py [--ratios 1,1.3,1.5,2] [--velocity 0.01] [--seeds 0,1]
[--methods paper,momentum,kalman] [--adaptation on,off] [--set KEY=VALUE ...]
(markdown table; ``--set`` overrides a scenario key of both cases, the value parsed as TOML)

Two cases on the reference platform at 1 kHz with 5 % more friction than its file, the
machine's Coulomb friction raised at low speed by ``mismatch.stribeck_ratio`` (breakaway over
Coulomb friction) with ``mismatch.stribeck_velocity``:

- ``paper``: ``scenarios/paper-1khz.toml`` as shipped (z sine, +100 N x / -50 N z at 6-8 s);
- ``x-sine``: 20 s of a slow x sine (20 mm, 0.2 Hz: the legs move at 10 mm/s at most, below
  the Stribeck velocity) at z = 1.6 m with a z push at 10-13 s (``--push``, 40 N: above the
  adaptation's freeze level, 30 N; 25 N is below it, held out by the push test only, and
  near the estimate's noise on this motion).

Per case, method, adaptation and ratio, over the seeds: the push's end against the
second-order response (%, the worst axis) and the largest |true - reference| outside contact
after the first 5 s (mm: before the push, and from 4 s after it ends), and the supervisor's
stops.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
import tomllib

from stewart.scenario import load_scenario
from stewart.simulate import run, summarize

PUSH_N = 40.0


def _case(name: str):
    sc = load_scenario("scenarios/paper-1khz.toml")
    if name == "x-sine":
        sc.set("duration", 20.0)
        sc.set(
            "reference.x", {"kind": "sine", "offset": 0.0, "amplitude": 0.02, "frequency_hz": 0.2}
        )
        sc.set("reference.z", {"kind": "constant", "value": 1.6})
        sc.set("wrench", [{"start": 10.0, "end": 13.0, "value": [0.0, 0.0, PUSH_N, 0.0, 0.0, 0.0]}])
    return sc


def measure(
    case: str,
    method: str,
    adaptation: bool,
    ratio: float,
    velocity: float,
    seed: int,
    sets: list[tuple[str, object]],
) -> dict:
    """Run one case and return its figures (push %, free deviation mm, stops)."""
    sc = _case(case)
    sc.set("estimator.method", method).set("estimator.adaptation.enabled", adaptation)
    sc.set("mismatch.stribeck_ratio", ratio).set("mismatch.stribeck_velocity", velocity)
    sc.set("plant.seed", seed)
    for k, v in sets:
        sc.set(k, v)
    res = run(sc)
    s = summarize(res)
    stops = [e["cause"] for e in s["supervisor_events"] if e["cause"] not in ("reset",)]
    if not s["pushes"]:
        return {"push": float("nan"), "free_mm": float("nan"), "stops": stops or ["no push"]}
    push = s["pushes"][0]
    errs = [
        100.0 * (push[f"{a}_deviation_m"] / push[f"{a}_expected_m"] - 1.0)
        for a in "xyz"
        if abs(push.get(f"{a}_expected_m") or 0.0) > 1e-3
    ]
    t = res.column("time_s")
    w = res.column("applied_fz_n") ** 2 + res.column("applied_fx_n") ** 2 > 0
    # Outside contact: after 5 s, before the push and from 4 s after it ends.
    free = (t > 5.0) & ((t < push["start_s"]) | (t > push["end_s"] + 4.0)) & ~w
    dev = max(
        float(np.abs(res.column(f"true_{a}_m") - res.column(f"ref_{a}_m"))[free].max())
        for a in "xyz"
    )
    worst = max(errs, key=abs) if errs else float("nan")
    return {"push": worst, "free_mm": 1000.0 * dev, "stops": stops}


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ratios", default="1,1.3,1.5,2")
    ap.add_argument("--velocity", type=float, default=0.01)
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--methods", default="paper,momentum,kalman")
    ap.add_argument("--adaptation", default="on,off")
    ap.add_argument("--cases", default="paper,x-sine")
    ap.add_argument("--push", type=float, default=PUSH_N, help="x-sine's z push, N")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    globals()["PUSH_N"] = a.push
    sets = []
    for kv in a.set:
        k, v = kv.split("=", 1)
        sets.append((k, tomllib.loads(f"v = {v}")["v"]))
    ratios = [float(v) for v in a.ratios.split(",")]
    seeds = [int(v) for v in a.seeds.split(",")]
    print(
        f"Stribeck velocity {a.velocity} m/s, seeds {seeds}; push: worst axis against the "
        "second-order response, range over the seeds; free: largest deviation outside contact"
    )
    print()
    print("| case | method | adaptation | " + " | ".join(f"r = {r:g}" for r in ratios) + " |")
    print("|---|---|---|" + "---|" * len(ratios))
    for case, method, ad in itertools.product(
        a.cases.split(","), a.methods.split(","), a.adaptation.split(",")
    ):
        cells = []
        for r in ratios:
            ms = [measure(case, method, ad == "on", r, a.velocity, s, sets) for s in seeds]
            p = [m["push"] for m in ms]
            f = max(m["free_mm"] for m in ms)
            stops = sorted({c for m in ms for c in m["stops"] if c != "warmup_over"})
            cell = f"{min(p):+.0f}..{max(p):+.0f} %, {f:.1f} mm"
            if stops:
                cell += " (" + ", ".join(stops) + ")"
            cells.append(cell)
        print(f"| {case} | {method} | {ad} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
