"""The project's plant against MuJoCo, side by side in one run.

Run: python benches/bench_mujoco.py [--duration 15] [--dt 1e-4]   (a few minutes)

1. The mechanism step: both engines run the paper scenario on the reference platform with the
   same servoed legs, integrator family and step (stewart.validation.side_by_side explains the
   set-up): step times, their ratio, how far apart the two trajectories get.
2. The whole scenario (issue 15): the shipped ``paper-1khz`` scenario (15 s: plant, drives,
   sensors and the supervised controller at 1 kHz) with ``plant.integrator = "fast"`` and
   ``"fine"``, against MuJoCo stepping the same platform (the servoed mechanism alone, no drives
   or controller: a lower bound of a MuJoCo plant's cost) for the same 15 s with RK4 and with
   implicitfast, each at its stable step: the longest of 0.1, 0.2, 0.5, 1, 2, 5, 10 ms at which the
   servoed platform stays on the reference (within 1 cm) with its joints closed (within 1 mm).
   Real-time factors are simulated seconds per wall second on one core.
"""

from __future__ import annotations

import argparse
import os
import platform as host
import time
from datetime import datetime, timezone

import mujoco
import numpy as np

import stewart
from stewart.scenario import load_scenario
from stewart.simulate import run
from stewart.validation import side_by_side
from stewart.validation.mujoco_model import MujocoPlatform
from stewart.validation.side_by_side import compare, paper_inputs

STEPS_S = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
KP, KD = 2e4, 1e3


def servo_run(platform: stewart.Platform, integrator: str, dt: float, duration: float) -> dict:
    """Step MuJoCo through the paper scenario with the leg servo; return the errors and model.

    ``side_by_side.run_mujoco`` with its model built for ``integrator`` (it builds RK4's).
    """
    inputs = paper_inputs(platform, dt, duration)
    rk4 = side_by_side._mujoco

    def build(p: stewart.Platform, step: float) -> MujocoPlatform:
        return MujocoPlatform.build(
            p,
            timestep=step,
            integrator=integrator,
            armature=p.reflected_inertia,
            constraint_solref=(2.0 * step, 1.0),
            constraint_solimp=(0.9999, 0.9999, 0.001, 0.5, 2.0),
        )

    side_by_side._mujoco = build
    try:
        r = side_by_side.run_mujoco(platform, inputs, KP, KD)
    finally:
        side_by_side._mujoco = rk4
    z_ref = 1.6 + 0.2 * np.sin(2.0 * np.pi * 0.125 * inputs.time)
    z = r["positions"][:-1, 2]
    tracking = float(np.abs(z - z_ref).max()) if np.all(np.isfinite(z)) else np.inf
    gap = r["max_gap_m"] if np.isfinite(r["max_gap_m"]) else np.inf
    stable = bool(tracking < 1e-2 and gap < 1e-3)
    return {"stable": stable, "tracking_m": tracking, "gap_m": gap, "model": r["model"]}


def stable_step(platform: stewart.Platform, integrator: str, duration: float) -> tuple:
    """Return the longest of STEPS_S at which the servoed platform stays stable, and its run."""
    best = None
    for dt in STEPS_S:
        r = servo_run(platform, integrator, dt, duration)
        print(
            f"  {integrator} {dt:g} s: tracking {r['tracking_m']:.2e} m, gap {r['gap_m']:.2e} m"
            f" -> {'stable' if r['stable'] else 'not stable'}",
            flush=True,
        )
        if not r["stable"]:
            break
        best = (dt, r)
    if best is None:
        raise RuntimeError(f"MuJoCo {integrator} is not stable at {STEPS_S[0]} s")
    return best


def mujoco_wall(mj: MujocoPlatform, dt: float, duration: float, repeats: int = 3) -> float:
    """Wall seconds for ``duration`` simulated seconds of ``mj_step`` in C (controls held)."""
    steps = int(round(duration / dt))
    chunk = min(steps, 20_000)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        mujoco.mj_step(mj.model, mj.data, nstep=chunk)
        best = min(best, time.perf_counter() - t0)
    return float(best / chunk * steps)


def scenario_wall(integrator: str, repeats: int = 3) -> tuple[float, float]:
    """Best wall seconds of the paper-1khz scenario with ``integrator``, and its duration."""
    sc = load_scenario("paper-1khz").set("plant.integrator", integrator)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(sc)
        best = min(best, time.perf_counter() - t0)
    return float(best), float(sc.get("duration"))


def main() -> None:
    """Run both comparisons and print markdown tables."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--dt", type=float, default=1e-4)
    args = parser.parse_args()
    platform = stewart.load_platform("reference")
    now = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    cores = os.cpu_count()
    load = os.getloadavg()[0]
    print(f"{now}, {host.machine()}, {cores} cores, load {load:.1f}, MuJoCo {mujoco.__version__}")

    r = compare(platform, dt=args.dt, duration=args.duration)
    print(f"\nThe mechanism step: {r['steps']} steps of {r['dt_s']:g} s")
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

    print("\nMuJoCo's stable steps (servoed platform, paper scenario):")
    rows = []
    for integrator in ("RK4", "implicitfast"):
        dt, res = stable_step(platform, integrator, args.duration)
        rows.append((f"MuJoCo {integrator}, {dt * 1e3:g} ms (mechanism only)", dt, res["model"]))
    # One run: every figure below from this stretch, back to back.
    walls = []
    for integrator in ("fast", "fine"):
        wall, dur = scenario_wall(integrator)
        walls.append((f'core, paper-1khz, plant.integrator = "{integrator}"', wall))
    # MuJoCo for as long as the scenario simulates.
    for label, dt, mj in rows:
        walls.append((label, mujoco_wall(mj, dt, dur)))
    fast = walls[0][1]
    load = os.getloadavg()[0]
    print(f"\nThe whole scenario, {dur:g} s simulated, best of 3 (load {load:.1f})")
    print("| run | wall s | real-time factor per core | wall / core fast |")
    print("|---|---|---|---|")
    for label, wall in walls:
        print(f"| {label} | {wall:.3f} | {dur / wall:.0f} | {wall / fast:.2f} |")


if __name__ == "__main__":
    main()
