//! `stewart-core`: the model and controller of a Stewart platform (6-UPS parallel robot driven
//! by electric cylinders), after Ni et al. 2022, "Compliance control strategy of parallel robot
//! based on external force estimation".
//!
//! Layout (one concept per module):
//! - [`params`]: plain parameters of a platform file; [`model`]: the validated [`Model`];
//!   [`data`]: the mutable workspace [`Data`].
//! - [`orientation`]: ZXZ Euler angles (eq. 1), the rate map E (eq. 4), quaternions.
//! - [`kinematics`]: inverse kinematics, Jacobian, leg rates and accelerations (eqs. 2-6, 20);
//!   [`forward_kinematics`]: pose from leg lengths.
//! - [`dynamics`]: inverse and forward dynamics with leg inertia (eqs. 7-17, 28).
//! - [`actuator`]: motor, ball screw and friction (eqs. 21-30).
//!
//! Conventions: SI units; base frame B (z up, at the base joint plane), platform frame P; twists
//! `[v; omega]` and wrenches `[force; moment about the platform origin]` in B. Per-sample
//! functions take `(&Model, &mut Data, inputs)` and never allocate. Without the default `std`
//! feature the crate is `no_std`.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]
// `!(x <= limit)` is how this crate refuses NaN along with values over a limit.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod actuator;
pub mod data;
pub mod dynamics;
pub mod error;
pub mod forward_kinematics;
pub mod kinematics;
pub mod model;
pub mod orientation;
pub mod params;
#[cfg(feature = "toml")]
pub mod platform_file;
pub mod pose;

pub use data::Data;
pub use error::{Error, Result};
pub use model::Model;
pub use params::ModelParams;
pub use pose::{PerLeg, Pose, Twist, TwistRate, Wrench};
