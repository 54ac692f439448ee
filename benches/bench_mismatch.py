"""The compliance loop on a machine the model does not match (issue 11's table).

Run: python benches/bench_mismatch.py [SCENARIO ...]   (markdown table; about 30 s)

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

import sys
from typing import Any

import numpy as np

from stewart.scenario import load_scenario
from stewart.simulate import run

METHODS = ("paper", "momentum", "kalman")


def measure(name: str, method: str) -> dict[str, Any]:
    """Run scenario ``name`` with ``method`` and return the table's figures."""
    res = run(load_scenario(name).set("estimator.method", method))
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


def main(names: list[str]) -> None:
    """Print the table for ``names`` (default: the two paper scenarios)."""
    print(
        "| scenario | method | max free dev x / z mm | push x / z vs 2nd order "
        "| false contact | stops |"
    )
    print("|---|---|---|---|---|---|")
    for name in names:
        for method in METHODS:
            m = measure(name, method)
            print(
                f"| {name} | {method} | {m['free_x_mm']:.1f} / {m['free_z_mm']:.1f} "
                f"| {m.get('push_x_pct', np.nan):+.1f} % / {m.get('push_z_pct', np.nan):+.1f} % "
                f"| {m['false_contact_pct']:.1f} % | {m['stops']} |"
            )


if __name__ == "__main__":
    main(sys.argv[1:] or ["paper", "paper-1khz"])
