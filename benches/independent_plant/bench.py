"""The controller on a plant it was not made with: `plant.py` (MuJoCo, its own drives).

Run: python benches/independent_plant/bench.py [--rates 1000,200,50] [--method paper]
[--seed 5] [--warmup S] [--late S] [--no-stribeck] [--files nominal,held,auto]
[--adaptation "KEY = V"] [--estimator "KEY = V"] (markdown table; about 4 minutes on a 2-core VM)

Free motion first: 24 s in position mode on the plant (x, y, z sines of 80, 80 and 150 mm,
tilts of 0.04 rad), and ``identify`` from the nominal reference file, holding the breakaway
and fitting it (``stribeck="auto"``). Then, with each controller file (nominal, identified
held, identified auto; M = 20, C = 300, K = 500, a 0.5 s start tare) and rate:
- free: a 1 s hold at z = 1.7 - 0.1 m, then the z sine 0.1 m at 0.125 Hz; the largest
  |true - reference| z after 4 s, and the samples flagged as contact; with ``--warmup S``,
  ``adaptation.warmup = S`` and 17 + S s, the largest after S + 3 s (the online adaptation
  learning the machine first); ``--late S``: the same window without a warm-up (17 + S s,
  the largest after S + 3 s); ``--no-stribeck``: ``adaptation.stribeck = false``;
  ``--adaptation``: more of the section's settings (TOML, comma-separated); ``--estimator``:
  more ``[estimator]`` settings (the same form);
- push: held at home, +60 N along x from 3 to 5 s and -50 N along z from 8 to 10 s at the
  platform's origin; the displacement at each push's end (its last 0.1 s against the 0.5 s
  before it) against the second-order response at 2 s (``admittance_step_response``).
Figures in docs/estimation.md, "The seventh hostile review".
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import stewart
from stewart.controller import load_controller
from stewart.recording import Recording, identify

sys.path.insert(0, str(Path(__file__).parent))
from plant import Plant  # noqa: E402

M, C, K = 20.0, 300.0, 500.0
CONFIG = """
[controller]
period = {period!r}
compliance = {compliance}
[impedance]
mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
damping = [300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
stiffness = [500.0, 500.0, 500.0, 500.0, 500.0, 500.0]
[estimator]
method = "{method}"
{estimator}
{supervisor}
"""


def _controller(
    folder: Path,
    platform,
    period: float,
    method: str,
    compliance: bool,
    adaptation: str = "",
    estimator_extra: str = "",
):
    path = folder / "controller.toml"
    estimator = "start_tare = 0.5" if compliance else ""
    if estimator_extra:
        estimator += "\n" + estimator_extra.replace(", ", "\n")
    if adaptation:
        estimator += f"\nadaptation = {{ {adaptation} }}"
    path.write_text(
        CONFIG.format(
            period=period,
            compliance=str(compliance).lower(),
            method=method,
            estimator=estimator,
            supervisor="" if compliance else "[supervisor]\ncontact_force_limit = 1.0e4",
        )
    )
    return load_controller(path, platform)


def _tilt(ax: float, ay: float) -> np.ndarray:
    cx, sx, cy, sy = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return rx @ ry


def _loop(ctl, plant: Plant, period: float, seconds: float, reference, applied=None):
    """Close the loop; return time, true position, reference position, contact flags."""
    lengths, rates, currents = plant.advance(period)
    plant.t = plant.cmd_t = 0.0
    rows = []
    for k in range(int(round(seconds / period))):
        t = k * period
        p, rot, twist = reference(t)
        out = ctl.update(t, lengths, currents, rates, position=p, rotation=rot, twist=twist)
        if out["commanding"]:
            plant.command(
                out["leg_position_cmd"], out["leg_velocity_cmd"], out["leg_acceleration_cmd"]
            )
        rows.append((t, plant.pose()[0], p, bool(out.get("contact", False)), lengths, currents))
        plant.ext_force = np.zeros(3) if applied is None else applied(t)
        lengths, rates, currents = plant.advance(period)
    return rows


def record_free_motion(folder: Path, seed: int) -> Recording:
    """24 s of free motion in position mode at 1 kHz on the plant, as a recording."""
    platform = stewart.load_platform("reference")
    ctl = _controller(folder, platform, 1e-3, "paper", compliance=False)
    sines = [(0.08, 0.31, 0.0), (0.08, 0.23, 1.0), (0.15, 0.17, 0.5)]

    def reference(t: float):
        ramp = min(t / 2.0, 1.0)
        p, twist = np.array([0.0, 0.0, 1.6]), np.zeros(6)
        for k, (a, f, ph) in enumerate(sines):
            w = 2 * np.pi * f
            p[k] += ramp * a * (np.sin(w * t + ph) - np.sin(ph))
            twist[k] = ramp * a * w * np.cos(w * t + ph)
        rot = _tilt(
            ramp * 0.04 * np.sin(2 * np.pi * 0.41 * t),
            ramp * 0.04 * np.sin(2 * np.pi * 0.29 * t + 0.7),
        )
        return p, rot, twist

    rows = _loop(ctl, Plant(seed=seed), 1e-3, 24.0, reference)
    return Recording(
        time=np.array([r[0] for r in rows]),
        leg_lengths=np.array([r[4] for r in rows]),
        currents=np.array([r[5] for r in rows]),
    )


def free_deviation(
    platform,
    rate: float,
    method: str,
    seed: int,
    folder: Path,
    warmup: float = 0.0,
    adaptation: str = "",
    late: float = 0.0,
    estimator: str = "",
):
    """Largest z deviation (mm) on the free sine, and the contact samples.

    After 4 s, or with a warm-up (or ``late``, the larger) after it and 3 s more.
    """
    period = 1.0 / rate
    settings = ", ".join(s for s in (f"warmup = {warmup!r}" if warmup else "", adaptation) if s)
    ctl = _controller(folder, platform, period, method, True, settings, estimator)
    w = 2 * np.pi * 0.125

    def reference(t: float):
        p, twist = np.array([0.0, 0.0, 1.6]), np.zeros(6)
        if t >= 1.0:
            p[2] = 1.7 - 0.1 * np.cos(w * (t - 1.0))
            twist[2] = 0.1 * w * np.sin(w * (t - 1.0))
        return p, np.eye(3), twist

    wait = max(warmup, late)
    rows = _loop(ctl, Plant(seed=seed), period, 17.0 + wait if wait else 14.0, reference)
    t = np.array([r[0] for r in rows])
    dz = np.array([r[1][2] - r[2][2] for r in rows])
    contact = np.array([r[3] for r in rows])
    keep = t >= (wait + 3.0 if wait else 4.0)
    return float(np.abs(dz[keep]).max() * 1e3), int(contact[keep].sum())


def push_errors(
    platform, rate: float, method: str, seed: int, folder: Path, adaptation="", estimator=""
):
    """Push x and z at their ends against the second-order response, percent."""
    period = 1.0 / rate
    ctl = _controller(folder, platform, period, method, True, adaptation, estimator)
    pushes = [(3.0, 5.0, 0, 60.0), (8.0, 10.0, 2, -50.0)]

    def applied(t: float) -> np.ndarray:
        f = np.zeros(3)
        for a, b, axis, value in pushes:
            if a <= t < b:
                f[axis] += value
        return f

    home = np.array([0.0, 0.0, 1.6])
    rows = _loop(
        ctl, Plant(seed=seed), period, 12.0, lambda t: (home, np.eye(3), np.zeros(6)), applied
    )
    t = np.array([r[0] for r in rows])
    true = np.array([r[1] for r in rows])
    out = []
    for a, b, axis, value in pushes:
        moved = (
            true[(t >= b - 0.1) & (t < b), axis].mean()
            - true[(t >= a - 0.5) & (t < a), axis].mean()
        )
        expected = stewart.admittance_step_response(M, C, K, value, b - a)
        out.append(100.0 * (moved / expected - 1.0))
    return out


def main() -> None:
    """Identify on the plant, then the table per controller file and rate."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="1000,200,50")
    ap.add_argument("--method", default="paper")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--warmup", type=float, default=0.0, help="adaptation.warmup, s (free)")
    ap.add_argument("--no-stribeck", action="store_true", help="adaptation.stribeck = false")
    ap.add_argument(
        "--late", type=float, default=0.0, help="free: count from S + 3 s (run 17 + S s)"
    )
    ap.add_argument("--files", default="nominal,held,auto")
    ap.add_argument(
        "--adaptation",
        default="",
        help='more estimator.adaptation settings, TOML, e.g. "first_freeze = 1.0"',
    )
    ap.add_argument(
        "--estimator",
        default="",
        help='more estimator settings, TOML, comma-separated, e.g. "force_noise = 1000.0"',
    )
    args = ap.parse_args()
    adaptation = ", ".join(
        s for s in ("stribeck = false" if args.no_stribeck else "", args.adaptation) if s
    )
    wanted = args.files.split(",")
    rates = [float(r) for r in args.rates.split(",")]
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        nominal = stewart.load_platform("reference")
        rec = record_free_motion(folder, args.seed)
        files = {"nominal": nominal} if "nominal" in wanted else {}
        for key, name, kw in (
            ("held", "identified, breakaway held", {}),
            ("auto", "identified, auto", {"stribeck": "auto"}),
        ):
            if key not in wanted:
                continue
            fit = identify(nominal, rec, **kw)
            cal = fit["calibration"]
            print(
                f"{name}: Coulomb {np.round(cal['coulomb_friction'], 1).tolist()} N, "
                f"K_t factor {np.round(cal['torque_constant_scale'], 3).tolist()}, "
                f"Stribeck {np.round(cal.get('stribeck_friction', [0.0]), 1).tolist()} N "
                f"at {cal.get('stribeck_velocity')} m/s"
            )
            files[name] = stewart.Platform.from_toml(fit["platform_toml"])
        print()
        print("| controller's file | rate | free z, mm | contact samples | push x | push z |")
        print("|---|---|---|---|---|---|")
        for name, platform in files.items():
            for rate in rates:
                dz, contact = free_deviation(
                    platform,
                    rate,
                    args.method,
                    args.seed,
                    folder,
                    args.warmup,
                    adaptation,
                    args.late,
                    args.estimator,
                )
                px, pz = push_errors(
                    platform, rate, args.method, args.seed, folder, adaptation, args.estimator
                )
                print(
                    f"| {name} | {rate:g} Hz | {dz:.1f} | {contact} | {px:+.1f} % | {pz:+.1f} % |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
