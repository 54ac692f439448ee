"""The project's mechanism step against MuJoCo's RK4 ``mj_step``, side by side in one run.

Run: python benches/bench_mujoco.py [--duration 15] [--dt 1e-4]   (about 20 s)

Both engines run the paper scenario on the reference platform with the same servoed legs,
integrator family and step (stewart.validation.side_by_side explains the set-up). Prints the
step times, their ratio, and how far apart the two trajectories get.
"""

from __future__ import annotations

import argparse
import os
import platform as host
from datetime import date

import mujoco

import stewart
from stewart.validation.side_by_side import compare


def main() -> None:
    """Run both and print a markdown table."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--dt", type=float, default=1e-4)
    args = parser.parse_args()
    r = compare(stewart.load_platform("reference"), dt=args.dt, duration=args.duration)
    cores = os.cpu_count()
    print(f"{date.today()}, {host.machine()}, {cores} cores, MuJoCo {mujoco.__version__}")
    print(f"{r['steps']} steps of {r['dt_s']:g} s")
    print("| figure | value |")
    print("|---|---|")
    print(f"| core step (RKMK4, servoed mechanism) | {r['core_step_s'] * 1e6:.2f} us |")
    print(f"| MuJoCo mj_step (RK4, same model) | {r['mujoco_step_s'] * 1e6:.2f} us |")
    print(f"| ratio | {r['ratio']:.1f}x |")
    print(
        f"| largest distance between the two platforms | {r['max_position_difference_m']:.2e} m |"
    )
    print(f"| MuJoCo's largest constraint violation | {r['max_gap_m']:.2e} m |")
    print(
        f"| the core's largest departure from the reference | {r['max_tracking_error_m']:.2e} m |"
    )


if __name__ == "__main__":
    main()
