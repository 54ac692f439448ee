"""The Python API: shapes, batches, broadcasting, and agreement between its own functions."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_poses
from hypothesis import given, settings
from hypothesis import strategies as st

import stewart
from stewart._core import estimate_wrench


def test_single_and_batched_calls_agree(platform):
    rng = np.random.default_rng(1)
    pos, rot = random_poses(rng, 7)
    twist = rng.uniform(-0.5, 0.5, (7, 6))
    rate = rng.uniform(-2, 2, (7, 6))
    batch = platform.inverse_dynamics(pos, rot, twist, rate)
    assert batch.shape == (7, 6)
    for k in range(7):
        single = platform.inverse_dynamics(pos[k], rot[k], twist[k], rate[k])
        assert single.shape == (6,)
        np.testing.assert_array_equal(single, batch[k])


def test_leading_dimensions_are_kept_and_broadcast(platform):
    rng = np.random.default_rng(2)
    pos, rot = random_poses(rng, 12)
    pos = pos.reshape(3, 4, 3)
    rot = rot.reshape(3, 4, 3, 3)
    ik = platform.inverse_kinematics(pos, rot)
    assert ik["lengths"].shape == (3, 4, 6)
    assert ik["unit_vectors"].shape == (3, 4, 6, 3)
    assert ik["limits"].dtype == np.int8
    # One rotation for all positions.
    same = platform.inverse_kinematics(pos, rot[0, 0])
    assert same["lengths"].shape == (3, 4, 6)
    j = platform.jacobian(pos, rot)
    assert j.shape == (3, 4, 6, 6)
    np.testing.assert_allclose(np.linalg.norm(ik["unit_vectors"], axis=-1), 1.0, atol=1e-15)


def test_jacobian_rows_are_unit_vector_and_moment_arm(platform):
    pos, rot = platform.home_position, platform.home_rotation
    ik = platform.inverse_kinematics(pos, rot)
    j = platform.jacobian(pos, rot)
    n = ik["unit_vectors"]
    arms = (rot @ platform.platform_joints.T).T
    np.testing.assert_allclose(j[:, :3], n, atol=1e-15)
    np.testing.assert_allclose(j[:, 3:], np.cross(arms, n), atol=1e-15)


def test_forward_kinematics_streams_with_warm_start(platform):
    # A trajectory of leg lengths: each row starts from the previous solution.
    t = np.linspace(0, 4, 200)
    pos = np.column_stack([0.1 * np.sin(t), 0.05 * np.cos(t), 1.6 + 0.2 * np.sin(0.25 * np.pi * t)])
    rot = stewart.euler_zxz_to_rotation(np.column_stack([0.3 * t, 0.1 + 0.0 * t, -0.3 * t]))
    lengths = platform.inverse_kinematics(pos, rot)["lengths"]
    p, r, iters = platform.forward_kinematics(lengths)
    np.testing.assert_allclose(p, pos, atol=1e-9)
    np.testing.assert_allclose(r, rot, atol=1e-9)
    assert iters[1:].max() <= 3  # warm start: a couple of Newton steps per sample


def test_euler_rates_round_trip_and_refusal_at_home():
    euler = np.array([0.3, 0.4, -0.2])
    rates = np.array([0.1, -0.2, 0.3])
    w = stewart.euler_zxz_rates_to_angular_velocity(euler, rates)
    np.testing.assert_allclose(stewart.angular_velocity_to_euler_zxz_rates(euler, w), rates)
    with pytest.raises(stewart.SingularityError, match="home orientation"):
        stewart.angular_velocity_to_euler_zxz_rates([0.0, 0.0, 0.0], [0.0, 1.0, 0.0])


def test_quaternions_are_scalar_first():
    r = stewart.quaternion_to_rotation([np.cos(0.25), 0.0, 0.0, np.sin(0.25)])
    np.testing.assert_allclose(r, stewart.euler_zxz_to_rotation([0.5, 0.0, 0.0]), atol=1e-15)
    q = stewart.rotation_to_quaternion(r)
    np.testing.assert_allclose(q, [np.cos(0.25), 0.0, 0.0, np.sin(0.25)], atol=1e-15)


def test_actuator_chain_round_trips(platform):
    f = np.linspace(-2000, 2000, 9)
    tau = platform.leg_force_to_motor_torque(f)
    np.testing.assert_allclose(platform.motor_torque_to_leg_force(tau), f)
    i = platform.motor_torque_to_current(tau)
    np.testing.assert_allclose(platform.current_to_motor_torque(i), tau)
    # Equation (32) corrected: F = 2 pi eta K_t i / P.
    np.testing.assert_allclose(f, platform.force_per_amp * i)
    a = platform.parameters()["actuator"]
    np.testing.assert_allclose(tau, f * a["lead"] / (2 * np.pi * a["efficiency"]))
    lengths = np.array([1.2, 1.5, 2.2])
    angle = platform.leg_length_to_motor_angle(lengths)
    np.testing.assert_allclose(angle[0], 0.0)
    np.testing.assert_allclose(angle[2], 2 * np.pi * 1.0 / a["lead"])
    np.testing.assert_allclose(platform.motor_angle_to_leg_length(angle), lengths)


def test_friction_is_smooth_odd_and_saturates(platform):
    a = platform.parameters()["actuator"]
    v = np.linspace(-0.1, 0.1, 2001)
    f = platform.friction_force(np.repeat(v[:, None], 6, axis=1))
    assert f.shape == (2001, 6)
    np.testing.assert_allclose(f, -f[::-1], atol=1e-12)
    assert np.all(f[1000] == 0.0)
    assert np.all(np.diff(f, axis=0) > 0)
    fast = platform.friction_force(0.05)
    assert fast.shape == (6,)
    np.testing.assert_allclose(
        fast, a["coulomb_friction"] + a["viscous_friction"] * 0.05, rtol=1e-9
    )


def test_motor_current_includes_inertia_and_friction(platform):
    base = platform.motor_current(100.0, 0.0, 0.0)
    assert base.shape == (6,)
    np.testing.assert_allclose(base, 100.0 / platform.force_per_amp)
    accel = platform.motor_current(100.0, 0.0, 1.0)
    np.testing.assert_allclose(accel - base, platform.reflected_inertia / platform.force_per_amp)
    moving = platform.motor_current(np.full(6, 100.0), np.full(6, 0.02), np.zeros(6))
    assert moving.shape == (6,)
    np.testing.assert_allclose(
        moving - base, platform.friction_force(0.02) / platform.force_per_amp
    )
    batch = platform.motor_current(np.full((4, 3, 6), 100.0), 0.02, np.zeros(6))
    assert batch.shape == (4, 3, 6)
    np.testing.assert_array_equal(batch[2, 1], moving)


LEG3 = {"coulomb": 41.0, "viscous": 130.0, "offset": 0.07, "scale": 0.96}


def _calibrated(platform):
    """The reference platform with a ``[calibration]`` section: nominal legs but leg 3."""
    a = platform.parameters()["actuator"]
    nominal = {
        "coulomb": a["coulomb_friction"],
        "viscous": a["viscous_friction"],
        "offset": 0.0,
        "scale": 1.0,
    }
    keys = {
        "coulomb": "coulomb_friction",
        "viscous": "viscous_friction",
        "offset": "current_offset",
        "scale": "torque_constant_scale",
    }
    text = stewart.preset_path("reference").read_text() + "\n[calibration]\n"
    for name, key in keys.items():
        values = [nominal[name]] * 6
        values[2] = LEG3[name]
        text += f"{key} = [{', '.join(repr(float(x)) for x in values)}]\n"
    return stewart.Platform.from_toml(text)


def test_a_calibrated_file_changes_friction_and_currents_of_its_leg_only(platform):
    cal = _calibrated(platform)
    vs = platform.parameters()["actuator"]["friction_smoothing_velocity"]
    rng = np.random.default_rng(11)
    v = rng.uniform(-0.05, 0.05, (50, 6))
    f = rng.uniform(-2e3, 2e3, (50, 6))
    acc = rng.uniform(-2.0, 2.0, (50, 6))
    others = [0, 1, 3, 4, 5]

    nominal_friction, friction = platform.friction_force(v), cal.friction_force(v)
    np.testing.assert_array_equal(friction[:, others], nominal_friction[:, others])
    expected = LEG3["coulomb"] * np.tanh(v[:, 2] / vs) + LEG3["viscous"] * v[:, 2]
    np.testing.assert_allclose(friction[:, 2], expected, rtol=1e-12, atol=1e-12)
    assert np.abs(friction[:, 2] - nominal_friction[:, 2]).min() > 1e-3

    nominal_current, current = platform.motor_current(f, v, acc), cal.motor_current(f, v, acc)
    np.testing.assert_array_equal(current[:, others], nominal_current[:, others])
    drive = f[:, 2] + platform.reflected_inertia * acc[:, 2] + expected
    np.testing.assert_allclose(
        current[:, 2],
        LEG3["offset"] + drive / (platform.force_per_amp * LEG3["scale"]),
        rtol=1e-12,
        atol=1e-12,
    )


def test_calibrated_currents_are_what_the_core_estimator_expects(platform):
    # Currents at rest from `motor_current` of the calibrated file read as no external wrench
    # through the core's estimator on the same file (its own model currents), and as the leg-3
    # force difference on the nominal file.
    cal = _calibrated(platform)
    p, r = platform.home_position, platform.home_rotation
    forces = cal.inverse_dynamics(p, r, np.zeros(6), np.zeros(6))
    currents = cal.motor_current(forces, 0.0, 0.0)
    n = 2000
    t = np.arange(n) * 1e-3
    lengths = np.tile(platform.inverse_kinematics(p, r)["lengths"], (n, 1))
    kw = dict(method="paper", adapt=False, contact_filter=0.0)
    on_cal = estimate_wrench(cal, t, lengths, np.tile(currents, (n, 1)), **kw)
    on_nominal = estimate_wrench(platform, t, lengths, np.tile(currents, (n, 1)), **kw)
    np.testing.assert_allclose(on_cal["wrench"][-1], 0.0, atol=1e-6)
    residual = np.zeros(6)
    residual[2] = (currents[2] - platform.motor_current(forces, 0.0, 0.0)[2]) * (
        platform.force_per_amp
    )
    assert abs(residual[2]) > 10.0
    # The drive pushes `residual` harder than the nominal model explains: an external wrench
    # against it (inverse_dynamics: leg_forces_to_wrench(f) + wrench_ext = required).
    np.testing.assert_allclose(
        on_nominal["wrench"][-1], -platform.leg_forces_to_wrench(p, r, residual), rtol=1e-6
    )


def test_joint_space_terms_shapes_and_symmetry(platform):
    m, q, g = platform.joint_space_terms(
        platform.home_position, platform.home_rotation, np.zeros(6)
    )
    assert m.shape == (6, 6) and q.shape == (6,) and g.shape == (6,)
    np.testing.assert_allclose(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    np.testing.assert_allclose(q, 0.0, atol=1e-12)


# Poses near home (x, y, z, phi, theta, psi): tilt theta <= 0.2 rad towards any direction phi,
# net yaw phi + psi <= 0.3 rad.
poses = st.tuples(
    st.floats(-0.2, 0.2),
    st.floats(-0.2, 0.2),
    st.floats(1.45, 1.85),
    st.floats(-3.1, 3.1),
    st.floats(0.0, 0.2),
    st.floats(-0.3, 0.3),
).map(lambda t: (*t[:5], t[5] - t[3]))


@settings(max_examples=150, deadline=None)
@given(poses)
def test_ik_fk_round_trip_property(platform, pose):
    pos = np.array(pose[:3])
    rot = stewart.euler_zxz_to_rotation(np.array(pose[3:]))
    lengths = platform.inverse_kinematics(pos, rot)["lengths"]
    p, r, _ = platform.forward_kinematics(lengths)
    np.testing.assert_allclose(p, pos, atol=1e-9)
    np.testing.assert_allclose(r, rot, atol=1e-9)
    # The rotation is orthonormal with det 1.
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(r) - 1.0) < 1e-12


@settings(max_examples=100, deadline=None)
@given(poses, st.lists(st.floats(-1, 1), min_size=6, max_size=6))
def test_leg_rates_match_finite_differences_property(platform, pose, tw):
    pos = np.array(pose[:3])
    rot = stewart.euler_zxz_to_rotation(np.array(pose[3:]))
    twist = np.array(tw)
    h = 1e-6

    def lengths(s: float) -> np.ndarray:
        w = twist[3:] * s
        angle = np.linalg.norm(w)
        axis = w / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
        dq = stewart.quaternion_to_rotation(np.r_[np.cos(angle / 2), np.sin(angle / 2) * axis])
        return platform.inverse_kinematics(pos + twist[:3] * s, dq @ rot)["lengths"]

    fd = (lengths(h) - lengths(-h)) / (2 * h)
    np.testing.assert_allclose(platform.leg_rates(pos, rot, twist), fd, atol=1e-7)


@settings(max_examples=100, deadline=None)
@given(
    poses,
    st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6),
    st.lists(st.floats(-200, 200), min_size=6, max_size=6),
)
def test_power_balance_of_static_wrench_map_property(platform, pose, tw, w):
    # Virtual power: the leg forces that balance a wrench do the same work as the wrench.
    pos = np.array(pose[:3])
    rot = stewart.euler_zxz_to_rotation(np.array(pose[3:]))
    f = platform.wrench_to_leg_forces(pos, rot, np.array(w))
    rates = platform.leg_rates(pos, rot, np.array(tw))
    assert abs(f @ rates - np.array(w) @ np.array(tw)) < 1e-8 * (1 + np.abs(w).sum())
