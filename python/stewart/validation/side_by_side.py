"""The project's mechanism step against MuJoCo's ``mj_step``, side by side in one run.

Both engines get the same machine and the same inputs:
- the reference platform with its drives' reflected inertia (MuJoCo: ``armature`` on the slide
  joints), no friction and no drive electrics;
- the same integrator family and step (the core: RKMK4 on SO(3), the plant's integrator;
  MuJoCo: ``RK4``);
- the same leg servo: at each step's start, the axial forces
  ``f = f_ff + kp (l_ref - l) + kd (l_dot_ref - l_dot)`` computed from that engine's own state
  and held over the step;
- the paper's scenario: the z sine (0.2 m, 0.125 Hz) and the push of 100 N in x and -50 N in z
  from 6 to 8 s, with the feedforward from the core's inverse dynamics on the reference.

The core runs the whole trajectory in Rust (:func:`stewart._core.simulate_servo_mechanism`).
MuJoCo is stepped from Python, one ``mj_step`` per step, because its servo must read its own
state. The step times compare the core's run with ``mj_step(model, data, nstep=N)``, N steps in
C with the controls held, so that Python's loop is counted on neither side.

MuJoCo closes the six chains with ``connect`` equalities. These are soft constraints, so they
are made stiff here: ``solref = (2 dt, 1)`` (the stiffest MuJoCo accepts) and
``solimp = 0.9999``. Their forces only act across the constraint manifold, so they do not
change the motion along it; what remains is the constraint violation, reported as
``max_gap_m``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import mujoco  # type: ignore[import-untyped]  # a test dependency, as in mujoco_model
import numpy as np

from stewart._core import Platform, simulate_servo_mechanism
from stewart.validation.mujoco_model import MujocoPlatform

Array = np.ndarray


@dataclass
class PaperInputs:
    """Per-step references and feedforward of the paper scenario."""

    dt: float
    time: Array
    leg_lengths: Array
    leg_rates: Array
    leg_forces: Array
    wrench: Array
    position0: Array
    rotation0: Array
    twist0: Array


def paper_inputs(
    platform: Platform, dt: float, duration: float, feedforward_scale: float = 0.9
) -> PaperInputs:
    """Build the paper scenario's references for steps of ``dt`` over ``duration`` (s).

    The feedforward is the inverse dynamics times ``feedforward_scale``: short of the truth,
    so that the platforms really leave the reference (by millimetres) and what the two engines
    agree on is their dynamics, not the servo holding both on the reference.
    """
    n = int(round(duration / dt))
    t = np.arange(n) * dt
    w = 2.0 * np.pi * 0.125
    home_p, home_r = platform.home_position, platform.home_rotation
    pos = np.tile(home_p, (n, 1))
    pos[:, 2] = 1.6 + 0.2 * np.sin(w * t)
    rot = np.broadcast_to(home_r, (n, 3, 3)).copy()
    twist = np.zeros((n, 6))
    twist[:, 2] = 0.2 * w * np.cos(w * t)
    accel = np.zeros((n, 6))
    accel[:, 2] = -0.2 * w * w * np.sin(w * t)
    wrench = np.zeros((n, 6))
    push = (t >= 6.0) & (t < 8.0)
    wrench[push, 0] = 100.0
    wrench[push, 2] = -50.0
    ik = platform.inverse_kinematics(pos, rot)
    rates = platform.leg_rates(pos, rot, twist)
    leg_acc = platform.leg_accelerations(pos, rot, twist, accel)
    # The drives' reflected inertia is part of the machine: the feedforward carries it too.
    forces = platform.inverse_dynamics(pos, rot, twist, accel, wrench)
    forces = (forces + platform.reflected_inertia * leg_acc) * feedforward_scale
    return PaperInputs(dt, t, ik["lengths"], rates, forces, wrench, pos[0], rot[0], twist[0])


def _mujoco(platform: Platform, dt: float) -> MujocoPlatform:
    return MujocoPlatform.build(
        platform,
        timestep=dt,
        integrator="RK4",
        armature=platform.reflected_inertia,
        constraint_solref=(2.0 * dt, 1.0),
        constraint_solimp=(0.9999, 0.9999, 0.001, 0.5, 2.0),
    )


def run_mujoco(platform: Platform, inputs: PaperInputs, kp: float, kd: float) -> dict[str, Any]:
    """Step MuJoCo through the scenario with the leg servo; returns positions and gaps."""
    mj = _mujoco(platform, inputs.dt)
    m, d = mj.model, mj.data
    mj.set_positions(inputs.position0, inputs.rotation0)
    d.qvel[:] = mj.solve_velocities(inputs.twist0, inputs.rotation0)
    mujoco.mj_forward(m, d)
    slides = mj.drive_dofs
    slide_q = [
        int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"drive{i + 1}")])
        for i in range(6)
    ]
    rod_offset = np.array(
        [
            m.body_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"rod{i + 1}")][2]
            for i in range(6)
        ]
    )
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform")
    tops = [mj._site(f"top{i + 1}") for i in range(6)]
    joints = [mj._site(f"joint{i + 1}") for i in range(6)]
    n = inputs.time.size
    positions = np.zeros((n + 1, 3))
    gap = 0.0
    for k in range(n):
        positions[k] = d.qpos[0:3]
        length = rod_offset + d.qpos[slide_q]
        rate = d.qvel[slides]
        d.ctrl[:] = (
            inputs.leg_forces[k]
            + kp * (inputs.leg_lengths[k] - length)
            + kd * (inputs.leg_rates[k] - rate)
        )
        force, moment = inputs.wrench[k, :3], inputs.wrench[k, 3:]
        # xfrc_applied acts at the body's centre of mass; the wrench is about its origin.
        arm = d.xipos[body] - d.xpos[body]
        d.xfrc_applied[body, :3] = force
        d.xfrc_applied[body, 3:] = moment - np.cross(arm, force)
        mujoco.mj_step(m, d)
        if k % 100 == 0:
            gaps = [d.site_xpos[a] - d.site_xpos[b] for a, b in zip(tops, joints, strict=True)]
            gap = max(gap, float(np.linalg.norm(gaps, axis=1).max()))
    positions[n] = d.qpos[0:3]
    return {"positions": positions, "max_gap_m": gap, "model": mj}


def time_mujoco_steps(mj: MujocoPlatform, steps: int, repeats: int = 3) -> float:
    """Seconds per ``mj_step`` over ``steps`` steps in C (controls held), best of repeats."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        mujoco.mj_step(mj.model, mj.data, nstep=steps)
        best = min(best, time.perf_counter() - t0)
    return float(best / steps)


def compare(
    platform: Platform,
    dt: float = 1e-4,
    duration: float = 15.0,
    kp: float = 2e4,
    kd: float = 1e3,
    feedforward_scale: float = 0.9,
) -> dict[str, Any]:
    """Run both engines through the paper scenario and time their steps.

    Returns
    -------
    dict
        ``max_position_difference_m`` (largest distance between the two platform origins over
        the run), ``core_step_s`` and ``mujoco_step_s`` (seconds per step), ``ratio``
        (MuJoCo's over the core's), ``max_gap_m`` (MuJoCo's largest constraint violation),
        ``max_tracking_error_m`` (the core's platform against the reference), and the
        trajectories.
    """
    inputs = paper_inputs(platform, dt, duration, feedforward_scale)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        core_pos, _ = simulate_servo_mechanism(
            platform,
            inputs.position0,
            inputs.rotation0,
            inputs.twist0,
            dt,
            inputs.leg_lengths,
            inputs.leg_rates,
            inputs.leg_forces,
            inputs.wrench,
            kp,
            kd,
            np.full(6, platform.reflected_inertia),
        )
        best = min(best, time.perf_counter() - t0)
    core_step = best / inputs.time.size
    mj = run_mujoco(platform, inputs, kp, kd)
    mujoco_step = time_mujoco_steps(mj["model"], min(inputs.time.size, 20_000))
    diff = np.linalg.norm(core_pos - mj["positions"], axis=1)
    reference_z = 1.6 + 0.2 * np.sin(2.0 * np.pi * 0.125 * inputs.time)
    return {
        "steps": int(inputs.time.size),
        "dt_s": dt,
        "max_position_difference_m": float(diff.max()),
        "position_difference_m": diff,
        "core_step_s": float(core_step),
        "mujoco_step_s": mujoco_step,
        "ratio": mujoco_step / core_step,
        "max_gap_m": mj["max_gap_m"],
        "max_tracking_error_m": float(np.abs(core_pos[:-1, 2] - reference_z).max()),
        "core_positions": core_pos,
        "mujoco_positions": mj["positions"],
    }
