//! The last stage before the drives: every leg command the supervised controller sends passes
//! here, in every supervisor state, and leaves inside the bounds.
//!
//! The stages before it (the controller's clamp to the stroke, the limit-aware admittance, the
//! rate limiter with its braking at the leg bounds) already keep the commands inside; this stage
//! is the one place where that is made certain whatever they did, so the guarantee can be proven
//! here: a position command inside `[min_length_m, max_length_m]` (the stroke less the margin),
//! a velocity command within `±velocity_m_s`, an acceleration command within
//! `±acceleration_m_s2`, all finite. What it had to change is reported ([`Limited`]), never
//! silent.

use crate::pose::PerLeg;

/// A relative excess this small is rounding (the jerk stage's average of speeds on the limit):
/// clamped, not reported.
const ROUNDING: f64 = 1e-9;
/// The same for positions, m.
const ROUNDING_M: f64 = 1e-9;

/// The bounds of the commands sent to the drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandBounds {
    /// Shortest leg position command, m (the stroke's minimum plus the margin).
    pub min_length_m: f64,
    /// Longest leg position command, m (the stroke's maximum less the margin).
    pub max_length_m: f64,
    /// Largest leg velocity command, m/s.
    pub velocity_m_s: f64,
    /// Largest leg acceleration command, m/s^2.
    pub acceleration_m_s2: f64,
}

/// What the guard (or the limiter's braking at the bounds) changed in one sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Limited {
    /// The rate limiter changed the controller's command (velocity, acceleration or jerk limit;
    /// set by the supervisor, normal operation, not an event).
    pub rate: bool,
    /// A position command was outside the bounds (or not finite) and was put on the bound.
    pub position: bool,
    /// A velocity command was beyond the limit (or not finite) and was clamped.
    pub velocity: bool,
    /// An acceleration command was beyond the limit (or not finite) and was clamped.
    pub acceleration: bool,
    /// The rate limiter braked harder than the acceleration limit (up to the emergency
    /// deceleration) to stay inside the leg bounds.
    pub emergency_brake: bool,
}

impl Limited {
    /// Whether the last stage changed anything (position, velocity or acceleration).
    pub fn guarded(&self) -> bool {
        self.position || self.velocity || self.acceleration
    }
}

/// Puts the commands inside `bounds`. `last_position_m` (m, the last command sent) replaces a
/// non-finite position command; a non-finite velocity or acceleration becomes zero, and a leg
/// whose position had to be moved gets zero velocity and acceleration. Returns the commands and
/// what was changed.
pub fn guard(
    bounds: &CommandBounds,
    last_position_m: &PerLeg,
    position_m: &PerLeg,
    velocity_m_s: &PerLeg,
    acceleration_m_s2: &PerLeg,
) -> (PerLeg, PerLeg, PerLeg, Limited) {
    let (lo, hi) = (bounds.min_length_m, bounds.max_length_m);
    let (vmax, amax) = (bounds.velocity_m_s, bounds.acceleration_m_s2);
    let mut limited = Limited::default();
    let (mut p, mut v, mut a) = (*position_m, *velocity_m_s, *acceleration_m_s2);
    for i in 0..6 {
        if !(p[i] >= lo && p[i] <= hi) {
            let fallback = if last_position_m[i].is_finite() {
                last_position_m[i]
            } else {
                0.5 * (lo + hi)
            };
            let x = if p[i].is_finite() { p[i] } else { fallback };
            let b = x.clamp(lo, hi);
            // Rounding (an average of positions on the bound) is clamped but not reported.
            if !p[i].is_finite() || !((x - b).abs() <= ROUNDING_M) {
                v[i] = 0.0;
                a[i] = 0.0;
                limited.position = true;
            }
            p[i] = b;
        }
        limited.velocity |= clamp_magnitude(&mut v[i], vmax);
        limited.acceleration |= clamp_magnitude(&mut a[i], amax);
    }
    (p, v, a, limited)
}

/// Clamps `x` to `[-max, max]` (a non-finite `x` becomes zero); returns whether it was beyond
/// by more than rounding.
fn clamp_magnitude(x: &mut f64, max: f64) -> bool {
    if x.abs() <= max {
        return false;
    }
    let reported = !(x.abs() <= max * (1.0 + ROUNDING));
    *x = if x.is_finite() {
        x.clamp(-max, max)
    } else {
        0.0
    };
    reported
}
