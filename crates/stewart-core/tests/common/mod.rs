//! Shared helpers of the integration tests: the reference platform and random states inside its
//! workspace.
#![allow(dead_code)]

use nalgebra::{Rotation3, Vector3, Vector6};
use proptest::prelude::*;
use stewart_core::kinematics::update_position;
use stewart_core::platform_file::model_from_toml;
use stewart_core::{Model, Pose};

pub const REFERENCE_TOML: &str = include_str!("../../../../presets/reference.toml");

pub fn reference() -> Model {
    model_from_toml(REFERENCE_TOML).expect("reference platform loads")
}

/// A pose near home: |x|, |y| <= 0.2 m, z in [1.4, 1.9] m, tilt up to 0.2 rad about any axis.
pub fn pose_strategy() -> impl Strategy<Value = Pose> {
    (
        -0.2..0.2f64,
        -0.2..0.2f64,
        1.4..1.9f64,
        -0.2..0.2f64,
        -0.2..0.2f64,
        -0.2..0.2f64,
    )
        .prop_map(|(x, y, z, a, b, c)| {
            Pose::new(Vector3::new(x, y, z), Rotation3::new(Vector3::new(a, b, c)))
        })
}

/// A six-vector with components in [-s, s].
pub fn six_strategy(s: f64) -> impl Strategy<Value = Vector6<f64>> {
    proptest::array::uniform6(-s..s).prop_map(Vector6::from)
}

/// Whether all legs of `pose` are within the stroke.
pub fn inside(model: &Model, pose: &Pose) -> bool {
    let mut data = model.data();
    update_position(model, &mut data, pose);
    data.leg_lengths_m
        .iter()
        .all(|&l| l >= model.min_length_m && l <= model.max_length_m)
}
