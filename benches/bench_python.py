"""Time the batched Python API on 10,000 poses (release build installed with pip).

Run: python benches/bench_python.py. Prints the median of 20 runs per call, per row.
"""

from __future__ import annotations

import time

import numpy as np

import stewart


def median_time(fn, repeats: int = 20) -> float:
    """Median wall time of ``fn()`` in seconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    """Run the timings and print a Markdown table."""
    p = stewart.load_platform("reference")
    n = 10_000
    t = np.linspace(0.0, 10.0, n)
    pos = np.column_stack([0.1 * np.sin(t), 0.1 * np.cos(t), 1.6 + 0.2 * np.sin(0.8 * t)])
    rot = stewart.euler_zxz_to_rotation(np.column_stack([0.3 * t, 0.1 + 0 * t, -0.3 * t]))
    twist = np.tile([0.1, -0.05, 0.2, 0.05, -0.1, 0.08], (n, 1))
    rate = np.tile([0.5, 0.2, -0.4, 0.3, 0.1, -0.2], (n, 1))
    lengths = p.inverse_kinematics(pos, rot)["lengths"]
    calls = {
        "inverse_kinematics": lambda: p.inverse_kinematics(pos, rot),
        "jacobian": lambda: p.jacobian(pos, rot),
        "forward_kinematics (streaming warm start)": lambda: p.forward_kinematics(lengths),
        "inverse_dynamics": lambda: p.inverse_dynamics(pos, rot, twist, rate),
    }
    print(f"| call ({n} rows) | total, ms | per row, us |")
    print("|---|---|---|")
    for name, fn in calls.items():
        s = median_time(fn)
        print(f"| {name} | {s * 1e3:.2f} | {s / n * 1e6:.3f} |")


if __name__ == "__main__":
    main()
