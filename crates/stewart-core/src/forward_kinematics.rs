//! Forward kinematics: the pose from six measured leg lengths, by Newton-Raphson.

use crate::data::Data;
use crate::error::{Error, Result};
use crate::kinematics::{condition_bound, condition_bound_afresh, update_position, Lu6};
use crate::model::Model;
use crate::pose::{PerLeg, Pose};
use nalgebra::{Matrix3, Rotation3};

/// Settings of [`forward_kinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkSettings {
    /// Converged when every leg-length residual is at most this, m.
    pub tolerance_m: f64,
    /// Most Newton iterations before [`Error::NoConvergence`].
    pub max_iterations: u32,
    /// Largest accepted condition number of the scaled Jacobian at the solution, checked on
    /// the upper bound [`condition_bound`] (`kappa_F >= kappa_2`; one 6x6 LU and the inverse
    /// from it, about 0.1-0.2 us): above it, [`Error::Singular`]. Never weaker than the same
    /// limit on the exact 2-norm value ([`crate::kinematics::condition_number`]); stricter by
    /// at most 6, by 1.35-1.54 near a singularity of the reference platform. Infinite to skip
    /// the check.
    pub condition_limit: f64,
}

impl Default for FkSettings {
    fn default() -> Self {
        Self {
            tolerance_m: 1e-10,
            max_iterations: 30,
            condition_limit: 1e4,
        }
    }
}

/// The outcome of a converged [`forward_kinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkSolution {
    /// The pose whose leg lengths match the measured ones.
    pub pose: Pose,
    /// Newton iterations spent (0 when the guess already matched).
    pub iterations: u32,
    /// Largest leg-length residual at the solution, m.
    pub residual_m: f64,
    /// Upper bound of the scaled Jacobian's 2-norm condition number at the solution,
    /// [`condition_bound`] (NaN when the check is off).
    pub condition: f64,
}

/// Pose of the platform from leg lengths (m), by Newton-Raphson from `guess` (the last pose on
/// a real machine: a warm start).
///
/// Each step solves `J dq = l_measured - l(q)` for a twist-like increment and applies it on
/// SO(3) (`R <- exp(d omega) R`), so no Euler angle is involved and the iteration is free of the
/// ZXZ singularity. Converges quadratically inside the workspace. Errors: non-finite or
/// non-positive lengths ([`Error::InvalidInput`]); a singular Jacobian on the way or at the
/// solution ([`Error::Singular`]); no convergence within the iteration budget or divergence
/// ([`Error::NoConvergence`]). On return `data` holds the position stage at the solution.
pub fn forward_kinematics(
    model: &Model,
    data: &mut Data,
    leg_lengths_m: &PerLeg,
    guess: &Pose,
    settings: &FkSettings,
) -> Result<FkSolution> {
    if !leg_lengths_m
        .as_slice()
        .iter()
        .all(|l| l.is_finite() && *l > 0.0)
    {
        return Err(Error::InvalidInput {
            what: "leg_lengths",
            rule: "must be finite and > 0",
        });
    }
    if !guess.is_finite() {
        return Err(Error::InvalidInput {
            what: "guess",
            rule: "must be finite",
        });
    }
    let mut pose = *guess;
    let mut residual = f64::INFINITY;
    // Steps are capped so that a far guess cannot throw the iteration across the workspace.
    let max_step =
        0.5 * (model.max_length_m - model.min_length_m).max(model.characteristic_length_m);
    for iteration in 0..=settings.max_iterations {
        update_position(model, data, &pose);
        let err = leg_lengths_m - data.leg_lengths_m;
        residual = err.amax();
        if !residual.is_finite() {
            break;
        }
        if residual <= settings.tolerance_m {
            let mut condition = f64::NAN;
            if settings.condition_limit.is_finite() {
                // From the Jacobian's factors, kept in `data` with the inverse the bound
                // computes, for the solves at this pose (the estimators', at the next sample).
                // Not looked up first: in the loop the solution is a new pose every sample (a
                // lookup would find the same factors).
                condition = condition_bound_afresh(model, data);
                if !(condition <= settings.condition_limit) {
                    return Err(Error::Singular {
                        condition,
                        limit: settings.condition_limit,
                    });
                }
            }
            return Ok(FkSolution {
                pose,
                iterations: iteration,
                residual_m: residual,
                condition,
            });
        }
        if iteration == settings.max_iterations {
            break;
        }
        let singular = |data: &Data| Error::Singular {
            condition: condition_bound(model, data),
            limit: settings.condition_limit,
        };
        let mut step = match Lu6::new(&data.jacobian) {
            Some(lu) => lu.solve_finite(&err).map_err(|_| singular(data))?,
            None => return Err(singular(data)),
        };
        let size = step.fixed_rows::<3>(0).norm()
            + step.fixed_rows::<3>(3).norm() * model.characteristic_length_m;
        if size > max_step {
            step *= max_step / size;
        }
        pose = pose.integrated(&step, 1.0);
        pose.rotation = orthonormalized(&pose.rotation);
    }
    Err(Error::NoConvergence {
        iterations: settings.max_iterations,
        residual_m: residual,
    })
}

/// `R` made orthonormal again after `exp(d omega) R` rounded: one step of the Newton (Björck)
/// iteration to the polar factor, `R (3 I - R^T R) / 2`, which squares the distance from
/// orthonormality (1e-16 -> rounding). Replaces nalgebra's `renormalize` (a quaternion and an
/// iterative fit, about twice the cost of a Newton step's solve); the poses agree to rounding.
pub(crate) fn orthonormalized(r: &Rotation3<f64>) -> Rotation3<f64> {
    let m = r.matrix();
    let e = m.transpose() * m;
    Rotation3::from_matrix_unchecked(m * (Matrix3::identity() * 1.5 - e * 0.5))
}
