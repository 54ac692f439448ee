"""Which part of the harder machine's mismatch costs what (docs/estimation.md).

Run: python benches/bench_mismatch_parts.py   (markdown table; about 30 s)

``scenarios/paper-mismatch.toml`` with the supervisor's contact and wrench limits lifted (at
the defaults it stops at the first reversal), one part of the machine's mismatch at a time,
with and without the start tare. Figures: the deviation at the end of the push against the
second-order response, and the largest |true - reference| in z outside contact after the
5 s warm-up (and from 4 s after the push ends).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stewart.scenario import load_scenario
from stewart.simulate import run

NONE: dict[str, Any] = {
    "friction_scale": 1.0,
    "payload_mass": 0.0,
    "torque_constant_scale": 1.0,
    "current_offset": [0.0] * 6,
}
PARTS: list[tuple[str, dict[str, Any]]] = [
    ("nothing", {}),
    ("friction x1.5", {"friction_scale": 1.5}),
    ("20 kg payload", {"payload_mass": 20.0}),
    ("K_t -3 %", {"torque_constant_scale": 0.97}),
    ("0.05 A current offsets", {"current_offset": [0.05] * 6}),
    (
        "all of them (the scenario)",
        {
            "friction_scale": 1.5,
            "payload_mass": 20.0,
            "torque_constant_scale": 0.97,
            "current_offset": [0.05] * 6,
        },
    ),
]


def measure(part: dict[str, Any], tare: bool) -> tuple[float, float, float]:
    """Push x and z against the second-order response (%), free z deviation (mm)."""
    sc = load_scenario("paper-mismatch")
    sc.set("supervisor.contact_force_limit", 1e4).set("supervisor.wrench_limit", [1e4] * 6)
    for key, value in {**NONE, **part}.items():
        sc.set(f"mismatch.{key}", value)
    if not tare:
        sc.set("estimator.start_tare", 0.0)
    res = run(sc)
    t = res.column("time_s")
    push = res.summary["pushes"][0]
    free = (t > 5.0) & ((t < push["start_s"]) | (t > push["end_s"] + 4.0))
    dz = np.abs(res.column("true_z_m") - res.column("ref_z_m"))[free]
    return (
        100.0 * (push["x_deviation_m"] / push["x_expected_m"] - 1.0),
        100.0 * (push["z_deviation_m"] / push["z_expected_m"] - 1.0),
        float(dz.max() * 1e3),
    )


def main() -> None:
    """Print the table."""
    print("| machine differs by | start tare | push x / z vs 2nd order | free z mm |")
    print("|---|---|---|---|")
    for label, part in PARTS:
        for tare in (True, False):
            x, z, free = measure(part, tare)
            how = "0.3 s" if tare else "none"
            print(f"| {label} | {how} | {x:+.1f} % / {z:+.1f} % | {free:.1f} |")


if __name__ == "__main__":
    main()
