"""Inverse dynamics cross-checked against MuJoCo, an independent rigid-body engine.

How the comparison is made exact: MuJoCo's equality constraints are soft, so its constrained
forward dynamics would only agree to the constraint softness (~1e-4). The check does not use
MuJoCo's constraint solver. It sets MuJoCo's 30 tree coordinates (free platform, ball + slide
per leg) to the pose, solves their velocities and accelerations from MuJoCo's own site
Jacobians (connect constraints held, no leg spin, the platform's twist and twist rate given),
takes MuJoCo's mass matrix and bias forces, and solves the tree's equation of motion
``M qacc + bias = B f + J_ext^T W + C^T lambda`` for the six drive forces f and the constraint
forces lambda by least squares: rigid constraints, exact to rounding. The core's only input to
MuJoCo is geometry (leg directions and lengths).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_poses

mujoco = pytest.importorskip("mujoco")

from stewart.validation.mujoco_model import MujocoPlatform  # noqa: E402


@pytest.fixture(scope="module")
def mj(platform):
    return MujocoPlatform.build(platform)


def test_positions_close_every_chain(mj, platform):
    rng = np.random.default_rng(11)
    pos, rot = random_poses(rng, 20)
    for p, r in zip(pos, rot, strict=False):
        assert mj.set_positions(p, r) < 1e-12


def test_constraint_bias_matches_finite_differences(mj, platform):
    # The harness's own check: d/dt(C) qvel from MuJoCo's accelerations vs differences of C qvel.
    rng = np.random.default_rng(12)
    pos, rot = random_poses(rng, 1)
    twist = rng.uniform(-0.5, 0.5, 6)
    mj.set_positions(pos[0], rot[0])
    qvel = mj.solve_velocities(twist, rot[0])
    mj.data.qvel[:] = qvel
    mujoco.mj_forward(mj.model, mj.data)
    bias = mj.constraint_bias()
    h = 1e-6
    q0 = mj.data.qpos.copy()
    vals = []
    for s in (h, -h):
        q = q0.copy()
        mujoco.mj_integratePos(mj.model, q, qvel, s)
        mj.data.qpos[:] = q
        mujoco.mj_forward(mj.model, mj.data)
        vals.append(mj.constraint_jacobian() @ qvel)
    fd = (vals[0] - vals[1]) / (2 * h)
    assert np.allclose(fd, bias, atol=1e-6), (fd, bias)


def test_inverse_dynamics_matches_mujoco_on_many_states(mj, platform):
    rng = np.random.default_rng(2022)
    pos, rot = random_poses(rng, 60)
    worst = 0.0
    for k, (p, r) in enumerate(zip(pos, rot, strict=False)):
        twist = rng.uniform(-0.6, 0.6, 6) * (k % 3 != 0)
        rate = rng.uniform(-4.0, 4.0, 6) * (k % 4 != 0)
        wrench = rng.uniform(-150.0, 150.0, 6) * (k % 2)
        f_mj, residual = mj.drive_forces(p, r, twist, rate, wrench)
        f = platform.inverse_dynamics(p, r, twist, rate, wrench)
        assert residual < 1e-10
        rel = float(np.max(np.abs(f - f_mj)) / np.max(np.abs(f_mj)))
        worst = max(worst, rel)
    assert worst < 1e-9, worst


def test_forward_dynamics_matches_mujoco_inverse(mj, platform):
    # Round trip through the other engine: MuJoCo's drive forces for a chosen motion, fed to the
    # core's forward dynamics, give back that motion.
    rng = np.random.default_rng(5)
    pos, rot = random_poses(rng, 10)
    for p, r in zip(pos, rot, strict=False):
        twist = rng.uniform(-0.5, 0.5, 6)
        rate = rng.uniform(-3.0, 3.0, 6)
        wrench = rng.uniform(-100.0, 100.0, 6)
        f_mj, _ = mj.drive_forces(p, r, twist, rate, wrench)
        back = platform.forward_dynamics(p, r, twist, f_mj, wrench)
        assert np.allclose(back, rate, atol=1e-8 * (1 + np.abs(rate).max()))
