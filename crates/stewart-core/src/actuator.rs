//! The drive of one leg: AC servo motor and ball screw (equations 21-30, corrected).
//!
//! Chain, per leg: motor current `i` (A) -> motor torque `K_t i` (N m, eq. 22) -> through the
//! screw of lead `P` and efficiency `eta` -> axial force. The efficiency is applied as the paper
//! applies it, as one constant factor whatever the direction of power flow: `tau = F P / (2 pi
//! eta)` (equation 30, whose printed form `2 F pi P eta` is dimensionally wrong; NOTES.md).
//! Lengths are joint centre to joint centre; the motor angle is zero at `legs.min_length`, so
//! `l = min_length + P theta_m / (2 pi)` (equation 27 with the stroke origin named).
//!
//! These are the nominal actuator's per-parameter conversions. Equation (28) per leg, friction
//! and current included, is [`Model::leg_motor_current`] and [`Model::leg_friction_force`]: each
//! leg's own drive, calibrated or nominal, in one place.

use crate::model::Model;
use crate::params::ActuatorParams;
use core::f64::consts::PI;

/// Motor torque (N m) that holds an axial leg force (N): `tau = F P / (2 pi eta)`, equation
/// (30) corrected.
#[inline]
pub fn leg_force_to_motor_torque(a: &ActuatorParams, leg_force_n: f64) -> f64 {
    leg_force_n * a.lead / (2.0 * PI * a.efficiency)
}

/// Axial leg force (N) of a motor torque (N m): the inverse of [`leg_force_to_motor_torque`].
#[inline]
pub fn motor_torque_to_leg_force(a: &ActuatorParams, torque_nm: f64) -> f64 {
    torque_nm * 2.0 * PI * a.efficiency / a.lead
}

/// Motor current (A) of a motor torque (N m): `i = tau / K_t`, equation (22).
#[inline]
pub fn motor_torque_to_current(a: &ActuatorParams, torque_nm: f64) -> f64 {
    torque_nm / a.torque_constant
}

/// Motor torque (N m) of a motor current (A): `tau = K_t i`, equation (22).
#[inline]
pub fn current_to_motor_torque(a: &ActuatorParams, current_a: f64) -> f64 {
    current_a * a.torque_constant
}

/// Axial force (N) per ampere of motor current: `2 pi eta K_t / P`, the factor of equation (32)
/// corrected (`F_ext = 2 pi eta K_t delta_i / P`).
#[inline]
pub fn force_per_amp(a: &ActuatorParams) -> f64 {
    2.0 * PI * a.efficiency * a.torque_constant / a.lead
}

/// Motor angle (rad) at a leg length (m): `theta_m = 2 pi (l - min_length) / P` (equation 27).
#[inline]
pub fn leg_length_to_motor_angle(model: &Model, leg_length_m: f64) -> f64 {
    2.0 * PI * (leg_length_m - model.min_length_m) / model.params.actuator.lead
}

/// Leg length (m) at a motor angle (rad): `l = min_length + P theta_m / (2 pi)` (equation 27).
#[inline]
pub fn motor_angle_to_leg_length(model: &Model, motor_angle_rad: f64) -> f64 {
    model.min_length_m + motor_angle_rad * model.params.actuator.lead / (2.0 * PI)
}

/// Motor speed (rad/s) at a leg rate (m/s), and the same factor for accelerations: `2 pi / P`.
#[inline]
pub fn motor_rad_per_leg_m(a: &ActuatorParams) -> f64 {
    2.0 * PI / a.lead
}

/// Motor and screw inertia seen at the leg as a mass (kg): the `J theta_ddot` terms of
/// equations (23)-(24), `(J_m + J_L) (2 pi / P)^2 eta`, in the force units of
/// [`motor_torque_to_leg_force`].
#[inline]
pub fn reflected_inertia_kg(a: &ActuatorParams) -> f64 {
    let k = motor_rad_per_leg_m(a);
    (a.motor_inertia + a.screw_inertia) * k * k * a.efficiency
}

/// Armature voltage (V) of equation (21): `u = R i + L di/dt + K_e theta_m_dot`.
#[inline]
pub fn armature_voltage(
    a: &ActuatorParams,
    current_a: f64,
    current_rate_a_s: f64,
    motor_speed_rad_s: f64,
) -> f64 {
    a.resistance * current_a
        + a.inductance * current_rate_a_s
        + a.back_emf_constant * motor_speed_rad_s
}
