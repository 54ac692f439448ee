"""The compliance loop on a machine the model does not match (issue 11's table).

Run: python benches/bench_mismatch.py [--seeds N] [--set KEY=VALUE ...] [SCENARIO ...]
(markdown table; about 30 s per seed). With ``--seeds N`` each figure is the worst over the
noise seeds 1..N for the deviations and false contacts, and the push figures are given as
their range over the seeds: at 50 Hz the current noise alone moves the push's end by a few
percent from seed to seed, so one seed says little. ``--set`` overrides a scenario key (the
value parsed as TOML), e.g. ``--set estimator.noise_sigmas=2``.

Each shipped scenario as it is (``paper`` at 50 Hz, ``paper-1khz``: 5 % more friction in the
machine than in the platform file, noise, drive dynamics), run with every estimator method.
Figures from the run's log and summary:
- largest |deviation from the reference| outside contact, per axis: after the first second, and
  from 4 s after each push ends (the admittance's own return, 0.5 s slowest time constant, is
  then below 0.1 mm);
- the deviation at the end of each push against the second-order response, in percent;
- the fraction of samples outside contact with the contact flag set (10 N).
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
import tomllib

from stewart.scenario import load_scenario
from stewart.simulate import run

METHODS = ("paper", "momentum", "kalman")


def measure(
    name: str, method: str, seed: int | None = None, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Run scenario ``name`` with ``method`` (and noise ``seed``) and return the figures."""
    scenario = load_scenario(name).set("estimator.method", method)
    if seed is not None:
        scenario = scenario.set("plant.seed", seed)
    for key, value in (overrides or {}).items():
        scenario = scenario.set(key, value)
    res = run(scenario)
    col = res.column
    t = col("time_s")
    applied = np.column_stack([col(f"applied_{a}_n") for a in ("fx", "fy", "fz")])
    # Outside contact: no applied force, and not within 4 s after one ended (the return).
    contact = np.linalg.norm(applied, axis=1) > 1e-9
    ends = [float(p["end_s"]) for p in res.summary["pushes"]]
    settle = np.zeros_like(contact)
    for end in ends:
        settle |= (t >= end) & (t < end + 4.0)
    free = ~contact & ~settle & (t > 1.0)
    out: dict[str, Any] = {}
    for a in ("x", "z"):
        dev = col(f"true_{a}_m") - col(f"ref_{a}_m")
        out[f"free_{a}_mm"] = float(np.abs(dev[free]).max() * 1e3) if free.any() else np.nan
    push = res.summary["pushes"][0] if res.summary["pushes"] else {}
    for a in ("x", "z"):
        if f"{a}_expected_m" in push:
            out[f"push_{a}_pct"] = 100.0 * (push[f"{a}_deviation_m"] / push[f"{a}_expected_m"] - 1)
    out["false_contact_pct"] = 100.0 * float(
        res.summary["outside_contact"]["false_contact_fraction"]
    )
    stops = [e["cause"] for e in res.summary["supervisor_events"] if e["state"] == "stopping"]
    out["stops"] = ", ".join(stops) or "-"
    return out


def _range(values: list[float]) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:+.1f} %" if len(values) == 1 else f"{lo:+.1f} .. {hi:+.1f} %"


def main() -> None:
    """Print the table for the scenarios named (default: the two paper scenarios)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", default=["paper", "paper-1khz"])
    parser.add_argument("--seeds", type=int, default=0, help="noise seeds 1..N (0: as shipped)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        overrides[key] = tomllib.loads(f"v = {value}")["v"]
    seeds: list[int | None] = list(range(1, args.seeds + 1)) if args.seeds > 0 else [None]
    print(
        "| scenario | method | max free dev x / z mm | push x / z vs 2nd order "
        "| false contact | stops |"
    )
    print("|---|---|---|---|---|---|")
    for name in args.scenarios:
        for method in METHODS:
            runs = [measure(name, method, seed, overrides) for seed in seeds]
            worst = {
                k: max(float(r[k]) for r in runs)
                for k in ("free_x_mm", "free_z_mm", "false_contact_pct")
            }
            push = {
                a: _range([float(r.get(f"push_{a}_pct", np.nan)) for r in runs]) for a in ("x", "z")
            }
            stops = "; ".join(sorted({r["stops"] for r in runs}))
            print(
                f"| {name} | {method} | {worst['free_x_mm']:.1f} / {worst['free_z_mm']:.1f} "
                f"| {push['x']} / {push['z']} | {worst['false_contact_pct']:.1f} % | {stops} |"
            )


if __name__ == "__main__":
    main()
