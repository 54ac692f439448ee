"""What free motion can tell apart, from the least-squares information of a motion.

The parameters issue 11 asks the online adaptation for (docs/estimation.md, "A harder machine").

Run: python benches/bench_identifiability.py [--duration 12] [--motion z|xz ...]

Each parameter's signature (the leg forces it adds to the estimate, N) along the motion is the
core's: leg Jacobians, leg rates and accelerations, inverse dynamics, wrench to leg forces and
the reflected inertia of the reference platform (``presets/reference.toml``). Only the
statistics are numpy's: the standard deviation the motion gives each parameter, or a
prediction, from the current noise alone (the platform's 0.03 A per sample at 1 kHz through
its force per ampere, independent samples), i.e. the best a fit over that motion can do.
Model error, the estimate's lag and a prior only add to it. Motions, from 0.3 s (after a tare
over 0.15-0.3 s) for ``--duration`` seconds: ``z``, the paper's reference
(``z = 1.6 + 0.2 sin(0.25 pi t)`` m); ``xz``, the same with ``x = 0.1 sin(2 pi 0.07 t)`` m.

Printed per motion:
- the common torque-constant factor's standard deviation with friction (per leg) and current
  offsets (per leg) fitted too, then with the payload's mass too (its gravity and inertia);
- for the static load behind a tare (per-leg offsets against a platform-fixed wrench, the
  ``adaptation.static_split`` model): the standard deviation of its prediction at a pushed pose
  (x 0.2 m, z 1.3 m), with the payload as a constant wrench, then with an unknown mass's
  inertia, then with the torque constant's share of the model's inertial forces as unknowns;
  and what a wrench tare is off by there with 0.05 A on every leg.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from stewart._core import Platform

ROOT = Path(__file__).resolve().parents[1]
VS = 1e-3  # m/s, the reference platform's friction smoothing velocity


def trajectory(motion: str, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (n, 3), twist (n, 6) and twist rate (n, 6) of a motion without rotation."""
    n = t.size
    pos, tw, tr = np.zeros((n, 3)), np.zeros((n, 6)), np.zeros((n, 6))
    w = 0.25 * np.pi
    pos[:, 2] = 1.6 + 0.2 * np.sin(w * t)
    tw[:, 2] = 0.2 * w * np.cos(w * t)
    tr[:, 2] = -0.2 * w * w * np.sin(w * t)
    if motion == "xz":
        w2 = 2 * np.pi * 0.07
        pos[:, 0] = 0.1 * np.sin(w2 * t)
        tw[:, 0] = 0.1 * w2 * np.cos(w2 * t)
        tr[:, 0] = -0.1 * w2 * w2 * np.sin(w2 * t)
    return pos, tw, tr


def std(columns: np.ndarray, sigma: float) -> np.ndarray:
    """Return the standard deviations of a least-squares fit of ``columns`` (m, k) at ``sigma``."""
    scale = np.linalg.norm(columns, axis=0)
    a = columns / scale
    return np.sqrt(np.diag(np.linalg.pinv(a.T @ a, rcond=1e-15))) * sigma / scale


def analyse(p: Platform, motion: str, duration: float) -> None:
    """Print one motion's figures."""
    t = np.arange(0.3, 0.3 + duration, 1e-3)
    n = t.size
    pos, tw, tr = trajectory(motion, t)
    rot = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    jac = p.jacobian(pos, rot)
    jt = np.transpose(jac, (0, 2, 1))
    ld = p.leg_rates(pos, rot, tw)
    ldd = p.leg_accelerations(pos, rot, tw, tr)
    force = p.inverse_dynamics(pos, rot, tw, tr)
    still = p.inverse_dynamics(pos, rot, tw, np.zeros_like(tr))
    mr = p.reflected_inertia
    sigma = 0.03 * p.force_per_amp

    def per_leg(signal: np.ndarray) -> list[np.ndarray]:
        cols = []
        for i in range(6):
            c = np.zeros((n, 6))
            c[:, i] = signal[:, i] if signal.ndim == 2 else signal
            cols.append(c)
        return cols

    def leg_forces(wrench: np.ndarray) -> np.ndarray:
        return p.wrench_to_leg_forces(pos, rot, wrench)

    friction = per_leg(np.tanh(ld / VS)) + per_leg(ld)
    offsets = per_leg(np.ones(n))
    kt = sum(per_leg(force + mr * ldd))  # the common factor: every leg's model force
    load = np.zeros((n, 6))
    load[:, :3] = np.array([0.0, 0.0, -9.81]) - tr[:, :3]
    mass = leg_forces(load)  # a kg on the platform's origin: gravity less inertia
    flat = lambda cols: np.stack([c.reshape(-1) for c in cols], axis=1)  # noqa: E731
    s1 = std(flat(friction + offsets + [kt]), sigma)[-1]
    s2 = std(flat(friction + offsets + [mass, kt]), sigma)[-1]
    print(f"| {motion} | torque-constant factor, with friction and offsets | {100 * s1:.2f} % |")
    print(f"| {motion} | torque-constant factor, and the payload's mass | {100 * s2:.2f} % |")

    # The static split: after a tare at J0, the wrench residual is -(J - J0)^T a (+ the rest).
    tt = np.arange(0.15, 0.3, 1e-3)
    p0, _, _ = trajectory(motion, tt)
    j0 = p.jacobian(p0, np.broadcast_to(np.eye(3), (tt.size, 3, 3)).copy()).mean(axis=0)
    d = np.transpose(jac - j0, (0, 2, 1))
    to_wrench = lambda cols: np.stack(  # noqa: E731
        [np.einsum("nij,nj->ni", jt, c) for c in cols], axis=2
    )
    acc = np.zeros((n, 6))
    acc[:, :3] = -tr[:, :3]
    inertia = to_wrench([leg_forces(acc)])
    kt_inertia = to_wrench([force - still + mr * ldd])
    whiten = np.linalg.inv(jt)  # back to leg space, where the noise is per leg
    jp = p.jacobian(np.array([0.2, 0.0, 1.3]), np.eye(3))
    e = np.full(6, 0.05 * p.force_per_amp)
    tare_error = (jp - j0).T @ e
    print(
        f"| {motion} | a wrench tare's error at x 0.2 z 1.3 m, 0.05 A per leg "
        f"| fx {tare_error[0]:+.1f} N, fz {tare_error[2]:+.1f} N |"
    )
    for label, extra in (
        ("payload a constant wrench", []),
        ("+ an unknown mass's inertia", [inertia]),
        ("+ the torque constant's inertial share", [inertia, kt_inertia]),
    ):
        a = np.concatenate([d, to_wrench(friction)] + extra, axis=2)
        aw = np.einsum("nij,njk->nik", whiten, a).reshape(n * 6, -1)
        cov = np.linalg.pinv(aw.T @ aw) * sigma**2
        g = np.concatenate([(jp - j0).T, np.zeros((6, a.shape[2] - 6))], axis=1)
        sd = np.sqrt(np.diag(g @ cov @ g.T))
        print(
            f"| {motion} | split's prediction there, {label} | fx {sd[0]:.1f} N, fz {sd[2]:.1f} N |"
        )


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=11.7, help="s of motion after the tare")
    parser.add_argument("--motion", action="append", choices=("z", "xz"))
    args = parser.parse_args()
    p = Platform.from_toml((ROOT / "presets" / "reference.toml").read_text())
    print("| motion | one standard deviation of | from the current noise alone |")
    print("|---|---|---|")
    for motion in args.motion or ["z", "xz"]:
        analyse(p, motion, args.duration)


if __name__ == "__main__":
    main()
