"""Side-by-side measurement of the wrench estimators on simulated recordings.

The machine differs from the controller's model as issue 4 prescribes: payload +20 %, friction
x1.5, current offsets 0.05 A, torque constant -3 %. The platform runs in position mode (no
compliance) so that every estimator sees the same recording; each estimator then runs offline.
Cases: 50 Hz, 1 kHz and 4 kHz; static and moving (the paper's z trajectory); step, ramp and
sine wrenches up to 150 N and 30 N m; momentum at K = 100 rad/s, Kalman at q = 3e3 N^2/s.
Metrics over the contact phase: RMS error and bias of the
force (N) and moment (N m) vectors' components, 10-90 % rise time of the step (fx), the fraction
of false contact outside contact (10 N on, 5 N off, raised to 3 sigma of the estimate as in
the loop), and the cost per sample.

"Before and after calibration": the controller's nominal model, the model calibrated by
``identify`` from the shipped excitation scenario (``scenarios/identify.toml``, seed 3) run on the
same mismatched machine, and the nominal model with the online adaptation (``adapt=True``, no
separate calibration). The table uses seed 100; the tests use other seeds.

Run: python benches/bench_estimators.py [--write docs/estimation.md]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import stewart
from stewart.recording import estimate, identify
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run

MISMATCH = {
    "payload_mass": 24.0,
    "friction_scale": 1.5,
    "torque_constant_scale": 0.97,
    "current_offset": [0.05, -0.05, 0.05, -0.05, 0.05, -0.05],
}
PROFILES = {
    "step": [{"start": 2.0, "end": 4.5, "value": [100.0, 0.0, -50.0, 0.0, 0.0, 30.0]}],
    "ramp": [{"start": 2.0, "end": 5.0, "value": [150.0, 0.0, 0.0, 0.0, 20.0, 0.0], "ramp": 1.5}],
    "sine": [
        {"start": 2.0 + 0.05 * k, "end": 2.05 + 0.05 * k, "value": [v, 0.0, 0.0, 0.0, 0.0, v / 5]}
        for k, v in enumerate(150.0 * np.sin(2 * np.pi * 1.0 * 0.05 * np.arange(60)))
    ],
}
RATES = {"50 Hz": (0.02, 1e-4), "1 kHz": (0.001, 1e-4), "4 kHz": (0.00025, 2.5e-5)}
METHODS = {
    "paper": {"method": "paper"},
    "momentum": {"method": "momentum", "bandwidth": 100.0},
    "kalman": {"method": "kalman", "force_noise": 3e3},
}


def simulate(rate: str, motion: str, profile: str, seed: int):
    """Simulate one case; returns the recording, the applied wrench and the platform."""
    period, step = RATES[rate]
    sc = load_scenario("paper-1khz")
    sc.set("controller.compliance", False).set("controller.period", period)
    sc.set("plant.step", step).set("plant.seed", seed).set("duration", 6.0)
    sc.set("mismatch", dict(MISMATCH)).set("wrench", PROFILES[profile])
    # The uncalibrated model would read the payload as contact and stop: not what is measured.
    sc.set("supervisor.contact_force_limit", 1e4)
    if motion == "static":
        sc.set("reference.z", {"kind": "constant", "value": 1.6})
    res = run(sc)
    applied = np.column_stack(
        [res.column(f"applied_{c}") for c in ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")]
    )
    return recording_from_result(res), applied, sc.platform()


def metrics(rec, applied, est, seconds: float) -> dict[str, float]:
    """Metrics of one estimate against the applied wrench."""
    t = rec.time
    contact = np.linalg.norm(applied[:, :3], axis=1) > 1e-9
    ok = est.valid
    err = est.wrench - applied
    c = contact & ok
    out = {
        "rms_force": float(np.sqrt(np.mean(np.sum(err[c, :3] ** 2, axis=1) / 3))),
        "bias_force": float(np.abs(err[c, :3].mean(axis=0)).max()),
        "rms_moment": float(np.sqrt(np.mean(np.sum(err[c, 3:] ** 2, axis=1) / 3))),
        "bias_moment": float(np.abs(err[c, 3:].mean(axis=0)).max()),
        "false_contact": float(est.contact[~contact & ok & (t > 1.0)].mean()),
        "us_per_sample": seconds / t.size * 1e6,
        "rise_ms": float("nan"),
    }
    k0 = int(np.searchsorted(t, 2.0))
    fx = est.wrench[k0 : k0 + int(0.5 / (t[1] - t[0])), 0]
    if fx.size and fx.max() > 90.0:
        out["rise_ms"] = float((t[k0 + np.argmax(fx > 90.0)] - t[k0 + np.argmax(fx > 10.0)]) * 1e3)
    return out


def calibrate() -> stewart.Platform:
    """Identify the machine from the shipped excitation scenario (seed 3)."""
    sc = load_scenario("identify")
    rec = recording_from_result(run(sc))
    return stewart.Platform.from_toml(str(identify(sc.platform(), rec)["platform_toml"]))


def main() -> None:
    """Run every case and print (or write) the table."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--write", type=Path, default=None)
    args = parser.parse_args()
    calibrated = calibrate()
    rows = []
    for rate in RATES:
        for motion in ("static", "moving"):
            for profile in PROFILES:
                rec, applied, platform = simulate(rate, motion, profile, seed=100)
                for name, kw in METHODS.items():
                    for model_name, model, adapt in (
                        ("nominal", platform, False),
                        ("calibrated", calibrated, False),
                        ("adapted online", platform, True),
                    ):
                        t0 = time.perf_counter()
                        est = estimate(model, rec, adapt=adapt, **kw)
                        m = metrics(rec, applied, est, time.perf_counter() - t0)
                        rows.append((rate, motion, profile, name, model_name, m))
    head = (
        "| rate | motion | wrench | method | model | rms F [N] | bias F [N] | rms M [N m] "
        "| bias M [N m] | rise [ms] | false contact | cost [us/sample] |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for rate, motion, profile, name, tare, m in rows:
        lines.append(
            f"| {rate} | {motion} | {profile} | {name} | {tare} | {m['rms_force']:.1f} "
            f"| {m['bias_force']:.1f} | {m['rms_moment']:.2f} | {m['bias_moment']:.2f} "
            f"| {m['rise_ms']:.0f} | {m['false_contact']:.0%} | {m['us_per_sample']:.1f} |"
        )
    table = "\n".join(lines)
    print(table)
    if args.write:
        text = args.write.read_text()
        start = text.index("<!-- table -->") + len("<!-- table -->")
        end = text.index("<!-- /table -->")
        args.write.write_text(text[:start] + "\n" + table + "\n" + text[end:])


if __name__ == "__main__":
    main()
