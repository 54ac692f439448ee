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
//! - [`actuator`]: the nominal motor and ball screw (eqs. 21-30); each leg's drive with its
//!   friction (eq. 28) is [`Model::leg_motor_current`].
//! - [`controller`]: the compliance controller: the paper's estimator (eqs. 28-37) and the
//!   admittance (eqs. 38-41), allocation-free per sample.
//! - `config` (feature `config`): the controller's configuration, what a machine's controller
//!   is set up with (`ControllerConfig` and its JSON sections).
//! - `sim` (feature `sim`): the simulated machine (plant, drives, sensors) and scenarios.
//! - [`cia402`]: the drive layer, servo drives with the CiA 402 profile (state machine, units,
//!   process images, the master; a simulated drive under feature `sim`).
//!
//! Conventions: SI units; base frame B (z up, at the base joint plane), platform frame P; twists
//! `[v; omega]` and wrenches `[force; moment about the platform origin]` in B. Per-sample
//! functions take `(&Model, &mut Data, inputs)` and never allocate. Without the default `std`
//! feature the crate is `no_std`.
//!
//! ```
//! use stewart_core::dynamics::inverse_dynamics;
//! use stewart_core::forward_kinematics::{forward_kinematics, FkSettings};
//! use stewart_core::kinematics::update_position;
//! use stewart_core::{Pose, Twist, TwistRate, Wrench};
//!
//! let text = include_str!("../../../presets/reference.toml");
//! let model = stewart_core::platform_file::model_from_toml(text)?;
//! let mut data = model.data();
//! let pose = Pose::from_euler_zxz([0.05, 0.0, 1.65], [0.0, 0.05, 0.0]);
//! update_position(&model, &mut data, &pose);           // inverse kinematics + Jacobian
//! let lengths = data.leg_lengths_m;
//! let sol = forward_kinematics(&model, &mut data, &lengths, &model.home, &FkSettings::default())?;
//! assert!((sol.pose.position_base - pose.position_base).amax() < 1e-9);
//! let push = Wrench::new(100.0, 0.0, 0.0, 0.0, 0.0, 0.0); // N, N m, base frame
//! let f = inverse_dynamics(&model, &mut data, &pose, &Twist::zeros(), &TwistRate::zeros(), &push)?;
//! assert!(f.iter().all(|&fi| fi > 0.0));                 // every leg holds the platform up
//! # Ok::<(), stewart_core::Error>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]
// `!(x <= limit)` is how this crate refuses NaN along with values over a limit.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod actuator;
#[cfg(feature = "std")]
pub mod calibration;
pub mod cia402;
#[cfg(feature = "config")]
pub mod config;
pub mod controller;
pub mod data;
pub mod dynamics;
pub mod error;
pub mod forward_kinematics;
pub mod frames;
#[cfg(all(test, feature = "toml"))]
mod inverse_memo_tests;
pub mod kinematics;
pub mod model;
pub mod orientation;
pub mod params;
#[cfg(feature = "toml")]
pub mod platform_file;
pub mod pose;
#[cfg(feature = "std")]
pub mod recording;
#[cfg(feature = "sim")]
pub mod sim;
#[cfg(feature = "std")]
pub mod timing;
pub mod workspace;

pub use data::Data;
pub use error::{Error, Result};
pub use model::Model;
pub use params::ModelParams;
pub use pose::{PerLeg, Pose, Twist, TwistRate, Wrench};
