//! Calibration from free motion: each leg's friction, current offset and torque-constant
//! factor, and the payload's mass and centre of mass, by linear least squares.
//!
//! Per leg i and sample, the drive's balance (equation 28 with the unknowns):
//!
//! ```text
//! F_i i = g_i (f_i + m_r l_ddot_i) + g_i F_c,i tanh(l_dot_i / v_s) + g_i b_i l_dot_i
//!         + F_i o_i + [J^-T W_payload]_i
//! ```
//!
//! with `F_i` the nominal force per ampere, `f` the nominal mechanism's drive forces (inverse
//! dynamics) for the measured motion, `g_i = 1 / s_i` the inverse of the leg's torque-constant
//! factor, `o_i` its current offset, and the payload wrench linear in `(dm, dm c)` (its
//! rotational inertia is neglected, and it enters unscaled by `g_i`, an error of second order).
//! That is linear in 28 unknowns: four per leg and four for the payload.
//! Motion is taken from the samples as the estimator takes it (centred differences of
//! positions against the mean of two period-averaged currents, or the drives' velocities).

use crate::error::{Error, Result};
use crate::forward_kinematics::{forward_kinematics, FkSettings};
use crate::kinematics::{
    leg_accelerations, solve, solve_transpose, update_position, update_velocity,
};
use crate::model::Model;
use crate::params::{CalibrationParams, ModelParams};
use crate::pose::{angular, linear, six, PerLeg, Pose, TwistRate, Wrench};
use nalgebra::{DMatrix, DVector, Vector3};

/// Number of identified parameters: 4 per leg and 4 for the payload.
pub const PARAMETERS: usize = 28;

/// Names of the 28 parameters, in order (for reports and refusals).
pub const PARAMETER_NAMES: [&str; PARAMETERS] = [
    "calibration.torque_constant_scale[1]",
    "calibration.coulomb_friction[1]",
    "calibration.viscous_friction[1]",
    "calibration.current_offset[1]",
    "calibration.torque_constant_scale[2]",
    "calibration.coulomb_friction[2]",
    "calibration.viscous_friction[2]",
    "calibration.current_offset[2]",
    "calibration.torque_constant_scale[3]",
    "calibration.coulomb_friction[3]",
    "calibration.viscous_friction[3]",
    "calibration.current_offset[3]",
    "calibration.torque_constant_scale[4]",
    "calibration.coulomb_friction[4]",
    "calibration.viscous_friction[4]",
    "calibration.current_offset[4]",
    "calibration.torque_constant_scale[5]",
    "calibration.coulomb_friction[5]",
    "calibration.viscous_friction[5]",
    "calibration.current_offset[5]",
    "calibration.torque_constant_scale[6]",
    "calibration.coulomb_friction[6]",
    "calibration.viscous_friction[6]",
    "calibration.current_offset[6]",
    "payload_mass",
    "payload_com_x",
    "payload_com_y",
    "payload_com_z",
];

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// Per-leg drive parameters.
    pub calibration: CalibrationParams,
    /// Payload mass added to the platform, kg.
    pub payload_mass_kg: f64,
    /// Payload CoM in the platform frame, m (zero when the mass is below 0.5 kg).
    pub payload_com_platform_m: [f64; 3],
    /// One standard deviation of each parameter in its own unit, in [`PARAMETER_NAMES`] order.
    pub std: Vec<f64>,
    /// RMS of the current residual, A.
    pub rms_residual_a: f64,
    /// Fraction of the current's variance explained.
    pub r_squared: f64,
    /// Samples used.
    pub samples: usize,
    /// Condition number of the column-scaled normal matrix.
    pub condition: f64,
}

/// Identifies the parameters from a contact-free recording (see the module doc). Refused when
/// the recording does not excite them: fewer than 200 samples, a leg that never moves both ways
/// faster than 20 times the friction smoothing speed, or a normal matrix whose condition number
/// exceeds 1e10 (the error's field names the least excited parameter).
pub fn identify(
    model: &Model,
    time_s: &[f64],
    leg_lengths_m: &[PerLeg],
    currents_a: &[PerLeg],
    leg_rates_m_s: Option<&[PerLeg]>,
) -> Result<Identification> {
    let n = time_s.len();
    if n < 200
        || leg_lengths_m.len() != n
        || currents_a.len() != n
        || leg_rates_m_s.is_some_and(|r| r.len() != n)
    {
        return Err(Error::InvalidInput {
            what: "recording",
            rule: "needs at least 200 samples and one row of each column per sample",
        });
    }
    if (1..n).any(|k| !(time_s[k] > time_s[k - 1])) {
        return Err(Error::InvalidInput {
            what: "time",
            rule: "must increase strictly",
        });
    }
    let act = model.actuator();
    let fpa = crate::actuator::force_per_amp(act);
    let m_r = crate::actuator::reflected_inertia_kg(act);
    let vs = act
        .friction_smoothing_velocity
        .unwrap_or(crate::params::ActuatorParams::DEFAULT_FRICTION_SMOOTHING_VELOCITY);
    let mut data = model.data();
    let fk = FkSettings {
        condition_limit: f64::INFINITY,
        ..FkSettings::default()
    };
    let mut poses = Vec::with_capacity(n);
    let mut last = model.home;
    for l in leg_lengths_m {
        last = forward_kinematics(model, &mut data, l, &last, &fk)?.pose;
        poses.push(last);
    }
    let mut regressors: Vec<(usize, [f64; PARAMETERS], f64)> = Vec::with_capacity(6 * n);
    let (mut vmin, mut vmax) = (
        PerLeg::repeat(f64::INFINITY),
        PerLeg::repeat(f64::NEG_INFINITY),
    );
    let g = model.gravity_base;
    for k in 2..n {
        let (l_dot, l_ddot, pose, current) = match leg_rates_m_s {
            Some(r) => {
                let dt = time_s[k] - time_s[k - 1];
                let p = Pose::new(
                    (poses[k].position_base + poses[k - 1].position_base) * 0.5,
                    poses[k].rotation,
                );
                (
                    (leg_lengths_m[k] - leg_lengths_m[k - 1]) / dt,
                    (r[k] - r[k - 1]) / dt,
                    p,
                    currents_a[k],
                )
            }
            None => {
                let (h1, h2) = (time_s[k - 1] - time_s[k - 2], time_s[k] - time_s[k - 1]);
                let (l0, l1, l2) = (leg_lengths_m[k - 2], leg_lengths_m[k - 1], leg_lengths_m[k]);
                (
                    (l2 - l0) / (h1 + h2),
                    ((l2 - l1) / h2 - (l1 - l0) / h1) * (2.0 / (h1 + h2)),
                    poses[k - 1],
                    (currents_a[k] * h2 + currents_a[k - 1] * h1) / (h1 + h2),
                )
            }
        };
        update_position(model, &mut data, &pose);
        let twist = solve(&data.jacobian, &l_dot)?;
        update_velocity(model, &mut data, &pose, &twist);
        let jdot = leg_accelerations(&data, &TwistRate::zeros());
        let rate = solve(&data.jacobian, &(l_ddot - jdot))?;
        let f_nom = crate::dynamics::inverse_dynamics(
            model,
            &mut data,
            &pose,
            &twist,
            &rate,
            &Wrench::zeros(),
        )?;
        // Payload regressor columns (wrench the legs must add), then in leg space.
        let a_p = linear(&rate);
        let alpha = angular(&rate);
        let w = angular(&twist);
        let mut pay = [PerLeg::zeros(); 4];
        let cols: [Wrench; 4] = core::array::from_fn(|j| {
            if j == 0 {
                six(&(a_p - g), &Vector3::zeros())
            } else {
                let e = pose.rotation * Vector3::ith(j - 1, 1.0);
                six(
                    &(alpha.cross(&e) + w.cross(&w.cross(&e))),
                    &e.cross(&(a_p - g)),
                )
            }
        });
        for j in 0..4 {
            pay[j] = solve_transpose(&data.jacobian, &cols[j])?;
        }
        for i in 0..6 {
            let mut row = [0.0; PARAMETERS];
            row[4 * i] = f_nom[i] + m_r * l_ddot[i];
            row[4 * i + 1] = libm::tanh(l_dot[i] / vs);
            row[4 * i + 2] = l_dot[i];
            row[4 * i + 3] = 1.0;
            for j in 0..4 {
                row[24 + j] = pay[j][i];
            }
            regressors.push((i, row, fpa * current[i]));
            vmin[i] = vmin[i].min(l_dot[i]);
            vmax[i] = vmax[i].max(l_dot[i]);
        }
    }
    for i in 0..6 {
        if !(vmin[i] < -20.0 * vs && vmax[i] > 20.0 * vs) {
            return Err(Error::InvalidLegParameter {
                field: "recording",
                leg: i + 1,
                rule: "the leg must move both ways faster than 20 times friction_smoothing_velocity to identify its friction",
            });
        }
    }
    // The payload's force is scaled by each leg's g_i too (a bilinear term): solve the linear
    // problem with the payload columns scaled by the last estimate of g, a few times.
    let mut gains = [1.0; 6];
    let mut solved = None;
    for _ in 0..4 {
        let s = solve_normal(&regressors, &gains)?;
        for (i, g) in gains.iter_mut().enumerate() {
            *g = s.theta[4 * i];
        }
        solved = Some(s);
    }
    let Normal {
        theta,
        cov_scaled,
        ss,
        ss_tot,
        rows,
        condition,
    } = solved.ok_or(Error::InvalidInput {
        what: "recording",
        rule: "no samples",
    })?;
    let sigma2 = ss / (rows - PARAMETERS) as f64;
    let std_theta: Vec<f64> = (0..PARAMETERS)
        .map(|k| (sigma2 * cov_scaled[(k, k)]).max(0.0).sqrt())
        .collect();
    let mut cal = CalibrationParams::default();
    let mut std = vec![0.0; PARAMETERS];
    for i in 0..6 {
        let gi = theta[4 * i];
        cal.torque_constant_scale[i] = 1.0 / gi;
        cal.coulomb_friction[i] = theta[4 * i + 1] / gi;
        cal.viscous_friction[i] = theta[4 * i + 2] / gi;
        cal.current_offset[i] = theta[4 * i + 3] / fpa;
        std[4 * i] = std_theta[4 * i] / (gi * gi);
        std[4 * i + 1] = std_theta[4 * i + 1] / gi;
        std[4 * i + 2] = std_theta[4 * i + 2] / gi;
        std[4 * i + 3] = std_theta[4 * i + 3] / fpa;
    }
    let dm = theta[24];
    std[24] = std_theta[24];
    let mut com = [0.0; 3];
    for j in 0..3 {
        if dm.abs() > 0.5 {
            com[j] = theta[25 + j] / dm;
            std[25 + j] = std_theta[25 + j] / dm.abs();
        } else {
            std[25 + j] = f64::INFINITY;
        }
    }
    Ok(Identification {
        calibration: cal,
        payload_mass_kg: dm,
        payload_com_platform_m: com,
        std,
        rms_residual_a: (ss / rows as f64).sqrt() / fpa,
        r_squared: if ss_tot > 0.0 { 1.0 - ss / ss_tot } else { 0.0 },
        samples: rows / 6,
        condition,
    })
}

/// A solved normal-equation system.
struct Normal {
    theta: DVector<f64>,
    cov_scaled: DMatrix<f64>,
    ss: f64,
    ss_tot: f64,
    rows: usize,
    condition: f64,
}

/// Least squares over the stacked rows, the payload columns of leg i scaled by `gains[i]`.
fn solve_normal(
    regressors: &[(usize, [f64; PARAMETERS], f64)],
    gains: &[f64; 6],
) -> Result<Normal> {
    let mut ata = DMatrix::<f64>::zeros(PARAMETERS, PARAMETERS);
    let mut aty = DVector::<f64>::zeros(PARAMETERS);
    let (mut yy, mut ysum) = (0.0, 0.0);
    for (i, row, y) in regressors {
        let mut row = *row;
        for v in row.iter_mut().skip(24) {
            *v *= gains[*i];
        }
        for a in 0..PARAMETERS {
            if row[a] == 0.0 {
                continue;
            }
            aty[a] += row[a] * y;
            for b in 0..PARAMETERS {
                ata[(a, b)] += row[a] * row[b];
            }
        }
        yy += y * y;
        ysum += y;
    }
    let rows = regressors.len();
    let d = DVector::from_fn(PARAMETERS, |k, _| 1.0 / ata[(k, k)].max(1e-300).sqrt());
    let b = DMatrix::from_fn(PARAMETERS, PARAMETERS, |r, c| ata[(r, c)] * d[r] * d[c]);
    let eig = b.clone().symmetric_eigen();
    let (mut imin, mut emin, mut emax) = (0, f64::INFINITY, 0.0f64);
    for (k, &e) in eig.eigenvalues.iter().enumerate() {
        if e < emin {
            emin = e;
            imin = k;
        }
        emax = emax.max(e);
    }
    let condition = emax / emin.max(1e-300);
    if !(condition < 1e10) {
        let v = eig.eigenvectors.column(imin);
        let worst = (0..PARAMETERS)
            .max_by(|&a, &c| v[a].abs().total_cmp(&v[c].abs()))
            .unwrap_or(0);
        return Err(Error::InvalidParameter {
            field: PARAMETER_NAMES[worst],
            value: condition,
            rule: "is not excited by the recording (normal matrix condition, the value, above 1e10); move the platform more: all axes, both ways, several poses",
        });
    }
    let b_inv = b.try_inverse().ok_or(Error::Singular {
        condition,
        limit: 1e10,
    })?;
    let cov_scaled = DMatrix::from_fn(PARAMETERS, PARAMETERS, |r, c| b_inv[(r, c)] * d[r] * d[c]);
    let theta = &cov_scaled * &aty;
    let ss = (yy - 2.0 * theta.dot(&aty) + (theta.transpose() * &ata * &theta)[(0, 0)]).max(0.0);
    let ss_tot = yy - ysum * ysum / rows as f64;
    Ok(Normal {
        theta,
        cov_scaled,
        ss,
        ss_tot,
        rows,
        condition,
    })
}

/// The platform's parameters with an identification applied: payload added to the platform's
/// mass and CoM (its inertia unchanged), and the per-leg calibration set.
pub fn calibrated_params(nominal: &ModelParams, id: &Identification) -> ModelParams {
    let mut p = nominal.clone();
    let m0 = p.platform.mass;
    let m1 = m0 + id.payload_mass_kg;
    for j in 0..3 {
        p.platform.com[j] =
            (m0 * p.platform.com[j] + id.payload_mass_kg * id.payload_com_platform_m[j]) / m1;
    }
    p.platform.mass = m1;
    p.calibration = Some(id.calibration);
    p
}
