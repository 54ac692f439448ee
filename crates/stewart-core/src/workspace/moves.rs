//! Moves between two poses and how far the platform can travel.

use super::checks::{check_pose, Check, PoseReport, Reach};
use crate::dynamics::inverse_dynamics;
use crate::error::{Error, Result};
use crate::orientation::rotation_exp;
use crate::pose::{angular, linear, six};
use crate::{Data, Model, Pose, Twist, TwistRate, Wrench};
use nalgebra::Vector6;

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
    let phi = (to.rotation * from.rotation.inverse()).scaled_axis();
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

/// Checks the move from `from` to `to` in `duration_s` (s, [`move_sample`]) every `dt_s` (s)
/// and at its end: at each sample the pose checks ([`check_pose`]), the leg speeds
/// `l_dot = J [v; omega]` against `limits.max_leg_speed` and the axial leg forces of the inverse
/// dynamics with leg inertia (equations 7-17) against `limits.max_leg_force`. Refuses a
/// duration or step that is not finite and positive, or more than 10^7 samples.
pub fn validate_move(
    model: &Model,
    reach: &Reach,
    data: &mut Data,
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
    let n = libm::ceil(duration_s / dt_s) as usize;
    let mut report = MoveReport {
        first_failure_s: [None; 7],
        worst: PoseReport::empty(),
        samples: 0,
    };
    let lim = reach.limits;
    for k in 0..=n {
        let t = (k as f64 * dt_s).min(duration_s);
        let m = move_sample(from, to, duration_s, t);
        let mut r = check_pose(model, reach, data, &m.pose);
        // Speed and force, only where the pose itself is inside the stroke (elsewhere the
        // dynamics are of a machine that cannot be there).
        if !r.failed[Check::Stroke.index()] {
            let rates = data.jacobian * m.twist;
            let (i, v) = largest(&rates);
            let k = Check::LegSpeed.index();
            r.value[k] = v;
            r.legs[k] = (i as u8 + 1, 0);
            r.failed[k] = lim.max_leg_speed.is_some_and(|m| v > m);
            if let Ok(f) = inverse_dynamics(
                model,
                data,
                &m.pose,
                &m.twist,
                &m.twist_rate,
                &Wrench::zeros(),
            ) {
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
/// region thinner than a step may be missed.
pub fn max_travel(
    model: &Model,
    reach: &Reach,
    data: &mut Data,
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
        check_pose(model, reach, data, &p).ok()
    };
    if !at(0.0) {
        return Ok(0.0);
    }
    let steps = 256;
    let h = max_s / steps as f64;
    let mut ok = 0.0;
    for k in 1..=steps {
        let s = k as f64 * h;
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
    Ok(max_s)
}
