//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `stewart-core`.
///
/// Each variant carries what a user needs to fix the cause: the parameter's dotted name as it
/// appears in a platform file, the value, and the rule it broke; or the leg and the measure that
/// made a computation fail. Functions that run per sample return these by value: no allocation.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A model or controller parameter breaks a rule.
    #[error("invalid parameter `{field}` = {}: {rule}", shown(*.value))]
    InvalidParameter {
        /// Dotted name of the parameter, as in the platform file (`legs.rod.mass`).
        field: &'static str,
        /// The offending value (SI units, as given).
        value: f64,
        /// The rule it breaks, in words.
        rule: &'static str,
    },
    /// A per-leg parameter breaks a rule.
    #[error("invalid parameter `{field}` of leg {leg}: {rule}")]
    InvalidLegParameter {
        /// Dotted name of the parameter (`base.joints`).
        field: &'static str,
        /// Leg number, 1-based as in the paper.
        leg: usize,
        /// The rule it breaks, in words.
        rule: &'static str,
    },
    /// A per-leg parameter's value breaks a rule (a calibration's, one value per leg).
    #[error("invalid parameter `{field}` of leg {leg} = {}: {rule}", shown(*.value))]
    InvalidLegValue {
        /// Dotted name of the parameter, as in the platform file (`calibration.coulomb_friction`).
        field: &'static str,
        /// Leg number, 1-based as in the paper.
        leg: usize,
        /// The offending value (SI units, as given).
        value: f64,
        /// The rule it breaks, in words.
        rule: &'static str,
    },
    /// An input to a computation is not finite or out of its domain.
    #[error("invalid input `{what}`: {rule}")]
    InvalidInput {
        /// Which input (`pose.position`, `leg_lengths`, ...).
        what: &'static str,
        /// What was wrong with it.
        rule: &'static str,
    },
    /// The configuration is (nearly) singular: the leg Jacobian cannot be trusted.
    #[error("singular configuration: condition number {condition:.3e} exceeds {limit:.3e}")]
    Singular {
        /// Condition number of the (scaled) leg Jacobian, dimensionless.
        condition: f64,
        /// The bound it exceeds.
        limit: f64,
    },
    /// The ZXZ Euler-rate map E is singular (theta near 0 or pi), so Euler rates are undefined.
    #[error("ZXZ Euler rates undefined: |sin(theta)| = {sin_theta:.3e} is below {limit:.3e} (theta = 0 is the home orientation; use angular velocity instead)")]
    EulerSingular {
        /// |sin(theta)|, dimensionless.
        sin_theta: f64,
        /// Smallest |sin(theta)| accepted.
        limit: f64,
    },
    /// Forward kinematics did not converge.
    #[error("forward kinematics did not converge in {iterations} iterations: leg length residual {residual_m:.3e} m")]
    NoConvergence {
        /// Iterations spent.
        iterations: u32,
        /// Largest leg-length residual left, m.
        residual_m: f64,
    },
    /// A platform file could not be read (syntax, a missing or unknown field, a wrong type).
    #[cfg(feature = "toml")]
    #[error("platform file: `{path}`: {message}")]
    File {
        /// Dotted path of the field where reading failed (empty at the top level).
        path: std::string::String,
        /// What the reader said.
        message: std::string::String,
    },
}

/// Result type of the crate.
pub type Result<T> = core::result::Result<T, Error>;

/// A parameter's value as an error shows it: `inf` for the largest float, which is how a
/// scenario's `inf` ("no limit") reaches the core through JSON.
fn shown(value: f64) -> ShownValue {
    ShownValue(value)
}

/// See [`shown`].
struct ShownValue(f64);

impl core::fmt::Display for ShownValue {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.0 >= f64::MAX {
            f.write_str("inf")
        } else if self.0 <= f64::MIN {
            f.write_str("-inf")
        } else {
            write!(f, "{}", self.0)
        }
    }
}
