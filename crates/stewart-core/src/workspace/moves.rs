//! Moves between two poses and how far the platform can travel.

use super::checks::{check_pose, Check, PoseReport, Reach};
use crate::dynamics::inverse_dynamics;
use crate::error::{Error, Result};
use crate::frames::Frames;
use crate::orientation::{rotation_exp, rotation_log};
use crate::pose::{angular, linear, six};
use crate::{Data, Model, Pose, Twist, TwistRate, Wrench};
use nalgebra::Vector6;

/// The fewest intervals a move is checked at, whatever the step ([`validate_move_in`]): the
/// midpoint, where a minimum-jerk move is fastest, is one of the samples.
pub const MIN_MOVE_SAMPLES: usize = 16;

/// The longest scan step of [`max_travel_in`] along a translation, as a fraction of the legs'
/// stroke, and along a rotation, rad: a limit far beyond the workspace, or a direction turning
/// a whole turn per unit, scanned in a fixed number of steps jumped over it (1e18 m gave 0; a
/// direction of 128 turns per unit landed every step on a full turn and passed).
pub const MAX_TRAVEL_STEP_STROKE: f64 = 1.0 / 64.0;
/// See [`MAX_TRAVEL_STEP_STROKE`], rad.
pub const MAX_TRAVEL_STEP_RAD: f64 = 0.02;
/// The most scan steps of [`max_travel_in`] before it gives up on a limit, naming it.
pub const MAX_TRAVEL_STEPS: usize = 1_000_000;

/// One instant of a move: pose, twist and twist rate (base frame, of the platform origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveSample {
    /// The pose.
    pub pose: Pose,
    /// Its twist `[v; omega]`, m/s and rad/s.
    pub twist: Twist,
    /// Its twist rate, m/s^2 and rad/s^2.
    pub twist_rate: TwistRate,
}

/// The move from `from` to `to` in `duration_s` (s) at time `t` (s, clamped to the move): a
/// straight line for the origin and a rotation about one fixed axis (the geodesic of SO(3)),
/// both timed by the minimum-jerk quintic `s = 10 tau^3 - 15 tau^4 + 6 tau^5`, `tau = t / T`:
/// zero velocity and acceleration at both ends, jerk bounded by `60 / T^3` times the distance.
pub fn move_sample(from: &Pose, to: &Pose, duration_s: f64, t: f64) -> MoveSample {
    let tau = if duration_s > 0.0 {
        (t / duration_s).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let (t2, t3) = (tau * tau, tau * tau * tau);
    let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
    let (ds, dds) = if duration_s > 0.0 {
        (
            30.0 * t2 * (1.0 - tau) * (1.0 - tau) / duration_s,
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (duration_s * duration_s),
        )
    } else {
        (0.0, 0.0)
    };
    let dp = to.position_base - from.position_base;
    let phi = rotation_log(&(to.rotation * from.rotation.inverse()));
    MoveSample {
        pose: Pose::new(
            from.position_base + dp * s,
            rotation_exp(&(phi * s)) * from.rotation,
        ),
        twist: six(&(dp * ds), &(phi * ds)),
        twist_rate: six(&(dp * dds), &(phi * dds)),
    }
}

/// What [`validate_move`] found: per check (in `CHECKS` order) the first time it failed (s
/// from the start, `None` if never), and over the whole move the worst value and its legs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveReport {
    /// First time each check failed, s.
    pub first_failure_s: [Option<f64>; 7],
    /// Worst value of each check along the move (its unit; see `PoseReport`).
    pub worst: PoseReport,
    /// Samples checked.
    pub samples: usize,
}

impl MoveReport {
    /// Whether the move passes every check.
    pub fn ok(&self) -> bool {
        self.first_failure_s.iter().all(|t| t.is_none())
    }
}

/// Checks the move of the platform origin from `from` to `to` (base frame) in `duration_s` (s,
/// [`move_sample`]) every `dt_s` (s) and at its end: at each sample the pose checks
/// ([`check_pose`]), the leg speeds `l_dot = J [v; omega]` against `limits.max_leg_speed` and
/// the axial leg forces of the inverse dynamics with leg inertia (equations 7-17) against
/// `limits.max_leg_force`. Refuses a duration or step that is not finite and positive, or more
/// than 10^7 samples. [`validate_move_in`] with the default frames (the same to the bit).
pub fn validate_move(
    model: &Model,
    reach: &Reach,
    data: &mut Data,
    from: &Pose,
    to: &Pose,
    duration_s: f64,
    dt_s: f64,
) -> Result<MoveReport> {
    validate_move_in(
        model,
        reach,
        data,
        &Frames::default(),
        from,
        to,
        duration_s,
        dt_s,
    )
}

/// [`validate_move`] of a move given in `frames` (docs/frames.md): `from` and `to` are the
/// tool frame T's poses in the work frame W (position m, W's axes), the move is of T (its
/// point on a straight line in W, its rotation about one fixed axis, minimum-jerk timed), and
/// each sample is checked at the platform's pose, twist and twist rate that put T there
/// ([`Frames::platform_motion`]). Choose W or B and T or P with [`Frames::select`].
#[allow(clippy::too_many_arguments)]
pub fn validate_move_in(
    model: &Model,
    reach: &Reach,
    data: &mut Data,
    frames: &Frames,
    from: &Pose,
    to: &Pose,
    duration_s: f64,
    dt_s: f64,
) -> Result<MoveReport> {
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(Error::InvalidParameter {
            field: "duration",
            value: duration_s,
            rule: "must be finite and > 0 s",
        });
    }
    if !(dt_s.is_finite() && dt_s > 0.0 && duration_s / dt_s <= 1e7) {
        return Err(Error::InvalidParameter {
            field: "step",
            value: dt_s,
            rule: "must be finite, > 0 s and give at most 1e7 samples",
        });
    }
    // Every `dt_s`, and at least MIN_MOVE_SAMPLES intervals: a move shorter than the step
    // was checked only at its ends, both at rest (a 15 ms move at 50 Hz passed at 27 m/s).
    let by_step = libm::ceil(duration_s / dt_s) as usize;
    let (n, h) = if by_step >= MIN_MOVE_SAMPLES {
        (by_step, dt_s)
    } else {
        (MIN_MOVE_SAMPLES, duration_s / MIN_MOVE_SAMPLES as f64)
    };
    let mut report = MoveReport {
        first_failure_s: [None; 7],
        worst: PoseReport::empty(),
        samples: 0,
    };
    let lim = reach.limits;
    for k in 0..=n {
        let t = (k as f64 * h).min(duration_s);
        let m = move_sample(from, to, duration_s, t);
        let (pose, twist, twist_rate) = frames.platform_motion(&m.pose, &m.twist, &m.twist_rate);
        let mut r = check_pose(model, reach, data, &pose);
        // Speed and force, only where the pose itself is inside the stroke (elsewhere the
        // dynamics are of a machine that cannot be there).
        if !r.failed[Check::Stroke.index()] {
            let rates = data.jacobian * twist;
            let (i, v) = largest(&rates);
            let k = Check::LegSpeed.index();
            r.value[k] = v;
            r.legs[k] = (i as u8 + 1, 0);
            r.failed[k] = lim.max_leg_speed.is_some_and(|m| v > m);
            if let Ok(f) =
                inverse_dynamics(model, data, &pose, &twist, &twist_rate, &Wrench::zeros())
            {
                let (i, v) = largest(&f);
                let k = Check::LegForce.index();
                r.value[k] = v;
                r.legs[k] = (i as u8 + 1, 0);
                r.failed[k] = lim.max_leg_force.is_some_and(|m| v > m);
            }
        }
        merge(&mut report, &r, t);
        report.samples += 1;
    }
    Ok(report)
}

fn largest(v: &Vector6<f64>) -> (usize, f64) {
    let mut best = (0, f64::NEG_INFINITY);
    for i in 0..6 {
        if v[i].abs() > best.1 {
            best = (i, v[i].abs());
        }
    }
    best
}

/// Folds one sample's report into the move's: first failure times, worst values (smallest
/// for the leg distance, largest for the rest).
fn merge(report: &mut MoveReport, r: &PoseReport, t: f64) {
    for k in 0..7 {
        if r.failed[k] && report.first_failure_s[k].is_none() {
            report.first_failure_s[k] = Some(t);
        }
        let (old, new) = (report.worst.value[k], r.value[k]);
        let worse = if new.is_nan() {
            false
        } else if old.is_nan() {
            true
        } else if k == Check::LegDistance.index() {
            new < old
        } else {
            new > old
        };
        if worse {
            report.worst.value[k] = new;
            report.worst.legs[k] = r.legs[k];
        }
        report.worst.failed[k] |= r.failed[k];
    }
}

/// How far the platform can go from `pose` along `direction` (`[v; omega]`: the pose at `s` is
/// the origin moved by `s v` and the platform turned by `exp(s omega)`, base frame) with every
/// pose check passing all the way, up to `max_s`: the largest such `s` (in the direction's
/// units per unit of `s`; with a unit `v` and zero `omega`, metres). 0 if `pose` itself fails.
/// A scan in 256 steps finds the first failing step, bisection (50 halvings) the boundary; a
/// region thinner than a step may be missed. No step is longer than a 64th of the legs' stroke
/// along the translation nor 0.02 rad along the rotation ([`MAX_TRAVEL_STEP_STROKE`]), so a
/// limit far beyond the workspace scans more steps, at most [`MAX_TRAVEL_STEPS`] (beyond, the
/// limit is refused). [`max_travel_in`] with the default frames.
pub fn max_travel(
    model: &Model,
    reach: &Reach,
    data: &mut Data,
    pose: &Pose,
    direction: &Twist,
    max_s: f64,
) -> Result<f64> {
    max_travel_in(
        model,
        reach,
        data,
        &Frames::default(),
        pose,
        direction,
        max_s,
    )
}

/// [`max_travel`] of the tool in the work frame (`frames`): `pose` is T's pose in W, and the
/// pose at `s` has T's point moved by `s v` and T turned by `exp(s omega)`, both in W's axes;
/// each is checked at the platform's pose that puts T there ([`Frames::platform_pose`]).
pub fn max_travel_in(
    model: &Model,
    reach: &Reach,
    data: &mut Data,
    frames: &Frames,
    pose: &Pose,
    direction: &Twist,
    max_s: f64,
) -> Result<f64> {
    if !(max_s.is_finite() && max_s > 0.0) {
        return Err(Error::InvalidParameter {
            field: "max_travel",
            value: max_s,
            rule: "must be finite and > 0",
        });
    }
    if !direction.iter().all(|v| v.is_finite()) || direction.norm() == 0.0 {
        return Err(Error::InvalidInput {
            what: "direction",
            rule: "must be finite and not zero",
        });
    }
    let (v, w) = (linear(direction), angular(direction));
    let mut at = |s: f64| {
        let p = Pose::new(
            pose.position_base + v * s,
            rotation_exp(&(w * s)) * pose.rotation,
        );
        check_pose(model, reach, data, &frames.platform_pose(&p)).ok()
    };
    if !at(0.0) {
        return Ok(0.0);
    }
    // 256 steps to the limit, none longer than the machine's scale along the direction.
    let stroke = (model.max_length_m - model.min_length_m).max(f64::MIN_POSITIVE);
    let mut h = max_s / 256.0;
    if v.norm() > 0.0 {
        h = h.min(MAX_TRAVEL_STEP_STROKE * stroke / v.norm());
    }
    if w.norm() > 0.0 {
        h = h.min(MAX_TRAVEL_STEP_RAD / w.norm());
    }
    let steps = libm::ceil(max_s / h);
    let mut ok = 0.0;
    for k in 1..=(steps.min(MAX_TRAVEL_STEPS as f64) as usize) {
        let s = (k as f64 * h).min(max_s);
        if !at(s) {
            let mut bad = s;
            for _ in 0..50 {
                let mid = 0.5 * (ok + bad);
                if at(mid) {
                    ok = mid;
                } else {
                    bad = mid;
                }
            }
            return Ok(ok);
        }
        ok = s;
    }
    if steps > MAX_TRAVEL_STEPS as f64 {
        return Err(Error::InvalidParameter {
            field: "max_travel",
            value: max_s,
            rule: "is more than 1e6 scan steps along this direction, all passing: give a smaller limit",
        });
    }
    Ok(max_s)
}

#[cfg(test)]
mod tests {
    //! Moves and travel of the tool in the work frame against the same motion converted to the
    //! platform in the base frame.
    use super::*;
    use crate::params::LimitParams;
    use crate::workspace::Layer;
    use nalgebra::Vector3;

    fn model() -> Model {
        crate::platform_file::model_from_toml(include_str!("../../../../presets/reference.toml"))
            .unwrap()
    }

    /// W turned and shifted in B; T turned in P, at `tool_offset` (m, in P).
    fn frames(tool_offset: [f64; 3]) -> Frames {
        Frames {
            work_base: Pose::from_euler_zxz([0.1, -0.2, 0.05], [0.4, 0.1, -0.3]),
            tool_platform: Pose::from_euler_zxz(tool_offset, [0.2, 0.05, 0.0]),
        }
    }

    /// The session's slow legs, so that a check other than the stroke fails along the moves.
    fn reach(model: &Model) -> Reach {
        let slow = LimitParams {
            max_leg_speed: Some(0.2),
            ..LimitParams::default()
        };
        Reach::layered(model, &[(Layer::Session, slow)])
    }

    fn assert_same(a: &MoveReport, b: &MoveReport) {
        assert_eq!(a.samples, b.samples);
        assert_eq!(a.first_failure_s, b.first_failure_s);
        for k in 0..7 {
            let (x, y) = (a.worst.value[k], b.worst.value[k]);
            assert!(
                (x - y).abs() <= 1e-9 * (1.0 + x.abs()),
                "check {k}: {x} against {y}"
            );
            assert_eq!(a.worst.legs[k], b.worst.legs[k], "check {k}");
        }
    }

    #[test]
    fn a_translation_of_the_tool_in_w_is_the_platform_s_translation_in_b() {
        // A tool 0.3 m off the platform: the platform's path is the tool's, shifted.
        let (m, f) = (model(), frames([0.05, -0.02, 0.3]));
        let r = reach(&m);
        let start = f.tool_pose(&m.home);
        let end = Pose::new(
            start.position_base + Vector3::new(0.4, -0.3, 0.6),
            start.rotation,
        );
        let mut data = m.data();
        let tool = validate_move_in(&m, &r, &mut data, &f, &start, &end, 1.0, 1e-3).unwrap();
        let (from, to) = (f.platform_pose(&start), f.platform_pose(&end));
        let platform = validate_move(&m, &r, &mut data, &from, &to, 1.0, 1e-3).unwrap();
        assert!(
            !tool.ok(),
            "the move must fail somewhere to compare its failures"
        );
        assert!(tool.first_failure_s[Check::LegSpeed.index()].is_some());
        assert!(tool.first_failure_s[Check::Stroke.index()].is_some());
        assert_same(&tool, &platform);
        // The tool's move is not the platform origin's with the same numbers.
        let naive = validate_move(&m, &r, &mut data, &start, &end, 1.0, 1e-3).unwrap();
        assert_ne!(naive.first_failure_s, tool.first_failure_s);
    }

    #[test]
    fn a_turn_of_the_tool_in_w_is_the_platform_s_turn_in_b() {
        // T turned but at P's origin: a geodesic of T in W is one of P in B.
        let (m, f) = (model(), frames([0.0; 3]));
        let r = reach(&m);
        let start = f.tool_pose(&m.home);
        let end = Pose::new(
            start.position_base + Vector3::new(0.1, 0.05, -0.1),
            rotation_exp(&Vector3::new(0.3, -0.2, 0.4)) * start.rotation,
        );
        let mut data = m.data();
        let tool = validate_move_in(&m, &r, &mut data, &f, &start, &end, 0.8, 1e-3).unwrap();
        let (from, to) = (f.platform_pose(&start), f.platform_pose(&end));
        let platform = validate_move(&m, &r, &mut data, &from, &to, 0.8, 1e-3).unwrap();
        assert!(!tool.ok());
        assert_same(&tool, &platform);
    }

    #[test]
    fn the_tool_s_travel_in_w_is_the_platform_s_along_the_mapped_direction() {
        let m = model();
        let r = Reach::new(&m);
        let mut data = m.data();
        for (offset, dir_w) in [
            (
                [0.05, -0.02, 0.3],
                six(&Vector3::new(0.6, -0.8, 0.0), &Vector3::zeros()),
            ),
            (
                [0.0; 3],
                six(&Vector3::new(0.0, 0.6, 0.8), &Vector3::new(0.5, 0.0, 1.0)),
            ),
        ] {
            let f = frames(offset);
            let start = f.tool_pose(&m.home);
            let s_tool = max_travel_in(&m, &r, &mut data, &f, &start, &dir_w, 2.0).unwrap();
            let rw = f.work_base.rotation;
            let dir_b = six(&(rw * linear(&dir_w)), &(rw * angular(&dir_w)));
            let from = f.platform_pose(&start);
            let s_platform = max_travel(&m, &r, &mut data, &from, &dir_b, 2.0).unwrap();
            assert!(s_tool > 0.05 && s_tool < 2.0, "{s_tool}");
            assert!(
                (s_tool - s_platform).abs() < 1e-9,
                "{s_tool} against {s_platform}"
            );
        }
    }

    #[test]
    fn a_machine_layer_refuses_a_move_and_is_named() {
        let m = model();
        let machine = LimitParams {
            max_leg_speed: Some(0.1),
            ..LimitParams::default()
        };
        let looser = LimitParams {
            max_leg_speed: Some(0.3),
            ..LimitParams::default()
        };
        let r = Reach::layered(&m, &[(Layer::Machine, machine), (Layer::Session, looser)]);
        assert_eq!(r.layer(Check::LegSpeed), Layer::Machine);
        assert_eq!(r.limits.max_leg_speed, Some(0.1));
        let to = Pose::new(
            m.home.position_base + Vector3::new(0.0, 0.0, 0.1),
            m.home.rotation,
        );
        let mut data = m.data();
        let rep = validate_move(&m, &r, &mut data, &m.home, &to, 1.0, 1e-3).unwrap();
        // 0.1 m in 1 s, minimum-jerk: 0.1875 m/s of the platform at mid-move.
        assert!(rep.first_failure_s[Check::LegSpeed.index()].is_some());
        let free = validate_move(&m, &Reach::new(&m), &mut data, &m.home, &to, 1.0, 1e-3).unwrap();
        assert!(free.ok());
    }
}
