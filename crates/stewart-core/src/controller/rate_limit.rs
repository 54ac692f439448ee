//! Per-leg command rate limits: velocity and acceleration of the leg position commands, whatever
//! the admittance asks for. A target within the limits passes unchanged; a step is followed at
//! the limits and reached with at most `a T^2`-order overshoot. (A jerk limit is not
//! implemented: a deadbeat limiter with one made steps ring; it needs a planned profile.)

use crate::pose::PerLeg;

/// Limits on the leg commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimits {
    /// Leg speed, m/s.
    pub velocity_m_s: f64,
    /// Leg acceleration, m/s^2.
    pub acceleration_m_s2: f64,
}

impl Default for RateLimits {
    /// Generous for the reference platform's drives (0.5 m/s, 20 m/s^2).
    fn default() -> Self {
        Self {
            velocity_m_s: 0.5,
            acceleration_m_s2: 20.0,
        }
    }
}

/// The limiter's state: the last command, its rate and acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimiter {
    target_m: PerLeg,
    position_m: PerLeg,
    velocity_m_s: PerLeg,
    acceleration_m_s2: PerLeg,
}

impl RateLimiter {
    /// A limiter at rest at `position_m` (start from the measured legs: no jump).
    pub fn at(position_m: &PerLeg) -> Self {
        Self {
            target_m: *position_m,
            position_m: *position_m,
            velocity_m_s: PerLeg::zeros(),
            acceleration_m_s2: PerLeg::zeros(),
        }
    }

    /// A limiter for a machine at `position_m` moving at `velocity_m_s` (the measured leg
    /// rates), period `t` (s), so that enabling a moving machine causes no jump either: its last
    /// command is taken one period back along that motion, so the first step lands on the
    /// measured position.
    pub fn moving(position_m: &PerLeg, velocity_m_s: &PerLeg, t: f64) -> Self {
        let previous = position_m - velocity_m_s * t;
        Self {
            target_m: previous,
            position_m: previous,
            velocity_m_s: *velocity_m_s,
            acceleration_m_s2: PerLeg::zeros(),
        }
    }

    /// The last command, m.
    pub fn position(&self) -> &PerLeg {
        &self.position_m
    }

    /// The last command's rate, m/s.
    pub fn velocity(&self) -> &PerLeg {
        &self.velocity_m_s
    }

    /// One period `t` (s) towards `target_m`; returns the limited command (m) and its rate (m/s).
    pub fn step(&mut self, limits: &RateLimits, target_m: &PerLeg, t: f64) -> (PerLeg, PerLeg) {
        let (vmax, amax) = (limits.velocity_m_s, limits.acceleration_m_s2);
        for i in 0..6 {
            // Follow the target's own rate, and close the rest of the gap no faster than the
            // acceleration limit can still stop at the target.
            let v_target = ((target_m[i] - self.target_m[i]) / t).clamp(-vmax, vmax);
            let gap = target_m[i] - self.position_m[i] - v_target * t;
            let cap = libm::sqrt(2.0 * amax * gap.abs());
            let v_want = (v_target + (gap / t).clamp(-cap, cap)).clamp(-vmax, vmax);
            let v_prev = self.velocity_m_s[i];
            let v = v_want.clamp(v_prev - amax * t, v_prev + amax * t);
            self.acceleration_m_s2[i] = (v - v_prev) / t;
            self.velocity_m_s[i] = v;
            self.position_m[i] += v * t;
        }
        self.target_m = *target_m;
        (self.position_m, self.velocity_m_s)
    }

    /// One period `t` (s) of a controlled stop: the rate ramps to zero at the given
    /// deceleration (m/s^2), the position follows.
    pub fn stop_step(&mut self, deceleration_m_s2: f64, t: f64) -> (PerLeg, PerLeg) {
        for i in 0..6 {
            let v = self.velocity_m_s[i];
            let dv = (deceleration_m_s2 * t).min(v.abs());
            let v_new = v - dv * v.signum();
            self.acceleration_m_s2[i] = (v_new - v) / t;
            self.velocity_m_s[i] = v_new;
            self.position_m[i] += v_new * t;
        }
        self.target_m = self.position_m;
        (self.position_m, self.velocity_m_s)
    }
}
