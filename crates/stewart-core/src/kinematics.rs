//! Inverse kinematics, the leg Jacobian, leg rates and accelerations (equations 1-6, 20).

use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::pose::{angular, linear, PerLeg, Pose, Twist, TwistRate, Wrench};
use nalgebra::{Matrix6, Vector3};

/// Where a leg stands against its stroke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitState {
    /// Inside `[min_length, max_length]`.
    Within,
    /// Shorter than `min_length`.
    BelowMin,
    /// Longer than `max_length`.
    AboveMax,
}

/// Position stage (inverse kinematics): leg vectors, lengths, unit vectors and the Jacobian at
/// `pose`.
///
/// Leg vector `L_i = p + R a_i - b_i` (section 1.1, with R from equation 1). Non-finite inputs
/// give non-finite outputs; a zero-length leg gives a non-finite unit vector.
pub fn update_position(model: &Model, data: &mut Data, pose: &Pose) {
    data.pose = *pose;
    for i in 0..6 {
        let r = pose.rotation * model.platform_joints_platform[i];
        let leg = pose.position_base + r - model.base_joints_base[i];
        let l = leg.norm();
        let n = leg / l;
        data.arms_base[i] = r;
        data.leg_vectors_base[i] = leg;
        data.leg_lengths_m[i] = l;
        data.unit_vectors_base[i] = n;
        let rn = r.cross(&n);
        for k in 0..3 {
            data.jacobian[(i, k)] = n[k];
            data.jacobian[(i, k + 3)] = rn[k];
        }
    }
}

/// Position and velocity stages at `pose` and `twist`: leg rates `l_dot = J1^-1 [v; omega]`
/// (equation 2, with angular velocity rather than Euler rates, so no E is inverted), upper joint
/// velocities and the legs' angular velocities.
pub fn update_velocity(model: &Model, data: &mut Data, pose: &Pose, twist: &Twist) {
    update_position(model, data, pose);
    data.twist = *twist;
    let v = linear(twist);
    let w = angular(twist);
    for i in 0..6 {
        let va = v + w.cross(&data.arms_base[i]);
        let n = data.unit_vectors_base[i];
        data.joint_velocities_base[i] = va;
        data.leg_rates_m_s[i] = n.dot(&va);
        data.leg_angular_velocities_base[i] = n.cross(&va) / data.leg_lengths_m[i];
    }
}

/// Acceleration of the upper joint of leg `i`, base frame, m/s^2: `v_dot + alpha x r + omega x
/// (omega x r)`. Needs the velocity stage.
#[inline]
pub(crate) fn joint_acceleration(data: &Data, accel: &TwistRate, i: usize) -> Vector3<f64> {
    let w = angular(&data.twist);
    let r = data.arms_base[i];
    linear(accel) + angular(accel).cross(&r) + w.cross(&w.cross(&r))
}

/// Leg accelerations (m/s^2) for a platform twist rate `[v_dot; alpha]` (base frame), equation
/// (5) `l_ddot = J^-1 q_ddot + d(J^-1)/dt q_dot` with the exact d/dt term, written per leg as
/// `l_ddot_i = n_i . a_ai + l_i |omega_i|^2`. Needs the velocity stage.
pub fn leg_accelerations(data: &Data, accel: &TwistRate) -> PerLeg {
    let mut out = PerLeg::zeros();
    for i in 0..6 {
        let aa = joint_acceleration(data, accel, i);
        let wl = data.leg_angular_velocities_base[i];
        out[i] = data.unit_vectors_base[i].dot(&aa) + data.leg_lengths_m[i] * wl.norm_squared();
    }
    out
}

/// Where each leg stands against the stroke limits of the model. Needs the position stage.
pub fn limit_states(model: &Model, data: &Data) -> [LimitState; 6] {
    let mut out = [LimitState::Within; 6];
    for (o, &l) in out.iter_mut().zip(data.leg_lengths_m.iter()) {
        *o = if l < model.min_length_m {
            LimitState::BelowMin
        } else if l > model.max_length_m {
            LimitState::AboveMax
        } else {
            LimitState::Within
        };
    }
    out
}

/// Condition number (2-norm) of the leg Jacobian with its rotational columns divided by the
/// model's characteristic length, so that both blocks are dimensionless. Infinite when singular
/// or not finite. Needs the position stage.
pub fn condition_number(model: &Model, data: &Data) -> f64 {
    let mut j = data.jacobian;
    let s = 1.0 / model.characteristic_length_m;
    for i in 0..6 {
        for k in 3..6 {
            j[(i, k)] *= s;
        }
    }
    if !j.iter().all(|v| v.is_finite()) {
        return f64::INFINITY;
    }
    // The singular values of J are the square roots of the eigenvalues of J^T J: a symmetric
    // eigenvalue problem (tridiagonal QR, no vectors; measured 1.28 us against the SVD's 1.52 us,
    // docs/benchmarks.md). Squaring
    // costs half the digits: at a condition number of 1e6 the smallest eigenvalue still has ~4
    // significant digits, ample for a threshold of 1e3-1e4. Checked against the SVD in
    // `tests/kinematics.rs`.
    let ev = (j.transpose() * j).symmetric_eigenvalues();
    let (max, min) = (ev.max(), ev.min());
    if min > 0.0 && max.is_finite() {
        libm::sqrt(max / min)
    } else {
        f64::INFINITY
    }
}

/// Wrench on the platform (base frame, about the platform origin) of axial leg forces (N,
/// positive pushing the platform away from the base): `W = J^T f`, equation (20).
pub fn leg_forces_to_wrench(data: &Data, leg_forces_n: &PerLeg) -> Wrench {
    data.jacobian.transpose() * leg_forces_n
}

/// Axial leg forces (N) that produce a wrench on the platform: `f = J^-T W` (equation 20
/// inverted). Refused with [`Error::Singular`] if `J` cannot be inverted.
pub fn wrench_to_leg_forces(data: &Data, wrench: &Wrench) -> Result<PerLeg> {
    solve_transpose(&data.jacobian, wrench)
}

/// Solves `J^T x = b` by LU with partial pivoting.
pub(crate) fn solve_transpose(j: &Matrix6<f64>, b: &Wrench) -> Result<PerLeg> {
    let lu = j.transpose().lu();
    match lu.solve(b) {
        Some(x) if x.iter().all(|v| v.is_finite()) => Ok(x),
        _ => Err(Error::Singular {
            condition: f64::INFINITY,
            limit: f64::INFINITY,
        }),
    }
}

/// Solves `J x = b` by LU with partial pivoting.
pub(crate) fn solve(j: &Matrix6<f64>, b: &PerLeg) -> Result<Twist> {
    match j.lu().solve(b) {
        Some(x) if x.iter().all(|v| v.is_finite()) => Ok(x),
        _ => Err(Error::Singular {
            condition: f64::INFINITY,
            limit: f64::INFINITY,
        }),
    }
}

/// Platform twist from leg rates: `[v; omega] = J^-1 l_dot`. Needs the position stage.
pub fn twist_from_leg_rates(data: &Data, leg_rates_m_s: &PerLeg) -> Result<Twist> {
    solve(&data.jacobian, leg_rates_m_s)
}

/// Axial leg forces (N) of a wrench at `pose` (fills the position stage of `data` first).
pub fn wrench_to_leg_forces_at(
    model: &Model,
    data: &mut Data,
    pose: &Pose,
    wrench: &Wrench,
) -> Result<PerLeg> {
    update_position(model, data, pose);
    wrench_to_leg_forces(data, wrench)
}
