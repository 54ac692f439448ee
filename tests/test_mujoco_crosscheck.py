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


def test_plant_integrator_and_mj_step_give_the_same_trajectory(platform):
    # Side by side (stewart.validation.side_by_side): the same servoed mechanism, RKMK4 in the
    # core and RK4 in MuJoCo with stiff connect constraints, 1 s of the paper scenario. The
    # feedforward is 10 % short, so both platforms leave the reference by millimetres and must
    # agree on where they go: the dynamics, not the servo, decide it.
    from stewart.validation.side_by_side import compare

    r = compare(platform, dt=1e-4, duration=1.0)
    assert r["max_tracking_error_m"] > 1e-4
    assert r["max_position_difference_m"] < 1e-6
    assert r["max_gap_m"] < 1e-6


def test_without_the_reflected_inertia_mujoco_goes_elsewhere(platform):
    # The same comparison fails when the machines differ (MuJoCo without the drives' armature):
    # the agreement above is not the servo forcing both onto one path.
    from stewart.validation import side_by_side as sbs

    inputs = sbs.paper_inputs(platform, 1e-4, 0.5)
    original = sbs._mujoco
    try:
        sbs._mujoco = lambda p, dt: sbs.MujocoPlatform.build(
            p,
            timestep=dt,
            integrator="RK4",
            constraint_solref=(2.0 * dt, 1.0),
            constraint_solimp=(0.9999, 0.9999, 0.001, 0.5, 2.0),
        )
        mj = sbs.run_mujoco(platform, inputs, 2e4, 1e3)
    finally:
        sbs._mujoco = original
    core, _ = sbs.simulate_servo_mechanism(
        platform,
        inputs.position0,
        inputs.rotation0,
        inputs.twist0,
        inputs.dt,
        inputs.leg_lengths,
        inputs.leg_rates,
        inputs.leg_forces,
        inputs.wrench,
        2e4,
        1e3,
        np.full(6, platform.reflected_inertia),
    )
    assert np.linalg.norm(core - mj["positions"], axis=1).max() > 1e-5
