//! The limits at one pose.

use super::segment::{segment_distance, segment_distance_spanned};
use crate::kinematics::{condition_number, update_position};
use crate::params::LimitParams;
use crate::{Data, Model, Pose};
use nalgebra::{Rotation3, Vector3};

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

impl Check {
    /// The name of its limit in a `[limits]` table (platform file, machine file, scenario's
    /// `controller.limits`, a session's); `None` for the stroke (`legs.min_length`,
    /// `legs.max_length`).
    pub fn limit_name(&self) -> Option<&'static str> {
        match self {
            Check::Stroke => None,
            Check::BaseJointAngle => Some("base_joint_max_angle"),
            Check::PlatformJointAngle => Some("platform_joint_max_angle"),
            Check::LegDistance => Some("leg_min_distance"),
            Check::Condition => Some("max_condition"),
            Check::LegSpeed => Some("max_leg_speed"),
            Check::LegForce => Some("max_leg_force"),
        }
    }

    /// Its limit's field in `limits` (`None` for the stroke): the one map from checks to
    /// the fields of [`LimitParams`].
    pub fn limit_mut<'a>(&self, limits: &'a mut LimitParams) -> Option<&'a mut Option<f64>> {
        match self {
            Check::Stroke => None,
            Check::BaseJointAngle => Some(&mut limits.base_joint_max_angle),
            Check::PlatformJointAngle => Some(&mut limits.platform_joint_max_angle),
            Check::LegDistance => Some(&mut limits.leg_min_distance),
            Check::Condition => Some(&mut limits.max_condition),
            Check::LegSpeed => Some(&mut limits.max_leg_speed),
            Check::LegForce => Some(&mut limits.max_leg_force),
        }
    }

    /// Whether a larger limit is the tighter (a smallest distance), not a smaller (a maximum).
    fn larger_is_tighter(&self) -> bool {
        *self == Check::LegDistance
    }

    /// The check whose limit is called `name` in a `[limits]` table.
    pub fn from_limit_name(name: &str) -> Option<Check> {
        CHECKS.into_iter().find(|c| c.limit_name() == Some(name))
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
    /// The platform file's limits intersected with `layers` (each a layer and its limits, in
    /// order): per limit the tightest (the smaller maximum, the larger leg distance), and the
    /// layer it came from (on a tie the earlier layer keeps it).
    pub fn layered(model: &Model, layers: &[(Layer, LimitParams)]) -> Self {
        let mut r = Self::new(model);
        for (layer, l) in layers {
            let mut given = *l;
            for c in CHECKS {
                let (Some(held), Some(&mut Some(new))) =
                    (c.limit_mut(&mut r.limits), c.limit_mut(&mut given))
                else {
                    continue;
                };
                let tighter = match *held {
                    None => true,
                    Some(old) => new != old && (new > old) == c.larger_is_tighter(),
                };
                if tighter {
                    *held = Some(new);
                    r.layers[c.index()] = *layer;
                }
            }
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

/// The cosine of leg `i`'s angle from its home direction at the joint of `check` (the base
/// joint's in B, the platform joint's in P; `rt` the platform's rotation transposed), the
/// position stage in `data`.
fn joint_cos(reach: &Reach, data: &Data, rt: &Rotation3<f64>, check: Check, i: usize) -> f64 {
    let u = data.unit_vectors_base[i];
    if check == Check::BaseJointAngle {
        u.dot(&reach.home_directions_base[i])
    } else {
        (rt * u).dot(&reach.home_directions_platform[i])
    }
}

/// The distance between legs `i` and `j`'s axes (joint centre to joint centre segments, m),
/// the position stage in `data`.
fn leg_distance(model: &Model, data: &Data, i: usize, j: usize) -> f64 {
    let (b_i, b_j) = (model.base_joints_base[i], model.base_joints_base[j]);
    segment_distance(
        &b_i,
        &(b_i + data.leg_vectors_base[i]),
        &b_j,
        &(b_j + data.leg_vectors_base[j]),
    )
}

/// Each leg's span from joint to joint as [`leg_distance`] forms it, `(b + v) - b`, and its
/// squared length: once per leg for its five pairs (the same distances bit for bit).
fn leg_spans(model: &Model, data: &Data) -> ([Vector3<f64>; 6], [f64; 6]) {
    let b = &model.base_joints_base;
    let span: [Vector3<f64>; 6] =
        core::array::from_fn(|i| (b[i] + data.leg_vectors_base[i]) - b[i]);
    let sq = core::array::from_fn(|i| span[i].dot(&span[i]));
    (span, sq)
}

/// The 15 pairs of legs, `(i, j)` with `i < j`, 0-based.
const PAIRS: [(usize, usize); 15] = [
    (0, 1),
    (0, 2),
    (0, 3),
    (0, 4),
    (0, 5),
    (1, 2),
    (1, 3),
    (1, 4),
    (1, 5),
    (2, 3),
    (2, 4),
    (2, 5),
    (3, 4),
    (3, 5),
    (4, 5),
];

/// Whether the position stage in `data` (after `update_position`) keeps every leg within its
/// joint cones and away from the others by the limits in `reach` (the stroke and the condition
/// number not included): what the controller checks of each compliant pose. The hot-path form
/// of [`check_pose`]'s joint and distance checks (the same per-leg terms, stopping at the first
/// failure, no worst value); cheap when no such limit is given. Allocates nothing.
pub fn joints_and_legs_clear(model: &Model, reach: &Reach, data: &Data) -> bool {
    let lim = &reach.limits;
    let rt = data.pose.rotation.inverse();
    for (check, limit) in [
        (Check::BaseJointAngle, lim.base_joint_max_angle),
        (Check::PlatformJointAngle, lim.platform_joint_max_angle),
    ] {
        if let Some(max) = limit {
            let cos_max = libm::cos(max);
            if (0..6).any(|i| !(joint_cos(reach, data, &rt, check, i) >= cos_max)) {
                return false;
            }
        }
    }
    match lim.leg_min_distance {
        Some(min) => {
            let (span, sq) = leg_spans(model, data);
            let b = &model.base_joints_base;
            PAIRS.iter().all(|&(i, j)| {
                segment_distance_spanned(&b[i], &span[i], sq[i], &b[j], &span[j], sq[j]) >= min
            })
        }
        None => true,
    }
}

/// What [`joints_and_legs_clear_remembered`] keeps from one call to the next: each joint cone
/// limit with its cosine, and the 15 leg-leg distances with the upper joints' positions they
/// were computed at. A cache: it changes no result, only what is computed again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// The base and platform joints' cone limits (rad) the cosines below belong to.
    cone_limits_rad: [f64; 2],
    /// Their cosines.
    cone_cos: [f64; 2],
    /// The base joints `b_i` (base frame, m) of the model `distances_m` were computed on: a
    /// memo used with another model computes afresh.
    base_joints_base: [Vector3<f64>; 6],
    /// The upper joints `b_i + L_i` (base frame, m) where `distances_m` were computed.
    upper_joints_base: [Vector3<f64>; 6],
    /// The leg-leg distances there, in [`PAIRS`] order, m (NaN: none yet).
    distances_m: [f64; 15],
}

impl Default for Clearance {
    fn default() -> Self {
        Self::new()
    }
}

impl Clearance {
    /// Nothing computed yet.
    pub const fn new() -> Self {
        Self {
            cone_limits_rad: [f64::NAN; 2],
            cone_cos: [f64::NAN; 2],
            base_joints_base: [Vector3::new(f64::NAN, f64::NAN, f64::NAN); 6],
            upper_joints_base: [Vector3::new(f64::NAN, f64::NAN, f64::NAN); 6],
            distances_m: [f64::NAN; 15],
        }
    }

    /// `cos(max)` for cone `k`, computed again only when the limit changed.
    fn cone_cos(&mut self, k: usize, max: f64) -> f64 {
        if self.cone_limits_rad[k].to_bits() != max.to_bits() {
            self.cone_limits_rad[k] = max;
            self.cone_cos[k] = libm::cos(max);
        }
        self.cone_cos[k]
    }
}

/// [`joints_and_legs_clear`], the same answer for every pose, with what `memo` remembers of
/// earlier calls (the controller checks a compliant pose a period on from the last: 1.6k of its
/// 2.5k instructions were the 15 distances).
///
/// A leg's axis runs from its base joint `b_i`, fixed, to its upper joint `u_i = b_i + L_i`;
/// moving `u_i` by `d_i` moves every point of the axis by at most `d_i`. So the distance of
/// legs i and j is at least the remembered one less `d_i + d_j`, the upper joints' moves since
/// then: where that is above the limit (by 1e-9 (1 + L_c) m, far more than the distances'
/// rounding) for every pair, the legs are clear without a distance computed. Otherwise the 15
/// are computed afresh at this pose and remembered. Non-finite stages compute afresh (and
/// answer false, as [`joints_and_legs_clear`]), and so does a memo last used on a model with
/// other base joints.
pub fn joints_and_legs_clear_remembered(
    model: &Model,
    reach: &Reach,
    data: &Data,
    memo: &mut Clearance,
) -> bool {
    let lim = &reach.limits;
    let rt = data.pose.rotation.inverse();
    for (k, (check, limit)) in [
        (Check::BaseJointAngle, lim.base_joint_max_angle),
        (Check::PlatformJointAngle, lim.platform_joint_max_angle),
    ]
    .into_iter()
    .enumerate()
    {
        if let Some(max) = limit {
            let cos_max = memo.cone_cos(k, max);
            if (0..6).any(|i| !(joint_cos(reach, data, &rt, check, i) >= cos_max)) {
                return false;
            }
        }
    }
    let Some(min) = lim.leg_min_distance else {
        return true;
    };
    let b = &model.base_joints_base;
    let upper: [Vector3<f64>; 6] = core::array::from_fn(|i| b[i] + data.leg_vectors_base[i]);
    let moved: [f64; 6] = core::array::from_fn(|i| (upper[i] - memo.upper_joints_base[i]).norm());
    let above = min + 1e-9 * (1.0 + model.characteristic_length_m);
    let same_model = memo.base_joints_base == *b;
    // (False for NaN: computed afresh.)
    if same_model
        && PAIRS
            .iter()
            .zip(memo.distances_m.iter())
            .all(|(&(i, j), &d)| d - moved[i] - moved[j] > above)
    {
        return true;
    }
    let (span, sq) = leg_spans(model, data);
    memo.base_joints_base = *b;
    memo.upper_joints_base = upper;
    for (d, &(i, j)) in memo.distances_m.iter_mut().zip(PAIRS.iter()) {
        *d = segment_distance_spanned(&b[i], &span[i], sq[i], &b[j], &span[j], sq[j]);
    }
    memo.distances_m.iter().all(|&d| d >= min)
}

/// Checks the pose `pose` (stroke, joint angles, leg-leg distance, condition number; the limits
/// in `reach` that are not given are skipped, their value still reported). `data` is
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
            let angle = libm::acos(joint_cos(reach, data, &rt, check, i).clamp(-1.0, 1.0));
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
    for &(i, j) in &PAIRS {
        let d = leg_distance(model, data, i, j);
        if d < smallest {
            (pair, smallest) = ((i as u8 + 1, j as u8 + 1), d);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The `k`-th of a sweep of poses around home, some beyond the tight limits of the tests.
    fn swept_pose(m: &Model, k: usize) -> Pose {
        let a = k as f64 * 0.37;
        Pose::new(
            m.home.position_base
                + nalgebra::Vector3::new(0.3 * libm::sin(a), 0.3 * libm::cos(1.3 * a), 0.1),
            crate::orientation::rotation_exp(&nalgebra::Vector3::new(
                0.3 * libm::sin(2.1 * a),
                0.2 * libm::cos(a),
                0.4 * libm::sin(0.7 * a),
            )),
        )
    }

    fn model() -> Model {
        crate::platform_file::model_from_toml(include_str!("../../../../presets/reference.toml"))
            .unwrap()
    }

    #[test]
    fn every_limit_has_one_name_and_one_field() {
        let mut l = LimitParams::default();
        for (k, c) in CHECKS.iter().enumerate() {
            match c.limit_name() {
                None => assert_eq!(*c, Check::Stroke),
                Some(name) => {
                    assert_eq!(Check::from_limit_name(name), Some(*c));
                    *c.limit_mut(&mut l).unwrap() = Some(k as f64);
                }
            }
        }
        assert_eq!(
            l,
            LimitParams {
                base_joint_max_angle: Some(1.0),
                platform_joint_max_angle: Some(2.0),
                leg_min_distance: Some(3.0),
                max_condition: Some(4.0),
                max_leg_speed: Some(5.0),
                max_leg_force: Some(6.0),
            }
        );
        assert_eq!(Check::from_limit_name("stroke"), None);
    }

    #[test]
    fn the_layers_combine_as_their_intersection_naming_the_tightest() {
        let m = model();
        let p = m.params.limits;
        let machine = LimitParams {
            max_leg_speed: Some(0.3),
            leg_min_distance: Some(0.05),
            max_condition: p.max_condition,
            ..LimitParams::default()
        };
        let scenario = LimitParams {
            max_leg_speed: Some(0.4),
            leg_min_distance: Some(0.1),
            base_joint_max_angle: Some(0.5),
            ..LimitParams::default()
        };
        let session = LimitParams {
            max_leg_force: Some(5000.0),
            ..LimitParams::default()
        };
        let r = Reach::layered(
            &m,
            &[
                (Layer::Machine, machine),
                (Layer::Scenario, scenario),
                (Layer::Session, session),
            ],
        );
        let expect = [
            (Check::Stroke, Layer::PlatformFile, None),
            (Check::BaseJointAngle, Layer::Scenario, Some(0.5)),
            (
                Check::PlatformJointAngle,
                Layer::PlatformFile,
                p.platform_joint_max_angle,
            ),
            // The larger distance is the tighter.
            (Check::LegDistance, Layer::Scenario, Some(0.1)),
            // A tie keeps the earlier layer.
            (Check::Condition, Layer::PlatformFile, p.max_condition),
            (Check::LegSpeed, Layer::Machine, Some(0.3)),
            (Check::LegForce, Layer::Session, Some(5000.0)),
        ];
        for (c, layer, value) in expect {
            assert_eq!(r.layer(c), layer, "{}", c.name());
            let mut l = r.limits;
            assert_eq!(c.limit_mut(&mut l).and_then(|v| *v), value, "{}", c.name());
        }
    }

    #[test]
    fn the_clear_tests_leg_distances_from_spans_equal_the_pose_checks() {
        let m = model();
        let mut data = m.data();
        for k in 0..400 {
            let pose = swept_pose(&m, k);
            update_position(&m, &mut data, &pose);
            let (span, sq) = leg_spans(&m, &data);
            let b = &m.base_joints_base;
            for &(i, j) in &PAIRS {
                let hot = segment_distance_spanned(&b[i], &span[i], sq[i], &b[j], &span[j], sq[j]);
                let checked = leg_distance(&m, &data, i, j);
                assert_eq!(hot.to_bits(), checked.to_bits(), "pose {k}, legs {i} {j}");
            }
        }
    }

    /// The remembered leg distances give the answer of the plain check at every pose: poses a
    /// step apart (as the controller's compliant pose moves), jumps, limits that change between
    /// calls, a NaN pose in between, and legs that come near the distance limit and cross it.
    #[test]
    fn the_remembered_clear_test_agrees_with_the_plain_one() {
        let m = model();
        let mut data = m.data();
        let mut memo = Clearance::new();
        let (mut kept, mut computed, mut clear, mut not, mut too_close) = (0, 0, 0, 0, 0);
        for k in 0..20_000 {
            // Slow sweeps (1e-4 .. 1e-3 of the sweep's parameter a sample), a jump every 2000.
            let s = 1e-4 * (1 + (k / 500) % 10) as f64;
            let a = (k % 2000) as f64 * s + (k / 2000) as f64 * 0.9;
            let pose = Pose::new(
                m.home.position_base
                    + Vector3::new(0.3 * libm::sin(a), 0.3 * libm::cos(1.3 * a), 0.1),
                crate::orientation::rotation_exp(&Vector3::new(
                    0.3 * libm::sin(2.1 * a),
                    0.2 * libm::cos(a),
                    0.4 * libm::sin(0.7 * a),
                )),
            );
            let pose = if k % 3001 == 3000 {
                Pose::new(Vector3::repeat(f64::NAN), pose.rotation)
            } else {
                pose
            };
            let limits = LimitParams {
                base_joint_max_angle: Some(if k % 4000 < 2000 { 0.5 } else { 0.7 }),
                platform_joint_max_angle: Some(0.7),
                // About the sweep's smallest leg distances, 0.237-0.243 m.
                leg_min_distance: Some(if k % 6000 < 3000 { 0.239 } else { 0.2428 }),
                ..LimitParams::default()
            };
            let r = Reach::layered(&m, &[(Layer::Session, limits)]);
            update_position(&m, &mut data, &pose);
            let before = memo;
            let remembered = joints_and_legs_clear_remembered(&m, &r, &data, &mut memo);
            assert_eq!(remembered, joints_and_legs_clear(&m, &r, &data), "pose {k}");
            if memo.distances_m == before.distances_m {
                kept += 1;
            } else {
                computed += 1;
            }
            if remembered {
                clear += 1;
            } else {
                not += 1;
                let cones_only = LimitParams {
                    leg_min_distance: None,
                    ..limits
                };
                let r = Reach::layered(&m, &[(Layer::Session, cones_only)]);
                too_close += usize::from(joints_and_legs_clear(&m, &r, &data));
            }
        }
        assert!(
            kept > 2000 && computed > 100,
            "{kept} kept, {computed} computed"
        );
        assert!(too_close > 100, "{too_close} refused for the distance");
        assert!(clear > 2000 && not > 2000, "{clear} clear, {not} not");
    }

    /// A memo used on another model (base joints elsewhere, the upper joints where they were)
    /// does not answer from the first model's distances: a limit between the two models' leg
    /// distances at one pose, clear on the first, not on the second.
    #[test]
    fn a_remembered_clear_test_on_another_model_computes_afresh() {
        let m = model();
        let mut p = m.params.clone();
        // Each pair of base joints 16 degrees closer together (4 degrees apart): the legs of a
        // pair closer.
        let j = &mut p.base.joints;
        j.angles_deg = j
            .angles_deg
            .map(|a| core::array::from_fn(|i| a[i] + if i % 2 == 0 { 8.0 } else { -8.0 }));
        let closer = Model::new(p).unwrap();
        let pose = m.home;
        let smallest = |model: &Model| {
            let mut data = model.data();
            check_pose(model, &Reach::new(model), &mut data, &pose).value[3]
        };
        let (far, near) = (smallest(&m), smallest(&closer));
        assert!(near < far - 0.01, "{near} {far}");
        let limits = LimitParams {
            leg_min_distance: Some(0.5 * (far + near)),
            ..LimitParams::default()
        };
        let mut memo = Clearance::new();
        for model in [&m, &closer, &m] {
            let r = Reach::layered(model, &[(Layer::Session, limits)]);
            let mut data = model.data();
            update_position(model, &mut data, &pose);
            let plain = joints_and_legs_clear(model, &r, &data);
            assert_eq!(plain, core::ptr::eq(model, &m));
            assert_eq!(
                joints_and_legs_clear_remembered(model, &r, &data, &mut memo),
                plain
            );
        }
    }

    #[test]
    fn the_clear_test_agrees_with_the_pose_check() {
        let m = model();
        let tight = LimitParams {
            base_joint_max_angle: Some(0.3),
            platform_joint_max_angle: Some(0.35),
            leg_min_distance: Some(0.2),
            ..LimitParams::default()
        };
        let r = Reach::layered(&m, &[(Layer::Session, tight)]);
        let mut data = m.data();
        let (mut clear, mut not) = (0, 0);
        for k in 0..400 {
            let pose = swept_pose(&m, k);
            let rep = check_pose(&m, &r, &mut data, &pose);
            let expected = !rep.failed[Check::BaseJointAngle.index()]
                && !rep.failed[Check::PlatformJointAngle.index()]
                && !rep.failed[Check::LegDistance.index()];
            assert_eq!(joints_and_legs_clear(&m, &r, &data), expected, "pose {k}");
            if expected {
                clear += 1
            } else {
                not += 1
            }
        }
        assert!(clear > 20 && not > 20, "{clear} clear, {not} not");
    }
}
