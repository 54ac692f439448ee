//! Inverse and forward dynamics with leg inertia (equations 7-17, 20, 28).
//!
//! The mechanism is the 6-UPS platform of section 1.2, after Harib & Srinivasa (2003, the paper's
//! ref. 18): each leg is a cylinder (m2, CoM `l_b` from the lower joint) and a rod (m1, CoM `l_a`
//! from the upper joint) turning together with angular velocity `omega_i` perpendicular to the
//! leg; the leg does not spin about its own axis. That is exact for axisymmetric legs on
//! spherical joints (no moment acts about the leg axis, so a leg that starts without spin keeps
//! none); with a true universal joint at the base the neglected spin is a kinematic coupling
//! whose effect scales with the axial inertia.
//!
//! Per leg, the moment balance about the lower joint gives the normal part of the force at the
//! upper joint (equations 8-11, with the gyroscopic term of (11) corrected to
//! `omega_i x ((I1 + I2) omega_i)`, which vanishes here since `omega_i` is perpendicular to the
//! axis of an axisymmetric leg), and the rod's axial balance gives the axial part (equations 12,
//! 17). The platform's Newton-Euler equations (13-14, gyroscopic term corrected to
//! `omega x (I_p omega)`) about its origin then give six linear equations `J^T f = W_req -
//! W_ext` (equation 20) for the six axial drive forces f.

use crate::data::Data;
use crate::error::Result;
use crate::kinematics::{
    factor_jacobian, joint_acceleration, leg_accelerations, solve_transpose, update_position,
    update_velocity, update_velocity_stage, Lu6,
};
use crate::model::Model;
use crate::pose::{angular, linear, six, PerLeg, Pose, Twist, TwistRate, Wrench};
use nalgebra::{Matrix3, Matrix6, Vector3};

/// Kinetic and potential energy of the whole mechanism, J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Kinetic energy of the platform and the twelve leg bodies, J.
    pub kinetic_j: f64,
    /// Potential energy in gravity, zero at the base frame origin, J.
    pub potential_j: f64,
}

/// The joint-space form of the dynamics, equation (28) without the drive terms:
/// `f = M_l(l) l_ddot + Q_l l_dot + G_l`, all in leg space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSpaceTerms {
    /// `M_l`: leg-space mass matrix, kg (symmetric positive definite).
    pub mass_kg: Matrix6<f64>,
    /// `Q_l l_dot`: velocity-product forces, N.
    pub velocity_n: PerLeg,
    /// `G_l`: gravity forces, N.
    pub gravity_n: PerLeg,
}

/// The wrench `W_req` (base frame, about the platform origin) that the six axial leg forces and
/// the external wrench must supply together, `J^T f + W_ext = W_req`, for the twist rate
/// `accel` and gravity `g`. Needs the velocity stage in `data`; pass a zero twist there and a
/// zero `g` to get `M_x accel` alone.
pub(crate) fn required_wrench(
    model: &Model,
    data: &Data,
    accel: &TwistRate,
    g: &Vector3<f64>,
) -> Wrench {
    wrench_terms::<false>(model, data, accel, g)
}

/// [`required_wrench`] at zero twist rate and without gravity, `b(q, twist)`'s velocity
/// products: the same terms without those that vanish there (the twist rate's, gravity's), so
/// the same value bar the sign of an exact zero.
fn velocity_wrench(model: &Model, data: &Data) -> Wrench {
    wrench_terms::<true>(model, data, &TwistRate::zeros(), &Vector3::zeros())
}

/// [`required_wrench`]'s terms; with `VELOCITY_ONLY` those of `accel` and `g` left out (both
/// must then be zero).
#[inline(always)]
fn wrench_terms<const VELOCITY_ONLY: bool>(
    model: &Model,
    data: &Data,
    accel: &TwistRate,
    g: &Vector3<f64>,
) -> Wrench {
    let rod = &model.rod;
    let cyl = &model.cylinder;
    let i_legs = rod.inertia_transverse + cyl.inertia_transverse;
    let mut force = Vector3::zeros();
    let mut moment = Vector3::zeros();
    for i in 0..6 {
        let n = data.unit_vectors_base[i];
        let l = data.leg_lengths_m[i];
        let l_dot = data.leg_rates_m_s[i];
        let wl = data.leg_angular_velocities_base[i];
        let aa = if VELOCITY_ONLY {
            let w = angular(&data.twist);
            let r = data.arms_base[i];
            w.cross(&w.cross(&r))
        } else {
            joint_acceleration(data, accel, i)
        };
        let l_ddot = n.dot(&aa) + l * wl.norm_squared();
        // Angular acceleration of the leg: from omega_i l_i = n_i x v_ai.
        let al = (n.cross(&aa) - wl * (2.0 * l_dot)) / l;
        // d2/dt2 of n_i: alpha x n + omega x (omega x n).
        let n_ddot = al.cross(&n) + wl.cross(&wl.cross(&n));
        let a_cyl = n_ddot * cyl.com_from_joint_m;
        let s_rod = l - rod.com_from_joint_m;
        let a_rod = n * l_ddot + wl.cross(&n) * (2.0 * l_dot) + n_ddot * s_rod;
        // Moment of the leg's inertial and gravity forces about the lower joint (eq. 11).
        let (a_cyl_g, a_rod_g) = if VELOCITY_ONLY {
            (a_cyl, a_rod)
        } else {
            (a_cyl - g, a_rod - g)
        };
        let m_leg = n.cross(&a_cyl_g) * (cyl.mass_kg * cyl.com_from_joint_m)
            + n.cross(&a_rod_g) * (rod.mass_kg * s_rod)
            + al * i_legs;
        // Force the platform must put on the leg at the upper joint, normal part (eq. 8) plus
        // the rod's axial inertia and weight (eq. 17), without the drive force.
        let p_i = m_leg.cross(&n) / l + n * (rod.mass_kg * a_rod_g.dot(&n));
        force += p_i;
        moment += data.arms_base[i].cross(&p_i);
    }
    // Platform Newton-Euler about its origin (eqs. 13-14).
    let rot = data.pose.rotation;
    let c = rot * model.platform_com_platform;
    let w = angular(&data.twist);
    let inertia_base: Matrix3<f64> =
        rot.matrix() * model.platform_inertia_platform * rot.matrix().transpose();
    if VELOCITY_ONLY {
        let f_p = w.cross(&w.cross(&c)) * model.platform_mass_kg;
        force += f_p;
        moment += w.cross(&(inertia_base * w)) + c.cross(&f_p);
    } else {
        let alpha = angular(accel);
        let a_c = linear(accel) + alpha.cross(&c) + w.cross(&w.cross(&c));
        let f_p = (a_c - g) * model.platform_mass_kg;
        force += f_p;
        moment += inertia_base * alpha + w.cross(&(inertia_base * w)) + c.cross(&f_p);
    }
    six(&force, &moment)
}

/// [`required_wrench`] at rest (zero twist and twist rate) under gravity `g`: the same terms
/// without those that vanish at rest, so the same value (bar the sign of an exact zero) from
/// the position stage alone, without a velocity stage at zero twist.
fn gravity_wrench(model: &Model, data: &Data, g: &Vector3<f64>) -> Wrench {
    let rod = &model.rod;
    let cyl = &model.cylinder;
    let mut force = Vector3::zeros();
    let mut moment = Vector3::zeros();
    let minus_g = -g;
    for i in 0..6 {
        let n = data.unit_vectors_base[i];
        let l = data.leg_lengths_m[i];
        let s_rod = l - rod.com_from_joint_m;
        // Equation 11 at rest: the legs' weights' moment about the lower joint.
        let m_leg = n.cross(&minus_g) * (cyl.mass_kg * cyl.com_from_joint_m)
            + n.cross(&minus_g) * (rod.mass_kg * s_rod);
        // Equations 8 and 17 at rest.
        let p_i = m_leg.cross(&n) / l + n * (rod.mass_kg * minus_g.dot(&n));
        force += p_i;
        moment += data.arms_base[i].cross(&p_i);
    }
    // Equations 13-14 at rest.
    let c = data.pose.rotation * model.platform_com_platform;
    let f_p = minus_g * model.platform_mass_kg;
    force += f_p;
    moment += c.cross(&f_p);
    six(&force, &moment)
}

/// Inverse dynamics as [`inverse_dynamics`] on the velocity stage already in `data`, with `J`'s
/// factors `lu` there ([`crate::kinematics::factor_jacobian`]): for a caller that solves with
/// `J` at the same pose anyway (one factorization for all its solves).
pub(crate) fn inverse_dynamics_factored(
    model: &Model,
    data: &Data,
    lu: &Lu6,
    accel: &TwistRate,
    wrench_ext: &Wrench,
) -> Result<PerLeg> {
    let w = required_wrench(model, data, accel, &model.gravity_base);
    lu.solve_transpose_finite(&(w - wrench_ext))
}

/// Axial drive forces of the six legs (N, positive extending the leg) for a motion and an
/// external wrench: the inverse dynamics of equations (7)-(17) and (20) (see the module doc).
///
/// `twist` and `accel` are the platform twist `[v; omega]` and its rate `[v_dot; alpha]` in the
/// base frame; `wrench_ext` is the external wrench on the platform, base frame, about the
/// platform origin. Gravity is the model's. The forces are those between rod and cylinder,
/// before the drive's own inertia and friction (see [`crate::actuator`]). Leaves the velocity
/// stage in `data`. Refused with [`crate::Error::Singular`] if the Jacobian cannot be inverted.
pub fn inverse_dynamics(
    model: &Model,
    data: &mut Data,
    pose: &Pose,
    twist: &Twist,
    accel: &TwistRate,
    wrench_ext: &Wrench,
) -> Result<PerLeg> {
    update_velocity(model, data, pose, twist);
    let w = required_wrench(model, data, accel, &model.gravity_base);
    solve_transpose(&data.jacobian, &(w - wrench_ext))
}

/// Task-space mass matrix `M_x` (kg, kg m, kg m^2 blocks) at the pose of `data` (its position
/// stage): `W_req = M_x accel + b`, the part of [`required_wrench`] linear in the twist rate.
///
/// In closed form, one pass over the legs. At zero velocity, per leg, the joint acceleration is
/// `a_a = Phi a` with `Phi = [I, -[r]x]`, and `required_wrench` reduces to the force
/// `p = L a_a` with `L = k/l (I - n n^T) + m_rod n n^T` and
/// `k = (m_cyl l_cyl^2 + m_rod s_rod^2 + I_legs) / l` (equations 8-11, 17), so that the leg adds
/// `Phi^T L Phi`. The platform adds `Phi_c^T m Phi_c` about its centre of mass plus its rotational
/// inertia (equations 13-14). A unit test checks it column by column against `required_wrench`.
fn task_mass_matrix(model: &Model, data: &Data) -> Matrix6<f64> {
    let rod = &model.rod;
    let cyl = &model.cylinder;
    let i_legs = rod.inertia_transverse + cyl.inertia_transverse;
    let mut m = Matrix6::zeros();
    let mut add = |l3: &Matrix3<f64>, r: &Vector3<f64>| {
        // [[L, -L R], [R L, -R L R]] with R = [r]x; the products with R by its two non-zero
        // terms per entry (`skew_right`, `skew_left`: the full products' values, whose third
        // term is an exact zero).
        let lr = skew_right(l3, r);
        let rl = skew_left(r, l3);
        let mut tl = m.fixed_view_mut::<3, 3>(0, 0);
        tl += l3;
        let mut tr = m.fixed_view_mut::<3, 3>(0, 3);
        tr -= lr;
        let mut bl = m.fixed_view_mut::<3, 3>(3, 0);
        bl += rl;
        let mut br = m.fixed_view_mut::<3, 3>(3, 3);
        br -= skew_right(&rl, r);
    };
    for i in 0..6 {
        let n = data.unit_vectors_base[i];
        let l = data.leg_lengths_m[i];
        let s_rod = l - rod.com_from_joint_m;
        let k = (cyl.mass_kg * cyl.com_from_joint_m * cyl.com_from_joint_m
            + rod.mass_kg * s_rod * s_rod
            + i_legs)
            / l;
        let nnt = n * n.transpose();
        let l3 = Matrix3::identity() * (k / l) + nnt * (rod.mass_kg - k / l);
        add(&l3, &data.arms_base[i]);
    }
    let rot = data.pose.rotation;
    let c = rot * model.platform_com_platform;
    add(&(Matrix3::identity() * model.platform_mass_kg), &c);
    let inertia_base: Matrix3<f64> =
        rot.matrix() * model.platform_inertia_platform * rot.matrix().transpose();
    let mut br = m.fixed_view_mut::<3, 3>(3, 3);
    br += inertia_base;
    // Symmetric by construction up to rounding; make it exactly so for Cholesky.
    (m + m.transpose()) * 0.5
}

/// `A [r]x` (`[r]x v = r x v`): row `i` is `a_i x r`, the two non-zero terms of each entry of
/// the full product (the third is `a_ij 0`), so the same value bar the sign of an exact zero.
fn skew_right(a: &Matrix3<f64>, r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| match j {
        0 => a[(i, 1)] * r.z - a[(i, 2)] * r.y,
        1 => a[(i, 2)] * r.x - a[(i, 0)] * r.z,
        _ => a[(i, 0)] * r.y - a[(i, 1)] * r.x,
    })
}

/// `[r]x A`: column `j` is `r x a_j`, as [`skew_right`] the two non-zero terms of each entry.
fn skew_left(r: &Vector3<f64>, a: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| match i {
        0 => r.y * a[(2, j)] - r.z * a[(1, j)],
        1 => r.z * a[(0, j)] - r.x * a[(2, j)],
        _ => r.x * a[(1, j)] - r.y * a[(0, j)],
    })
}

/// Platform twist rate `[v_dot; alpha]` (base frame) from the axial leg forces (N) and the
/// external wrench (base frame, about the platform origin): forward dynamics,
/// `M_x accel = J^T f + W_ext - b(q, twist)`.
///
/// `reflected_inertia_kg` adds, per leg, an inertia that moves with the leg length (the drive's
/// motor and screw seen at the leg, [`crate::actuator::reflected_inertia_kg`]); zero for the bare
/// mechanism. The forces `f` are then those the drives apply beyond their own inertia. Leaves the
/// velocity stage in `data`. Refused with [`crate::Error::Singular`] if `M_x` is not positive
/// definite (a singular Jacobian with reflected inertia).
pub fn forward_dynamics(
    model: &Model,
    data: &mut Data,
    pose: &Pose,
    twist: &Twist,
    leg_forces_n: &PerLeg,
    wrench_ext: &Wrench,
    reflected_inertia_kg: &PerLeg,
) -> Result<TwistRate> {
    update_velocity(model, data, pose, twist);
    let mut m = task_mass_matrix(model, data);
    let mut b = required_wrench(model, data, &TwistRate::zeros(), &model.gravity_base);
    if reflected_inertia_kg.iter().any(|&m| m != 0.0) {
        // Leg inertia m_r: force m_r l_ddot with l_ddot = J accel + (J_dot twist).
        let j = data.jacobian;
        let jdot_twist = leg_accelerations(data, &TwistRate::zeros());
        let jt_m = j.transpose() * Matrix6::from_diagonal(reflected_inertia_kg);
        m += jt_m * j;
        b += jt_m * jdot_twist;
    }
    let rhs = data.jacobian.transpose() * leg_forces_n + wrench_ext - b;
    match m.cholesky() {
        Some(ch) => Ok(ch.solve(&rhs)),
        None => Err(crate::Error::Singular {
            condition: f64::INFINITY,
            limit: f64::INFINITY,
        }),
    }
}

/// The joint-space terms of equation (28) at a pose and twist: `f = M_l l_ddot + Q_l l_dot +
/// G_l`, with `M_l = J^-T M_x J^-1`. Leaves the velocity stage in `data`. Refused with
/// [`crate::Error::Singular`] if `J` cannot be inverted.
pub fn joint_space_terms(
    model: &Model,
    data: &mut Data,
    pose: &Pose,
    twist: &Twist,
) -> Result<JointSpaceTerms> {
    update_position(model, data, pose);
    let lu = factor_jacobian(data)?;
    joint_space_terms_factored(model, data, &lu, twist)
}

/// [`joint_space_terms`] at the position stage already in `data`, with `J`'s factors `lu`
/// there ([`crate::kinematics::factor_jacobian`]): for callers that factored `J` for their own
/// solves (the twist from the leg rates). Leaves the velocity stage at `twist` in `data`.
pub fn joint_space_terms_factored(
    model: &Model,
    data: &mut Data,
    lu: &Lu6,
    twist: &Twist,
) -> Result<JointSpaceTerms> {
    joint_space_terms_inverted(model, data, &lu.inverse(), twist)
}

/// [`joint_space_terms`] at the position stage already in `data`, with `J^-1` there, `j_inv`
/// (from [`crate::kinematics::factor_and_invert_jacobian`]: the one forward kinematics' condition
/// bound computed at that pose, or [`Lu6::inverse`]). Refused with [`crate::Error::Singular`]
/// if `j_inv` is not finite. Leaves the velocity stage at `twist` in `data`.
pub(crate) fn joint_space_terms_inverted(
    model: &Model,
    data: &mut Data,
    j_inv: &Matrix6<f64>,
    twist: &Twist,
) -> Result<JointSpaceTerms> {
    // The mass matrix and gravity need the position stage only.
    let m_x = task_mass_matrix(model, data);
    let b_g = gravity_wrench(model, data, &model.gravity_base);
    update_velocity_stage(data, twist);
    let b_v = velocity_wrench(model, data);
    let j_inv = *j_inv;
    if !j_inv
        .as_slice()
        .iter()
        .fold(true, |ok, v| ok & v.is_finite())
    {
        return Err(crate::Error::Singular {
            condition: f64::INFINITY,
            limit: f64::INFINITY,
        });
    }
    let j_inv_t = j_inv.transpose();
    let mass_kg = j_inv_t * m_x * j_inv;
    let jdot_twist = leg_accelerations(data, &TwistRate::zeros());
    let velocity_n = j_inv_t * (b_v - m_x * (j_inv * jdot_twist));
    let gravity_n = j_inv_t * b_g;
    Ok(JointSpaceTerms {
        mass_kg: (mass_kg + mass_kg.transpose()) * 0.5,
        velocity_n,
        gravity_n,
    })
}

/// Kinetic and potential energy of the platform and legs at a pose and twist. Leaves the
/// velocity stage in `data`.
pub fn energy(model: &Model, data: &mut Data, pose: &Pose, twist: &Twist) -> Energy {
    update_velocity(model, data, pose, twist);
    let g = model.gravity_base;
    let rod = &model.rod;
    let cyl = &model.cylinder;
    let rot = pose.rotation;
    let c = rot * model.platform_com_platform;
    let v = linear(twist);
    let w = angular(twist);
    let v_c = v + w.cross(&c);
    let inertia_base = rot.matrix() * model.platform_inertia_platform * rot.matrix().transpose();
    let mut kinetic =
        0.5 * model.platform_mass_kg * v_c.norm_squared() + 0.5 * w.dot(&(inertia_base * w));
    let mut potential = -model.platform_mass_kg * g.dot(&(pose.position_base + c));
    for i in 0..6 {
        let n = data.unit_vectors_base[i];
        let l = data.leg_lengths_m[i];
        let wl = data.leg_angular_velocities_base[i];
        let b = model.base_joints_base[i];
        let s_rod = l - rod.com_from_joint_m;
        let v_cyl = wl.cross(&n) * cyl.com_from_joint_m;
        let v_rod = n * data.leg_rates_m_s[i] + wl.cross(&n) * s_rod;
        kinetic += 0.5 * cyl.mass_kg * v_cyl.norm_squared()
            + 0.5 * rod.mass_kg * v_rod.norm_squared()
            + 0.5 * (rod.inertia_transverse + cyl.inertia_transverse) * wl.norm_squared();
        potential -= cyl.mass_kg * g.dot(&(b + n * cyl.com_from_joint_m))
            + rod.mass_kg * g.dot(&(b + n * s_rod));
    }
    Energy {
        kinetic_j: kinetic,
        potential_j: potential,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::update_position;

    /// The reference platform.
    fn reference() -> Model {
        crate::platform_file::model_from_toml(include_str!("../../../presets/reference.toml"))
            .unwrap()
    }

    /// The `k`-th of a sweep of poses around the reference platform's workspace.
    fn swept_pose(k: usize) -> Pose {
        let t = k as f64 * 0.37;
        Pose::from_euler_zxz(
            [
                0.1 * t.sin(),
                0.1 * (1.3 * t).cos(),
                1.6 + 0.2 * (0.7 * t).sin(),
            ],
            [0.4 * t.sin(), 0.15 * (0.9 * t).cos(), -0.3 * t.cos()],
        )
    }

    /// `M_x` by columns: the required wrench of each unit twist rate at zero velocity and
    /// without gravity (the method the closed form replaced).
    fn task_mass_matrix_by_columns(model: &Model, pose: &Pose) -> Matrix6<f64> {
        let mut data = model.data();
        update_velocity(model, &mut data, pose, &Twist::zeros());
        let mut m = Matrix6::zeros();
        for k in 0..6 {
            let mut e = TwistRate::zeros();
            e[k] = 1.0;
            m.set_column(k, &required_wrench(model, &data, &e, &Vector3::zeros()));
        }
        m
    }

    #[test]
    fn the_velocity_wrench_is_the_required_wrench_at_zero_twist_rate_without_gravity() {
        let model = reference();
        let mut data = model.data();
        for k in 0..100 {
            let t = k as f64 * 0.61;
            let pose = swept_pose(k);
            let twist = Twist::from_fn(|i, _| (t * (1.0 + 0.3 * i as f64)).sin() * 0.5);
            update_velocity(&model, &mut data, &pose, &twist);
            let fast = velocity_wrench(&model, &data);
            let full = required_wrench(&model, &data, &TwistRate::zeros(), &Vector3::zeros());
            for (x, y) in fast.iter().zip(full.iter()) {
                assert!(
                    x.to_bits() == y.to_bits() || (*x == 0.0 && *y == 0.0),
                    "{k}: {x} {y}"
                );
            }
        }
    }

    #[test]
    fn skew_products_equal_the_full_products_with_the_cross_matrix() {
        // Entries of many signs and magnitudes, some exactly zero (the platform's diagonal L).
        for k in 0..200 {
            let t = k as f64 * 0.731;
            let a = Matrix3::from_fn(|i, j| {
                let v = (t * (1.0 + i as f64) + 0.37 * j as f64).sin() * 10f64.powi(k % 7 - 3);
                if (i + j + k as usize).is_multiple_of(5) {
                    0.0
                } else {
                    v
                }
            });
            let r = Vector3::new((1.1 * t).cos(), -(0.3 * t).sin(), 0.2 * (2.0 * t).cos());
            let rx = r.cross_matrix();
            // The same values; an exact zero may differ in sign only.
            assert_eq!(skew_right(&a, &r), a * rx, "A [r]x, case {k}");
            assert_eq!(skew_left(&r, &a), rx * a, "[r]x A, case {k}");
            for (x, y) in skew_right(&a, &r).iter().zip((a * rx).iter()) {
                assert!(x.to_bits() == y.to_bits() || *x == 0.0, "case {k}: {x} {y}");
            }
            for (x, y) in skew_left(&r, &a).iter().zip((rx * a).iter()) {
                assert!(x.to_bits() == y.to_bits() || *x == 0.0, "case {k}: {x} {y}");
            }
        }
    }

    #[test]
    fn closed_form_mass_matrix_matches_the_columns_of_the_required_wrench() {
        let model = reference();
        let mut data = model.data();
        for k in 0..50 {
            let pose = swept_pose(k);
            update_position(&model, &mut data, &pose);
            let fast = task_mass_matrix(&model, &data);
            let slow = task_mass_matrix_by_columns(&model, &pose);
            let err = (fast - slow).amax();
            assert!(err < 1e-9 * slow.amax(), "pose {k}: {err}");
        }
    }
}
