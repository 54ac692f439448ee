"""Issue 11's offline target: the online adaptation on a recording of a mismatched machine.

A recording of a machine the model does not match, estimated with the online adaptation and no
separate calibration.

The machine is ``bench_estimators``' (payload +20 %, friction x1.5, current offsets 0.05 A,
torque constant -3 %), in position mode; a 100 N / -50 N / 30 N m step of 2.5 s. The nominal
platform file, ``estimate(..., adapt=True)`` with a tare over 0.15-0.3 s (the recording starts
free) and a warm-up until 0.5 s before the push (the user says the recording is free until
then). Cases: static; moving (the paper's z sine) with the push at 2 s, when the legs have only
moved one way (their Coulomb error cannot be told from a constant before they reverse), and at
8.5 s, after two reversals. Metrics during contact as in ``bench_estimators``: RMS of the force
components' error (onset included), the largest component's bias, the 10-90 % rise of fx.

``--parts``: where the bias comes from. The 1 kHz moving case with the push at 8.5 s, with
each part of the mismatch switched off in the recording (and each alone): the signed bias of
fx, fy, fz (N) against what a torque-constant factor alone would give, ``(1 / s - 1) F``.

``--adaptation JSON``: more of the adaptation's settings for every estimate (e.g.
``'{"freeze_lift": 1.0}'``).

Run: python benches/bench_offline_adaptation.py [--seeds N] [--parts] [--adaptation JSON]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from bench_estimators import METHODS, MISMATCH, RATES

from stewart.recording import estimate
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run

STEP = [100.0, 0.0, -50.0, 0.0, 0.0, 30.0]
CASES = (("static", 2.0), ("moving", 2.0), ("moving", 8.5))


def simulate(rate: str, motion: str, push_s: float, seed: int, mismatch: dict | None = None):
    """Simulate one case: its recording, the applied wrench and the nominal platform."""
    period, step = RATES[rate]
    sc = load_scenario("paper-1khz")
    sc.set("controller.compliance", False).set("controller.period", period)
    sc.set("plant.step", step).set("plant.seed", seed).set("duration", push_s + 4.0)
    sc.set("mismatch", dict(MISMATCH if mismatch is None else mismatch))
    sc.set("wrench", [{"start": push_s, "end": push_s + 2.5, "value": STEP}])
    sc.set("supervisor.contact_force_limit", 1e4)
    if motion == "static":
        sc.set("reference.z", {"kind": "constant", "value": 1.6})
    res = run(sc)
    cols = ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")
    applied = np.column_stack([res.column(f"applied_{c}") for c in cols])
    return recording_from_result(res), applied, sc.platform()


def metrics(time: np.ndarray, applied: np.ndarray, est, push_s: float) -> tuple[float, ...]:
    """RMS error and bias of the force during contact (N), fx's 10-90 % rise (ms)."""
    contact = (np.linalg.norm(applied[:, :3], axis=1) > 1e-9) & est.valid
    err = (est.wrench - applied)[contact, :3]
    rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1) / 3)))
    bias = float(np.abs(err.mean(axis=0)).max())
    k0 = int(np.searchsorted(time, push_s))
    fx = est.wrench[k0 : k0 + int(0.5 / (time[1] - time[0])), 0]
    rise = float("nan")
    if fx.size and fx.max() > 90.0:
        rise = float((time[k0 + np.argmax(fx > 90.0)] - time[k0 + np.argmax(fx > 10.0)]) * 1e3)
    return rms, bias, rise


def adapted(platform, rec, push_s: float, kw: dict):
    """Estimate with the adaptation, a tare at rest and a warm-up until just before the push."""
    return estimate(
        platform, rec, adapt=True, tare_at=0.3, tare_window=0.15, warmup=push_s - 0.5, **kw
    )


NEUTRAL = {
    "payload_mass": 0.0,
    "friction_scale": 1.0,
    "torque_constant_scale": 1.0,
    "current_offset": [0.0] * 6,
}


def parts(seeds: int, methods: dict) -> None:
    """Print the signed force bias with each part of the mismatch off, and each alone."""
    push_s = 8.5
    cases = [("all", dict(MISMATCH))]
    cases += [(f"without {k}", dict(MISMATCH) | {k: NEUTRAL[k]}) for k in MISMATCH]
    cases += [(f"{k} alone", dict(NEUTRAL) | {k: MISMATCH[k]}) for k in MISMATCH]
    print("| mismatch | method | bias fx / fy / fz [N] (seeds) | K_t's share fx / fz [N] ", end="")
    print("| rms F [N] |")
    print("|---|---|---|---|---|")
    for label, mismatch in cases:
        runs = [simulate("1 kHz", "moving", push_s, 100 + s, mismatch) for s in range(seeds)]
        scale = float(mismatch["torque_constant_scale"])
        share = (1.0 / scale - 1.0) * np.array(STEP[:3])
        for name, kw in methods.items():
            biases, rmss = [], []
            for rec, applied, platform in runs:
                est = adapted(platform, rec, push_s, kw)
                c = (np.linalg.norm(applied[:, :3], axis=1) > 1e-9) & est.valid
                err = (est.wrench - applied)[c, :3]
                biases.append(err.mean(axis=0))
                rmss.append(float(np.sqrt(np.mean(np.sum(err**2, axis=1) / 3))))
            cells = " ; ".join(" / ".join(f"{v:+.2f}" for v in b) for b in biases)
            print(
                f"| {label} | {name} | {cells} | {share[0]:+.2f} / {share[2]:+.2f} | "
                f"{min(rmss):.1f}-{max(rmss):.1f} |"
            )


def main() -> None:
    """Print the table: each figure the range over the seeds."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="seeds 100 .. 100 + N - 1")
    parser.add_argument("--parts", action="store_true", help="the bias's parts (above)")
    parser.add_argument("--adaptation", default="", help="more adaptation settings, JSON")
    args = parser.parse_args()
    extra = {"adaptation": json.loads(args.adaptation)} if args.adaptation else {}
    methods = {name: kw | extra for name, kw in METHODS.items()}
    if args.parts:
        parts(args.seeds, methods)
        return
    print("| rate | motion | push at | method | rms F [N] | bias F [N] | rise [ms] |")
    print("|---|---|---|---|---|---|---|")
    for rate in ("50 Hz", "1 kHz"):
        for motion, push_s in CASES:
            runs = [simulate(rate, motion, push_s, 100 + s) for s in range(args.seeds)]
            for name, kw in methods.items():
                m = np.array(
                    [
                        metrics(
                            rec.time,
                            applied,
                            adapted(platform, rec, push_s, kw),
                            push_s,
                        )
                        for rec, applied, platform in runs
                    ]
                )
                cells = " | ".join(
                    f"{np.nanmin(c):.1f}-{np.nanmax(c):.1f}" if np.isfinite(c).any() else "-"
                    for c in m.T
                )
                print(f"| {rate} | {motion} | {push_s:g} s | {name} | {cells} |")


if __name__ == "__main__":
    main()
