//! The limits at one pose.

use super::segment::segment_distance;
use crate::kinematics::{condition_number, update_position};
use crate::params::LimitParams;
use crate::{Data, Model, Pose};
use nalgebra::Vector3;

/// One kind of limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Check {
    /// A leg outside its stroke.
    Stroke,
    /// A leg beyond its base joint's cone.
    BaseJointAngle,
    /// A leg beyond its platform joint's cone.
    PlatformJointAngle,
    /// Two legs closer than the smallest distance.
    LegDistance,
    /// The scaled Jacobian's condition number too large (near a singularity).
    Condition,
    /// A leg faster than its drive can go (along a move).
    LegSpeed,
    /// A leg force beyond its drive's (along a move).
    LegForce,
}

/// Every check, in the order of the reports' arrays.
pub const CHECKS: [Check; 7] = [
    Check::Stroke,
    Check::BaseJointAngle,
    Check::PlatformJointAngle,
    Check::LegDistance,
    Check::Condition,
    Check::LegSpeed,
    Check::LegForce,
];

impl Check {
    /// Its name in files and messages.
    pub fn name(&self) -> &'static str {
        match self {
            Check::Stroke => "stroke",
            Check::BaseJointAngle => "base_joint_angle",
            Check::PlatformJointAngle => "platform_joint_angle",
            Check::LegDistance => "leg_distance",
            Check::Condition => "condition",
            Check::LegSpeed => "leg_speed",
            Check::LegForce => "leg_force",
        }
    }

    /// The unit of its value.
    pub fn unit(&self) -> &'static str {
        match self {
            Check::Stroke | Check::LegDistance => "m",
            Check::BaseJointAngle | Check::PlatformJointAngle => "rad",
            Check::Condition => "",
            Check::LegSpeed => "m/s",
            Check::LegForce => "N",
        }
    }

    /// Its index in [`CHECKS`].
    pub fn index(&self) -> usize {
        *self as usize
    }
}

/// Where a limit comes from: the layers are combined as their intersection (the tightest of
/// each), and a refusal names the layer whose limit refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layer {
    /// The platform file's `[limits]`: the machine's hard limits (and the stroke).
    PlatformFile,
    /// A machine file's limits.
    Machine,
    /// A scenario's (`controller.limits`).
    Scenario,
    /// A session's (given at the command line or from the API).
    Session,
}

impl Layer {
    /// Its name in messages.
    pub fn name(&self) -> &'static str {
        match self {
            Layer::PlatformFile => "platform file",
            Layer::Machine => "machine file",
            Layer::Scenario => "scenario",
            Layer::Session => "session",
        }
    }
}

/// The tightest of `a` and `b` for one limit: the smaller maximum (or the larger minimum when
/// `larger_is_tighter`), with the layer it came from.
fn tighter(
    a: (Option<f64>, Layer),
    b: (Option<f64>, Layer),
    larger_is_tighter: bool,
) -> (Option<f64>, Layer) {
    match (a.0, b.0) {
        (Some(x), Some(y)) if (y > x) == larger_is_tighter && y != x => b,
        (None, Some(_)) => b,
        _ => a,
    }
}

/// What the checks need of a model, computed once: the limits and each leg's home direction.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach {
    /// The limits: the platform file's, intersected with the layers given
    /// ([`Reach::layered`]).
    pub limits: LimitParams,
    /// The layer each check's limit comes from (`CHECKS` order; the stroke's is the platform
    /// file's).
    pub layers: [Layer; 7],
    /// Each leg's unit vector at the home pose, base frame (the base joints' cone axes).
    pub home_directions_base: [Vector3<f64>; 6],
    /// The same in the platform frame (the platform joints' cone axes).
    pub home_directions_platform: [Vector3<f64>; 6],
}

impl Reach {
    /// From a model (its home pose must be inside the stroke: `Model::new` checks it).
    pub fn new(model: &Model) -> Self {
        let mut data = model.data();
        update_position(model, &mut data, &model.home);
        let home_directions_base = data.unit_vectors_base;
        let rt = model.home.rotation.inverse();
        Self {
            limits: model.params.limits,
            layers: [Layer::PlatformFile; 7],
            home_directions_base,
            home_directions_platform: core::array::from_fn(|i| rt * home_directions_base[i]),
        }
    }
}

impl Reach {
    /// The platform file's limits intersected with `layers` (each a layer and its limits):
    /// per limit the tightest, and which layer it came from.
    pub fn layered(model: &Model, layers: &[(Layer, LimitParams)]) -> Self {
        let mut r = Self::new(model);
        for (layer, l) in layers {
            let mut out = r.limits;
            let fields: [(usize, Option<f64>, Option<f64>, bool); 6] = [
                (
                    1,
                    r.limits.base_joint_max_angle,
                    l.base_joint_max_angle,
                    false,
                ),
                (
                    2,
                    r.limits.platform_joint_max_angle,
                    l.platform_joint_max_angle,
                    false,
                ),
                (3, r.limits.leg_min_distance, l.leg_min_distance, true),
                (4, r.limits.max_condition, l.max_condition, false),
                (5, r.limits.max_leg_speed, l.max_leg_speed, false),
                (6, r.limits.max_leg_force, l.max_leg_force, false),
            ];
            for (k, old, new, larger) in fields {
                let (v, from) = tighter((old, r.layers[k]), (new, *layer), larger);
                r.layers[k] = from;
                match k {
                    1 => out.base_joint_max_angle = v,
                    2 => out.platform_joint_max_angle = v,
                    3 => out.leg_min_distance = v,
                    4 => out.max_condition = v,
                    5 => out.max_leg_speed = v,
                    _ => out.max_leg_force = v,
                }
            }
            r.limits = out;
        }
        r
    }

    /// The layer whose limit a check is held to.
    pub fn layer(&self, check: Check) -> Layer {
        self.layers[check.index()]
    }
}

/// The checks at one pose: per check (in [`CHECKS`] order) whether it failed, the worst value
/// (for the stroke the largest excess of a leg beyond its stroke, m, negative for the smallest
/// margin inside it; the largest angle; the smallest distance; the condition number; the
/// fastest leg; the largest force: in the check's unit) and the leg (1-6; a pair for the
/// distance; 0 where no leg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseReport {
    /// Whether each check failed.
    pub failed: [bool; 7],
    /// The worst value of each check (NaN if not evaluated).
    pub value: [f64; 7],
    /// The leg (or pair of legs) of the worst value, 1-based, 0 for none.
    pub legs: [(u8, u8); 7],
}

impl PoseReport {
    /// Nothing evaluated yet.
    pub fn empty() -> Self {
        Self {
            failed: [false; 7],
            value: [f64::NAN; 7],
            legs: [(0, 0); 7],
        }
    }

    /// Whether every check passed.
    pub fn ok(&self) -> bool {
        !self.failed.iter().any(|&f| f)
    }
}

/// Whether the position stage in `data` (after `update_position`) keeps every leg within its
/// joint cones and away from the others by the limits the platform file gives (the stroke and
/// the condition number not included): what the controller checks of each compliant pose.
/// Cheap when no such limit is given.
pub fn joints_and_legs_clear(model: &Model, reach: &Reach, data: &Data) -> bool {
    let lim = &reach.limits;
    if let Some(max) = lim.base_joint_max_angle {
        let cos_max = libm::cos(max);
        if (0..6)
            .any(|i| !(data.unit_vectors_base[i].dot(&reach.home_directions_base[i]) >= cos_max))
        {
            return false;
        }
    }
    if let Some(max) = lim.platform_joint_max_angle {
        let cos_max = libm::cos(max);
        let rt = data.pose.rotation.inverse();
        if (0..6).any(|i| {
            !((rt * data.unit_vectors_base[i]).dot(&reach.home_directions_platform[i]) >= cos_max)
        }) {
            return false;
        }
    }
    if let Some(min) = lim.leg_min_distance {
        for i in 0..6 {
            let b_i = model.base_joints_base[i];
            let a_i = b_i + data.leg_vectors_base[i];
            for j in (i + 1)..6 {
                let b_j = model.base_joints_base[j];
                if !(segment_distance(&b_i, &a_i, &b_j, &(b_j + data.leg_vectors_base[j])) >= min) {
                    return false;
                }
            }
        }
    }
    true
}

/// Checks the pose `pose` (stroke, joint angles, leg-leg distance, condition number; the limits
/// the platform file does not give are skipped, their value still reported). `data` is
/// workspace; it holds the pose's position stage after.
pub fn check_pose(model: &Model, reach: &Reach, data: &mut Data, pose: &Pose) -> PoseReport {
    let mut r = PoseReport::empty();
    if !(pose.position_base.iter().all(|v| v.is_finite())
        && pose.rotation.matrix().iter().all(|v| v.is_finite()))
    {
        r.failed = [true, true, true, true, true, false, false];
        return r;
    }
    update_position(model, data, pose);
    let lim = &reach.limits;
    // Stroke: the leg farthest outside (or closest to leaving).
    let (mut worst, mut excess) = (0, f64::NEG_INFINITY);
    for i in 0..6 {
        let l = data.leg_lengths_m[i];
        let e = (l - model.max_length_m).max(model.min_length_m - l);
        if e > excess {
            (worst, excess) = (i, e);
        }
    }
    let s = Check::Stroke.index();
    r.value[s] = excess;
    r.legs[s] = (worst as u8 + 1, 0);
    r.failed[s] = excess > 0.0;
    // Joint angles.
    let rt = pose.rotation.inverse();
    for (check, limit) in [
        (Check::BaseJointAngle, lim.base_joint_max_angle),
        (Check::PlatformJointAngle, lim.platform_joint_max_angle),
    ] {
        let (mut worst, mut largest) = (0, f64::NEG_INFINITY);
        for i in 0..6 {
            let u = data.unit_vectors_base[i];
            let cos = if check == Check::BaseJointAngle {
                u.dot(&reach.home_directions_base[i])
            } else {
                (rt * u).dot(&reach.home_directions_platform[i])
            };
            let angle = libm::acos(cos.clamp(-1.0, 1.0));
            if angle > largest {
                (worst, largest) = (i, angle);
            }
        }
        let k = check.index();
        r.value[k] = largest;
        r.legs[k] = (worst as u8 + 1, 0);
        r.failed[k] = limit.is_some_and(|m| largest > m);
    }
    // Leg-leg distance: the 15 pairs of joint-centre segments.
    let (mut pair, mut smallest) = ((0, 0), f64::INFINITY);
    for i in 0..6 {
        let b_i = model.base_joints_base[i];
        let a_i = b_i + data.leg_vectors_base[i];
        for j in (i + 1)..6 {
            let b_j = model.base_joints_base[j];
            let a_j = b_j + data.leg_vectors_base[j];
            let d = segment_distance(&b_i, &a_i, &b_j, &a_j);
            if d < smallest {
                (pair, smallest) = ((i as u8 + 1, j as u8 + 1), d);
            }
        }
    }
    let k = Check::LegDistance.index();
    r.value[k] = smallest;
    r.legs[k] = pair;
    r.failed[k] = lim.leg_min_distance.is_some_and(|m| smallest < m);
    // Condition number.
    let k = Check::Condition.index();
    let kappa = condition_number(model, data);
    r.value[k] = kappa;
    r.failed[k] = lim.max_condition.is_some_and(|m| !(kappa <= m));
    r
}
