"""The compliance controller on a MuJoCo plant with drives of its own, against the core's plant.

Run: python benches/bench_mujoco_loop.py [--seed 1] [--cases A,B,...] [--no-core] [--tare]
(markdown table; about 3 minutes on a 2-core VM).

The controller is the shipped ``paper-1khz`` scenario's ``controller``, ``impedance``,
``estimator`` and ``supervisor`` sections, with what docs/estimation.md prescribes for a
machine with an unknown payload and more friction than its file (as ``paper-mismatch``
ships): ``estimator.start_tare = 0.3`` and ``estimator.adaptation.warmup = 5`` (the warm-up
holds the sine's first reversal, at 2 s, so every leg moves both ways in it). Nothing else
is changed; ``controller.period = 0.005`` for the 200 Hz rows.

The plant (``stewart.validation.mujoco_loop``): MuJoCo at 8 kHz, the drives' P + PI servo at
8 kHz with a 20 A limit, the command taken at the next sample, and the machine differing
from the file: friction x1.2 (MuJoCo's ``frictionloss`` and ``damping``), 10 kg on the
platform at its centre of mass, K_t -2 %. The reference is the paper's z sine (1.6 + 0.2 sin
(0.25 pi t) m) or home; +50 N along x at the platform origin from 12 to 14 s; 20 s.

The core's rows: the same scenario through ``stewart.simulate.run`` (its own simulated
machine, the same ``[mismatch]``: ``friction_scale = 1.2``, ``payload_mass = 10``,
``torque_constant_scale = 0.98``; the same push).

Figures (``mujoco_loop.measure``): x at the push's end against the admittance's second-order
response at 2 s (F/K = 100 mm); the largest deviation from the reference outside contact from
the warm-up's end (5.3 s) on, leaving out the push and the 4 s after it; the estimate's error
against the applied force over the push's second half; its bias and largest magnitude
outside contact; the share of those samples flagged as contact; the supervisor's stops.
With ``--tare``, a second table: what the 0.3 s start tare leaves of a payload on the core's
own plant at 1 kHz and 200 Hz.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

import stewart
from stewart.controller import load_controller
from stewart.scenario import Scenario, load_scenario
from stewart.simulate import run as simulate
from stewart.validation import mujoco_loop as ml

PUSH = ml.Push(12.0, 14.0, (50.0, 0.0, 0.0))
DURATION = 20.0
WARMUP = 5.0
TARE = 0.3
MACHINE = ml.MachineDifference()  # friction x1.2, 10 kg, K_t -2 %

#: name: (description, period, reference, tare and warm-up, compliance, drive, machine)
CASES: dict[str, tuple[str, float, str, bool, bool, ml.DriveTuning, ml.MachineDifference]] = {
    "A": ("1 kHz, sine", 0.001, "sine", True, True, ml.DriveTuning(), MACHINE),
    "B": ("1 kHz, held", 0.001, "hold", True, True, ml.DriveTuning(), MACHINE),
    "C": ("200 Hz, sine", 0.005, "sine", True, True, ml.DriveTuning(), MACHINE),
    "D": ("200 Hz, held", 0.005, "hold", True, True, ml.DriveTuning(), MACHINE),
    "E": (
        "1 kHz, sine, command at once (no bus delay)",
        0.001,
        "sine",
        True,
        True,
        ml.DriveTuning(command_delay=0),
        MACHINE,
    ),
    "F": (
        "1 kHz, sine, smooth Coulomb (tanh) instead of frictionloss",
        0.001,
        "sine",
        True,
        True,
        ml.DriveTuning(),
        ml.MachineDifference(coulomb_law="tanh"),
    ),
    "G": (
        "1 kHz, sine, the sections as shipped (no tare, no warm-up)",
        0.001,
        "sine",
        False,
        True,
        ml.DriveTuning(),
        MACHINE,
    ),
    "H": ("1 kHz, held, compliance off", 0.001, "hold", True, False, ml.DriveTuning(), MACHINE),
    "I": (
        "1 kHz, held, the sections as shipped (no tare, no warm-up)",
        0.001,
        "hold",
        False,
        True,
        ml.DriveTuning(),
        MACHINE,
    ),
    "J": (
        "1 kHz, sine, the machine as the file (no difference)",
        0.001,
        "sine",
        True,
        True,
        ml.DriveTuning(),
        ml.SAME_MACHINE,
    ),
    "K": ("1 kHz, sine, momentum observer", 0.001, "sine", True, True, ml.DriveTuning(), MACHINE),
    "L": ("1 kHz, sine, Kalman method", 0.001, "sine", True, True, ml.DriveTuning(), MACHINE),
}
#: Cases with another estimator method than the scenario's (the paper's).
METHODS = {"K": "momentum", "L": "kalman"}
#: The core's own simulation of cases A-D.
CORE_CASES = ("A", "B", "C", "D")


def scenario(period: float, tare: bool, compliance: bool, method: str | None = None) -> Scenario:
    """Return the shipped ``paper-1khz`` scenario with this bench's changes (a fresh copy)."""
    sc = load_scenario("paper-1khz").copy()
    sc.set("controller.period", period)
    sc.set("controller.compliance", compliance)
    if method is not None:
        sc.set("estimator.method", method)
    if tare:
        sc.set("estimator.start_tare", TARE)
        sc.set("estimator.adaptation", {"warmup": WARMUP})
    return sc


def _impedance(sc: Scenario, axis: int) -> tuple[float, float, float]:
    return (
        float(sc.get("impedance.mass")[axis]),
        float(sc.get("impedance.damping")[axis]),
        float(sc.get("impedance.stiffness")[axis]),
    )


def run_mujoco(name: str, seed: int) -> dict[str, Any]:
    """Case ``name`` on the MuJoCo plant; the figures of :func:`mujoco_loop.measure`."""
    _, period, ref, tare, compliance, drive, machine = CASES[name]
    platform = stewart.load_platform("reference")
    sc = scenario(period, tare, compliance, METHODS.get(name))
    controller = load_controller(sc, platform)
    plant = ml.MujocoPlant(platform, drive, machine, seed=seed)
    reference = (
        ml.sine_z_reference(platform, 1.6, 0.2, 0.125)
        if ref == "sine"
        else ml.hold_reference(platform)
    )
    t0 = time.perf_counter()
    run = ml.run_closed_loop(platform, controller, DURATION, reference, [PUSH], plant=plant)
    wall = time.perf_counter() - t0
    out = ml.measure(run, PUSH, *_impedance(sc, 0), after=(WARMUP + TARE) if tare else 1.0)
    out["wall_s"] = wall
    return out


def run_core(name: str, seed: int) -> dict[str, Any]:
    """Case ``name`` on the core's simulated machine, measured alike."""
    _, period, ref, tare, compliance, _, machine = CASES[name]
    sc = scenario(period, tare, compliance, METHODS.get(name))
    sc.set(
        "mismatch",
        {
            "friction_scale": machine.friction_scale,
            "payload_mass": machine.payload_mass,
            "torque_constant_scale": machine.torque_constant_scale,
        },
    )
    sc.set("wrench", [{"start": PUSH.start, "end": PUSH.end, "value": [*PUSH.force, 0, 0, 0]}])
    sc.set("duration", DURATION)
    sc.set("plant.seed", seed)
    if ref == "hold":
        sc.set("reference", {"z": {"kind": "constant", "value": 1.6}})
    t0 = time.perf_counter()
    res = simulate(sc)
    wall = time.perf_counter() - t0
    col = res.column
    t = col("time_s")
    state = col("supervisor_state")
    names = ("running", "running", "running", "stopping", "stopped", "fault")
    run = ml.ClosedLoopRun(
        time=t,
        position=np.column_stack([col(f"true_{a}_m") for a in "xyz"]),
        reference=np.column_stack([col(f"ref_{a}_m") for a in "xyz"]),
        tilt=np.zeros(t.size),
        applied=np.column_stack([col(f"applied_{a}_n") for a in ("fx", "fy", "fz")]),
        wrench_est=np.column_stack(
            [col(f"est_{a}") for a in ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")]
        ),
        contact=col("contact") > 0.5,
        warming_up=np.zeros(t.size, dtype=bool),
        state=[names[int(s)] for s in state],
        currents=np.zeros((t.size, 6)),
        leg_lengths=np.zeros((t.size, 6)),
        leg_rates=np.zeros((t.size, 6)),
        leg_commands=np.zeros((t.size, 6)),
        limited=np.zeros(t.size, dtype=bool),
        events=[(e["time_s"], e["cause"], e["state"]) for e in res.summary["supervisor_events"]],
        period=period,
    )
    # The log's applied force is at the sample; the figures use the same windows.
    out = ml.measure(run, PUSH, *_impedance(sc, 0), after=(WARMUP + TARE) if tare else 1.0)
    out["wall_s"] = wall
    return out


def tare_residuals() -> None:
    """Print what the start tare leaves of an unknown payload on the core's own plant.

    Held at home, no push, the paper method (``paper-1khz``'s) and the momentum observer;
    the mean fz estimate from 0.5 s after the tare to 5 s, per payload, rate and tare length.
    """
    print("\n| rate | start_tare s | method | fz left, N: payload 0 / 10 / 30 kg |")
    print("|---|---|---|---|")
    for period in (0.001, 0.005):
        for tare in (0.3, 1.0):
            for method in ("paper", "momentum"):
                left = []
                for payload in (0.0, 10.0, 30.0):
                    sc = scenario(period, True, True)
                    sc.set("estimator.start_tare", tare)
                    sc.set("estimator.method", method)
                    sc.set("mismatch", {"payload_mass": payload})
                    sc.set("reference", {"z": {"kind": "constant", "value": 1.6}})
                    sc.set("wrench", [])
                    sc.set("duration", 5.0)
                    col = simulate(sc).column
                    t = col("time_s")
                    sel = t > tare + 0.5
                    left.append(float(col("est_fz_n")[sel].mean()))
                rate = f"{1.0 / period:.0f} Hz"
                print(
                    f"| {rate} | {tare} | {method} | "
                    + " / ".join(f"{v:+.1f}" for v in left)
                    + " |"
                )


def _row(label: str, m: dict[str, Any]) -> str:
    mm = 1e3
    stops = [f"{c} at {t:.2f} s" for t, c, s in m["events"] if s in ("stopping", "fault")]
    free = m["free_max_m"]
    err = m["estimate_error_mean_n"][0], m["estimate_error_rms_n"][0]
    bias, peak = m["bias_mean_n"], m["bias_max_n"]
    if m["stop_time_s"] is not None and m["stop_time_s"] < PUSH.end + 4.0:
        return f"| {label} | stopped | | | | | | | {', '.join(stops)} |"
    return (
        f"| {label} | {m['push_deviation_m'] * mm:.1f} "
        f"({100.0 * (m['push_deviation_m'] / m['second_order_m'] - 1.0):+.1f} %) "
        f"| {m['returned_m'] * mm:+.2f} "
        f"| {free[0] * mm:.2f} / {free[1] * mm:.2f} / {free[2] * mm:.2f} "
        f"| {err[0]:+.2f} / {err[1]:.2f} "
        f"| {bias[0]:+.2f} / {bias[2]:+.2f} | {peak[0]:.1f} / {peak[2]:.1f} "
        f"| {100.0 * m['false_contact_fraction']:.1f} % | {', '.join(stops) or 'none'} |"
    )


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1, help="current noise seed")
    parser.add_argument("--cases", default=",".join(CASES), help="e.g. A,B,C")
    parser.add_argument("--no-core", action="store_true", help="skip the core's rows")
    parser.add_argument(
        "--tare", action="store_true", help="also the start tare's residual on the core's plant"
    )
    args = parser.parse_args()
    names = [c.strip() for c in args.cases.split(",") if c.strip()]
    expected = stewart.admittance_step_response(20.0, 300.0, 500.0, 50.0, 2.0)
    print(
        f"Push +50 N along x, 12-14 s; second-order response at 2 s {expected * 1e3:.1f} mm, "
        f"F/K {50.0 / 500.0 * 1e3:.1f} mm.\n"
    )
    print(
        "| case | x at push end mm (vs 2nd order) | x 4 s after mm "
        "| free max dev x / y / z mm | est fx err mean / rms N (push, 2nd half) "
        "| est bias fx / fz N (free) | est max fx / fz N (free) | false contact | stops |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    walls = []
    for name in names:
        m = run_mujoco(name, args.seed)
        walls.append(m["wall_s"])
        print(_row(f"{name}: MuJoCo, {CASES[name][0]}", m), flush=True)
    if not args.no_core:
        for name in names:
            if name in CORE_CASES:
                m = run_core(name, args.seed)
                print(_row(f"{name}: core's plant, {CASES[name][0]}", m), flush=True)
    print(f"\nMuJoCo runs: {np.mean(walls):.1f} s of wall time each for {DURATION:.0f} s.")
    if args.tare:
        tare_residuals()


if __name__ == "__main__":
    main()
