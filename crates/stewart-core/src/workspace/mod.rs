//! Where the platform may go: the machine's limits checked at a pose, along a move, and as
//! how far it can travel (docs/workspace.md).
//!
//! Model/Data as elsewhere: [`Reach`] holds what the checks need once (the platform file's
//! `[limits]`, each leg's direction at home at both joints), built from a [`crate::Model`]; the checks
//! take `(&Model, &Reach, &mut Data, inputs)` and allocate nothing.
//!
//! The checks, each optional in the platform file except the stroke:
//! - stroke: every leg within `[legs.min_length, legs.max_length]`;
//! - joint angles: each leg's angle from its home direction at the base joint (in B) and at the
//!   platform joint (in P) within the joint's cone (`limits.*_joint_max_angle`);
//! - leg-leg distance: the smallest distance between two legs' axes (the segments between their
//!   joint centres) at least `limits.leg_min_distance` (capsules of that diameter);
//! - condition number of the scaled Jacobian at most `limits.max_condition`;
//! - along a move also leg speed (`limits.max_leg_speed`) and axial leg force from the inverse
//!   dynamics with leg inertia (`limits.max_leg_force`).
//!
//! Poses and moves are of the platform origin in B, or (`*_in`, with [`crate::frames::Frames`])
//! of the tool frame T in the work frame W, mapped to the platform's by the frames' maps.

mod checks;
mod moves;
mod segment;

pub use checks::{
    check_pose, joints_and_legs_clear, joints_and_legs_clear_remembered, Check, Clearance, Layer,
    PoseReport, Reach, CHECKS,
};
pub use moves::{
    max_travel, max_travel_in, move_sample, validate_move, validate_move_in, MoveReport, MoveSample,
};
pub use segment::segment_distance;
