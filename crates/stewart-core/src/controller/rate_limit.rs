//! Per-leg command rate limits: velocity, acceleration and jerk of the leg position commands,
//! whatever the admittance asks for.
//!
//! Two stages. The first follows the target within the velocity and acceleration limits: a
//! target within them passes unchanged, a step is followed at the limits and reached with at
//! most `a T^2`-order overshoot. The second is a moving average over `N` samples of the first
//! stage's output (the FIR smoother of Biagiotti and Melchiorri, 2012): an average of positions
//! keeps the velocity and acceleration bounds (a convex combination), and its third difference
//! is `(Δ²x_k - Δ²x_{k-N}) / N`, so with `|Δ²x| <= A T^2` the jerk is at most `2 A / (N T)`.
//! `N = ceil(2 A / (J T))` makes that at most `J`. The price is a delay of `(N - 1) T / 2`
//! (about `A / J`), which [`RateLimiter::step_ahead`] compensates by following the target
//! extrapolated that far ahead; `N = 1` (jerk limit `>= 2 A / T`, or infinite) is no smoothing
//! and no delay.
//! (A jerk-limited pursuit without delay was tried first: a deadbeat limiter with a third state
//! made steps ring.)
//!
//! The limits hold for the differences of the commands sent, per sample of the period given at
//! construction: velocity `Δp / T`, acceleration `Δ²p / T²`, jerk `Δ³p / T³`.
//!
//! The first stage also never runs past the leg bounds ([`RateLimiter::set_bounds`]): its speed
//! towards a bound is capped at the largest from which braking at the acceleration limit, one
//! decrement `A T` a sample, stops on the bound ([`braking_speed`]). A leg already faster than
//! that (enabled while moving, bounds moved) brakes harder, up to the emergency deceleration,
//! and the step reports it ([`RateLimiter::emergency_braked`]). Every position the first stage
//! takes is inside the bounds, so the moving average's are too (a convex combination).

use crate::error::{Error, Result};
use crate::pose::PerLeg;

/// The longest moving average (samples) of the jerk stage: bounds the memory (48 bytes a tap).
pub const MAX_JERK_TAPS: usize = 256;

/// Limits on the leg commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimits {
    /// Leg speed, m/s.
    pub velocity_m_s: f64,
    /// Leg acceleration, m/s^2.
    pub acceleration_m_s2: f64,
    /// Leg jerk, m/s^3 (`f64::INFINITY`: no jerk stage).
    pub jerk_m_s3: f64,
}

impl Default for RateLimits {
    /// Generous for the reference platform's drives (0.5 m/s, 20 m/s^2), and no jerk stage: a
    /// jerk limit belongs to the drives and the structure, and the samples it needs depend on the
    /// period (4000 m/s^3 is a 10-sample average at 1 kHz, 80 at 8 kHz). Set one where they need
    /// it; its delay is compensated (see [`RateLimiter::step_ahead`]). Not a default: a
    /// jerk-limited command cannot stop where the compliant pose stops at a workspace limit
    /// (from 0.2 m/s at 1000 m/s^3 it runs 2 mm on, measured at the box edge of
    /// `test_the_workspace_box_holds_the_compliant_platform_and_releases_it`; 0.7 mm at 4000).
    fn default() -> Self {
        Self {
            velocity_m_s: 0.5,
            acceleration_m_s2: 20.0,
            jerk_m_s3: f64::INFINITY,
        }
    }
}

impl RateLimits {
    /// Refuses non-positive or non-finite velocity and acceleration limits, a non-positive jerk
    /// limit, and a jerk limit that needs more than [`MAX_JERK_TAPS`] samples at period `t` (s).
    pub fn validate(&self, t: f64) -> Result<()> {
        for (field, v) in [
            ("supervisor.velocity_limit", self.velocity_m_s),
            ("supervisor.acceleration_limit", self.acceleration_m_s2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidParameter {
                    field,
                    value: v,
                    rule: "must be finite and > 0",
                });
            }
        }
        if !(self.jerk_m_s3 > 0.0) {
            return Err(Error::InvalidParameter {
                field: "supervisor.jerk_limit",
                value: self.jerk_m_s3,
                rule: "must be > 0 (inf: no jerk limit)",
            });
        }
        if self.taps(t) > MAX_JERK_TAPS {
            return Err(Error::InvalidParameter {
                field: "supervisor.jerk_limit",
                value: self.jerk_m_s3,
                rule: "too small for the period: needs jerk >= 2 acceleration / (256 period)",
            });
        }
        Ok(())
    }

    /// Length of the jerk stage's moving average at period `t` (s): `ceil(2 A / (J T))`, at
    /// least 1. Values beyond [`MAX_JERK_TAPS`] are refused by [`RateLimits::validate`].
    pub fn taps(&self, t: f64) -> usize {
        let n = 2.0 * self.acceleration_m_s2 / (self.jerk_m_s3 * t);
        if !(n > 1.0) {
            1
        } else if n > (MAX_JERK_TAPS + 1) as f64 {
            MAX_JERK_TAPS + 1
        } else {
            // Tolerate rounding: 2A/(JT) = 10.000000001 is 10 taps.
            libm::ceil(n - 1e-9) as usize
        }
    }

    /// The delay of the jerk stage at period `t` (s): `(N - 1) t / 2`, s.
    pub fn delay_s(&self, t: f64) -> f64 {
        (self.taps(t).min(MAX_JERK_TAPS) - 1) as f64 * t / 2.0
    }
}

/// The largest speed (m/s) at which a leg `distance_m` from a bound can move this sample and
/// still stop on the bound decelerating `deceleration_m_s2` at most, one decrement of
/// `u = a T` a sample, at period `t` (s). This is the exact inverse of the braking distance
/// `D(v) = T sum_j max(v - j u, 0)` (this sample's step included), so a leg on this curve
/// brakes by exactly `u` a sample and stops on the bound; 0 at or past the bound.
pub fn braking_speed(distance_m: f64, deceleration_m_s2: f64, t: f64) -> f64 {
    if !(distance_m > 0.0) {
        return 0.0;
    }
    if distance_m == f64::INFINITY {
        return f64::INFINITY;
    }
    let u = deceleration_m_s2 * t;
    // D((m + f) u) = T u (m + 1)(m / 2 + f), f in [0, 1): m from D(m u) <= d, then f.
    let s = distance_m / (t * u);
    let m = libm::floor((libm::sqrt(1.0 + 8.0 * s) - 1.0) / 2.0).max(0.0);
    let f = (s / (m + 1.0) - m / 2.0).clamp(0.0, 1.0);
    // Rounding can put a hair over the curve: take a part in 1e-12 off.
    (m + f) * u * (1.0 - 1e-12)
}

/// The limiter's state: the first stage's last command, rate and acceleration, the jerk
/// stage's history, and the last command sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimiter {
    limits: RateLimits,
    period_s: f64,
    taps: usize,
    target_m: PerLeg,
    position_m: PerLeg,
    velocity_m_s: PerLeg,
    acceleration_m_s2: PerLeg,
    /// First-stage positions, a ring of `taps` entries; `head` is the newest.
    history_m: [PerLeg; MAX_JERK_TAPS],
    head: usize,
    output_m: PerLeg,
    output_velocity_m_s: PerLeg,
    /// The last command's acceleration: the change of its rate over the period, m/s^2.
    output_acceleration_m_s2: PerLeg,
    /// Leg bounds the first stage never passes, m.
    lo_m: f64,
    hi_m: f64,
    /// Deceleration allowed beyond the limit to stay inside the bounds, m/s^2.
    emergency_m_s2: f64,
    /// Whether the last step braked harder than the acceleration limit.
    emergency: bool,
    /// Whether the last step's first stage did not land on its target (the velocity or
    /// acceleration limit, or the bounds, acted).
    acted: bool,
}

impl RateLimiter {
    /// A limiter for `limits` at period `t` (s), at rest at zero; refuses invalid limits.
    pub fn new(limits: RateLimits, t: f64) -> Result<Self> {
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::InvalidParameter {
                field: "period",
                value: t,
                rule: "must be finite and > 0",
            });
        }
        limits.validate(t)?;
        let mut lim = Self {
            limits,
            period_s: t,
            taps: limits.taps(t),
            target_m: PerLeg::zeros(),
            position_m: PerLeg::zeros(),
            velocity_m_s: PerLeg::zeros(),
            acceleration_m_s2: PerLeg::zeros(),
            history_m: [PerLeg::zeros(); MAX_JERK_TAPS],
            head: 0,
            output_m: PerLeg::zeros(),
            output_velocity_m_s: PerLeg::zeros(),
            output_acceleration_m_s2: PerLeg::zeros(),
            lo_m: f64::NEG_INFINITY,
            hi_m: f64::INFINITY,
            emergency_m_s2: limits.acceleration_m_s2,
            emergency: false,
            acted: false,
        };
        lim.reset_at(&PerLeg::zeros());
        Ok(lim)
    }

    /// The leg bounds `[lo_m, hi_m]` (m) the first stage never passes, and the deceleration
    /// (m/s^2, at least the acceleration limit) it may use beyond the limit to stay inside them.
    /// Unbounded until set.
    pub fn set_bounds(&mut self, lo_m: f64, hi_m: f64, emergency_m_s2: f64) {
        self.lo_m = lo_m;
        self.hi_m = hi_m;
        self.emergency_m_s2 = emergency_m_s2.max(self.limits.acceleration_m_s2);
    }

    /// Whether the last step had to brake harder than the acceleration limit (up to the
    /// emergency deceleration) to stay inside the bounds.
    pub fn emergency_braked(&self) -> bool {
        self.emergency
    }

    /// Whether the last [`RateLimiter::step`] changed its target: its first stage (velocity,
    /// acceleration, the bounds) did not land on it. The jerk stage's average is not counted:
    /// it changes every command by its curvature error, `a (N^2 - 1) T^2 / 24`.
    pub fn acted(&self) -> bool {
        self.acted
    }

    /// The limits.
    pub fn limits(&self) -> &RateLimits {
        &self.limits
    }

    /// Samples in the jerk stage's moving average (1: none).
    pub fn taps(&self) -> usize {
        self.taps
    }

    /// At rest at `position_m` (start from the measured legs: no jump).
    pub fn reset_at(&mut self, position_m: &PerLeg) {
        self.reset_moving(position_m, &PerLeg::zeros());
    }

    /// For a machine at `position_m` moving at `velocity_m_s` (the measured leg rates), so that
    /// enabling a moving machine causes no jump either: the history is laid along that motion
    /// so that the next command continues it from the measured position.
    /// The speed taken on is at most the velocity limit (a caller refuses to enable a machine
    /// moving faster, see the supervisor).
    pub fn reset_moving(&mut self, position_m: &PerLeg, velocity_m_s: &PerLeg) {
        let vmax = self.limits.velocity_m_s;
        let velocity_m_s = &velocity_m_s.map(|v| {
            if v.is_finite() {
                v.clamp(-vmax, vmax)
            } else {
                0.0
            }
        });
        self.emergency = false;
        let (t, n) = (self.period_s, self.taps);
        // The average of the history is one period back along the motion, and the first stage
        // runs (n - 1) / 2 periods ahead of the average.
        let newest = position_m - velocity_m_s * t + velocity_m_s * (t * (n - 1) as f64 / 2.0);
        // A ring with the newest at `head` = 0: the entry j samples older sits at (n - j) mod n,
        // so that the next write (at head + 1) replaces the oldest.
        for j in 0..n {
            self.history_m[(n - j) % n] = newest - velocity_m_s * (t * j as f64);
        }
        self.head = 0;
        self.target_m = newest;
        self.position_m = newest;
        self.velocity_m_s = *velocity_m_s;
        self.acceleration_m_s2 = PerLeg::zeros();
        self.output_m = position_m - velocity_m_s * t;
        self.output_velocity_m_s = *velocity_m_s;
        self.output_acceleration_m_s2 = PerLeg::zeros();
    }

    /// The first stage's largest leg speed, m/s (what a controlled stop ramps down).
    pub fn stage_speed(&self) -> f64 {
        self.velocity_m_s.amax()
    }

    /// The last command, m.
    pub fn position(&self) -> &PerLeg {
        &self.output_m
    }

    /// The last command's rate (its last difference over the period), m/s.
    pub fn velocity(&self) -> &PerLeg {
        &self.output_velocity_m_s
    }

    /// The feedforward that goes with the last command: its velocity at the sample's instant
    /// (m/s) and its acceleration (m/s^2), for drives that interpolate the next period as
    /// `p + v dt + a dt^2 / 2`.
    ///
    /// The command's rate ([`RateLimiter::velocity`]) is its last difference, the mean over
    /// the period that ended: half a period late. Sent as the velocity with no acceleration,
    /// the drives' interpolated command is piecewise linear, its velocity stepping by `a T` at
    /// every sample (a current ripple in step with the sampling, which the estimators read as
    /// a force proportional to the acceleration). With the jerk stage every command is the
    /// average, never the controller's own, so that was every sample: at 50 Hz and
    /// 1000 m/s^3 the momentum method's push z came out +17.7 % instead of +5.2 %. With the
    /// acceleration `a_k = (v_k - v_{k-1}) / T` and the velocity `v_k + a_k T / 2` (the
    /// derivative at `t_k` of the parabola through the last commands) the interpolation lands
    /// on the next command exactly while the acceleration stays, and is continuous in velocity.
    /// Both are kept within the limits (the velocity one `a T / 2` past the limit as it reaches
    /// it, the acceleration an emergency braking's).
    pub fn feedforward(&self) -> (PerLeg, PerLeg) {
        let (vmax, amax) = (self.limits.velocity_m_s, self.limits.acceleration_m_s2);
        let half = 0.5 * self.period_s;
        let a = self.output_acceleration_m_s2.map(|a| a.clamp(-amax, amax));
        let v = self
            .output_velocity_m_s
            .zip_map(&a, |v, a| (v + a * half).clamp(-vmax, vmax));
        (v, a)
    }

    /// One period towards `target_m`; returns the limited command (m) and its rate (m/s).
    pub fn step(&mut self, target_m: &PerLeg) -> (PerLeg, PerLeg) {
        self.step_with::<true>(target_m)
    }

    /// [`RateLimiter::step`], with (`FAST`) or without the shortcut of [`RateLimiter::advance`]
    /// far from the bounds (the same result bit for bit; without, for the test that says so).
    #[inline(always)]
    fn step_with<const FAST: bool>(&mut self, target_m: &PerLeg) -> (PerLeg, PerLeg) {
        self.emergency = false;
        let t = self.period_s;
        let (vmax, amax) = (self.limits.velocity_m_s, self.limits.acceleration_m_s2);
        for i in 0..6 {
            // Follow the target's own rate, and close the rest of the gap no faster than the
            // acceleration limit can still stop at the target.
            let v_target = ((target_m[i] - self.target_m[i]) / t).clamp(-vmax, vmax);
            let gap = target_m[i] - self.position_m[i] - v_target * t;
            let cap = libm::sqrt(2.0 * amax * gap.abs());
            let v_want = (v_target + (gap / t).clamp(-cap, cap)).clamp(-vmax, vmax);
            self.advance_with::<FAST>(i, v_want);
        }
        self.target_m = *target_m;
        self.acted = !((self.position_m - target_m).amax() < 1e-9);
        self.smooth()
    }

    /// [`RateLimiter::step`] with the jerk stage's delay compensated: the first stage follows
    /// the target extrapolated half the average's length ahead, `target + v D + a D^2 / 2` with
    /// `D = (N - 1) T / 2`, from the target's rate `velocity_m_s` (m/s) and acceleration
    /// `acceleration_m_s2` (m/s^2) (the controller's feedforward). A moving average of a smooth
    /// signal lags it by `D`, so the command then lands on the target itself, to
    /// `a (N^2 - 1) T^2 / 24` (4 um at 1 m/s^2, N = 10, 1 kHz). The limits hold whatever the
    /// extrapolation does: they bound the first stage's output and the average keeps them.
    /// Without a jerk stage (`N = 1`) this is [`RateLimiter::step`].
    pub fn step_ahead(
        &mut self,
        target_m: &PerLeg,
        velocity_m_s: &PerLeg,
        acceleration_m_s2: &PerLeg,
    ) -> (PerLeg, PerLeg) {
        let d = (self.taps - 1) as f64 * self.period_s / 2.0;
        if d == 0.0 {
            return self.step(target_m);
        }
        let ahead = target_m + velocity_m_s * d + acceleration_m_s2 * (0.5 * d * d);
        if ahead.as_slice().iter().all(|v| v.is_finite()) {
            self.step(&ahead)
        } else {
            self.step(target_m)
        }
    }

    /// One period of a controlled stop: the first stage's rate ramps to zero at the given
    /// deceleration (m/s^2, at most the acceleration limit), the position follows.
    pub fn stop_step(&mut self, deceleration_m_s2: f64) -> (PerLeg, PerLeg) {
        self.emergency = false;
        let dv_max = deceleration_m_s2.min(self.limits.acceleration_m_s2) * self.period_s;
        for i in 0..6 {
            let v = self.velocity_m_s[i];
            let v_new = v - dv_max.min(v.abs()) * v.signum();
            self.advance(i, v_new);
        }
        self.target_m = self.position_m;
        self.smooth()
    }

    /// One period of coasting (a sample held back by the supervisor): the first stage keeps
    /// its rate, as cyclic-synchronous drives extrapolate over a lost frame; its acceleration
    /// goes to zero. A command at rest stays put.
    pub fn coast_step(&mut self) -> (PerLeg, PerLeg) {
        self.emergency = false;
        for i in 0..6 {
            let v = self.velocity_m_s[i];
            self.advance(i, v);
        }
        self.target_m = self.position_m;
        self.smooth()
    }

    /// Keeps the command inside `[lo, hi]` (m): a leg whose first stage or output is outside is
    /// put on the bound at rest, its history with it, so the limiter's state never runs on
    /// beyond what was sent (an output held at a bound while the state moved would later
    /// jump to the state's speed). Returns the command and its rate.
    pub fn clamp(&mut self, lo: f64, hi: f64) -> (PerLeg, PerLeg) {
        for i in 0..6 {
            let out = self.output_m[i];
            let stage = self.position_m[i];
            if !(out >= lo && out <= hi && stage >= lo && stage <= hi) {
                let b = out.clamp(lo, hi);
                self.position_m[i] = b;
                self.target_m[i] = b;
                self.velocity_m_s[i] = 0.0;
                self.acceleration_m_s2[i] = 0.0;
                for h in self.history_m[..self.taps].iter_mut() {
                    h[i] = b;
                }
                self.output_m[i] = b;
                self.output_velocity_m_s[i] = 0.0;
                self.output_acceleration_m_s2[i] = 0.0;
            }
        }
        (self.output_m, self.output_velocity_m_s)
    }

    /// Whether the command has come to rest: both stages at rest and the history settled.
    pub fn at_rest(&self) -> bool {
        self.velocity_m_s.amax() == 0.0 && self.output_velocity_m_s.amax() == 0.0
    }

    /// First stage, leg `i`: the rate moves towards `v_want` within the acceleration limit and
    /// never faster towards a bound than [`braking_speed`] allows; a leg already too fast for
    /// that brakes harder, up to the emergency deceleration (flagged), and the position is kept
    /// on the bound if even that is not enough.
    fn advance(&mut self, i: usize, v_want: f64) {
        self.advance_with::<true>(i, v_want)
    }

    /// [`RateLimiter::advance`]; with `FAST`, a leg far enough from both bounds skips the two
    /// [`braking_speed`]s (a square root, a floor and four divisions each: most of the
    /// limiter's cost) when neither can bind: the same result bit for bit.
    ///
    /// Whatever the braking curve, the rate taken lies within `V = max(|v_want|, |v_prev| +
    /// a T)`. The braking distance of a speed `v = (m + f) u` (`u = a T`, m whole, f in
    /// [0, 1)), `D(v) = T u (m + 1)(m / 2 + f)`, is at most `T (v^2 / (2 u) + v)` (the
    /// difference is `T u (f^2 + m) / 2 >= 0`). So where `T (V'^2 / (2 u) + V') <= d` for
    /// both distances d to the bounds, with `V'` V raised by a part in 1e9 (more than
    /// `braking_speed`'s part in 1e12 taken off and every rounding on the way), both braking
    /// speeds are at least V: the `min(up)` and `max(down)` below change nothing, and no leg
    /// is too fast for them. Non-finite rates take the full path.
    #[inline(always)]
    fn advance_with<const FAST: bool>(&mut self, i: usize, v_want: f64) {
        let t = self.period_s;
        let amax = self.limits.acceleration_m_s2;
        let v_prev = self.velocity_m_s[i];
        let p = self.position_m[i];
        let (d_hi, d_lo) = (self.hi_m - p, p - self.lo_m);
        if FAST && v_want.is_finite() && v_prev.is_finite() {
            let u = amax * t;
            let speed = v_want.abs().max(v_prev.abs() + u) * (1.0 + 1e-9);
            let distance = t * (speed * speed / (2.0 * u) + speed);
            // (False for NaN distances: the full path.)
            if distance <= d_hi.min(d_lo) * (1.0 - 1e-9) {
                let v = v_want.min(v_prev + amax * t).max(v_prev - amax * t);
                self.finish_advance(i, p, v, v_prev);
                return;
            }
        }
        let up = braking_speed(d_hi, amax, t);
        let down = -braking_speed(d_lo, amax, t);
        // min/max, not clamp: nothing here may panic, whatever the inputs.
        let mut v = v_want
            .min(up)
            .max(down)
            .min(v_prev + amax * t)
            .max(v_prev - amax * t);
        // (A leg on the braking curve stays on it to rounding: no flag for that.)
        let tol = 1e-9 * amax * t;
        if v > up + tol || v < down - tol {
            // Too fast to stop on the bound at the limit: the constant deceleration that stops
            // there, v^2 / (2 d), at least the limit and at most the emergency value.
            let ae = self.emergency_m_s2;
            let (d, speed) = if v > up {
                (d_hi, v_prev)
            } else {
                (d_lo, -v_prev)
            };
            let need = if d > 0.0 {
                speed * speed / (2.0 * d)
            } else {
                ae
            };
            let a = need.max(amax).min(ae);
            let cap = braking_speed(d, a, t).max(speed - ae * t);
            let limited = (speed - amax * t).min(cap);
            v = if v > up { limited } else { -limited };
            self.emergency = true;
        }
        self.finish_advance(i, p, v, v_prev);
    }

    /// The end of [`RateLimiter::advance`] at the rate `v` chosen for leg `i` (at `p`, from
    /// `v_prev`): kept on the bounds, and the first stage moved on.
    #[inline(always)]
    fn finish_advance(&mut self, i: usize, p: f64, mut v: f64, v_prev: f64) {
        let t = self.period_s;
        let next = p + v * t;
        if !(next >= self.lo_m && next <= self.hi_m) && p >= self.lo_m && p <= self.hi_m {
            // Not even the emergency deceleration stops it in time: stop on the bound.
            let b = next.max(self.lo_m).min(self.hi_m);
            v = (b - p) / t;
            self.emergency = true;
        }
        self.acceleration_m_s2[i] = (v - v_prev) / t;
        self.velocity_m_s[i] = v;
        self.position_m[i] += v * t;
    }

    /// Jerk stage: the moving average of the first stage's last `taps` positions (summed
    /// afresh each sample: no drift).
    fn smooth(&mut self) -> (PerLeg, PerLeg) {
        let n = self.taps;
        let previous_velocity = self.output_velocity_m_s;
        if n == 1 {
            self.output_m = self.position_m;
            self.output_velocity_m_s = self.velocity_m_s;
            self.output_acceleration_m_s2 = self.acceleration_m_s2;
            return (self.output_m, self.output_velocity_m_s);
        }
        self.head = (self.head + 1) % n;
        self.history_m[self.head] = self.position_m;
        // One pass: the sum, and whether the history has settled on the newest position (then
        // the command is at rest to the last bit, not to the average's rounding).
        let mut sum = PerLeg::zeros();
        let mut settled = true;
        for h in &self.history_m[..n] {
            sum += h;
            settled &= *h == self.position_m;
        }
        let out = if settled {
            self.position_m
        } else {
            sum / n as f64
        };
        self.output_velocity_m_s = if settled && self.velocity_m_s.amax() == 0.0 {
            PerLeg::zeros()
        } else {
            (out - self.output_m) / self.period_s
        };
        self.output_acceleration_m_s2 =
            (self.output_velocity_m_s - previous_velocity) / self.period_s;
        self.output_m = out;
        (self.output_m, self.output_velocity_m_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A uniform number in [0, 1) from a 64-bit LCG (no dependency, the same sequence on every
    /// machine).
    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The shortcut far from the bounds (`advance_with::<true>`) gives what the full braking
    /// curve gives, bit for bit: targets that jump, sweep and sit on and beyond the bounds, at
    /// several periods and limits, legs near the bounds and far from them, and bounds moved
    /// under a moving leg (the emergency braking).
    #[test]
    fn the_shortcut_far_from_the_bounds_changes_no_command() {
        let mut rng = 7u64;
        let (mut shortcuts, mut near, mut emergencies) = (0usize, 0usize, 0usize);
        for case in 0..60 {
            let t = [1e-3, 2e-4, 0.02][case % 3];
            let limits = RateLimits {
                velocity_m_s: 0.05 + uniform(&mut rng),
                acceleration_m_s2: 0.5 + 40.0 * uniform(&mut rng),
                jerk_m_s3: f64::INFINITY,
            };
            let mut fast = RateLimiter::new(limits, t).unwrap();
            let (lo, hi) = (0.4, 0.4 + 0.05 + 0.3 * uniform(&mut rng));
            fast.set_bounds(lo, hi, 3.0 * limits.acceleration_m_s2);
            let mid = PerLeg::repeat(0.5 * (lo + hi));
            fast.reset_moving(&mid, &PerLeg::from_fn(|i, _| 0.1 * i as f64 - 0.25));
            let mut full = fast;
            for k in 0..3000 {
                if k == 1500 {
                    // Bounds moved in while the legs move: some are now too fast to stop.
                    let (lo2, hi2) = (lo + 0.3 * (hi - lo), hi - 0.3 * (hi - lo));
                    fast.set_bounds(lo2, hi2, 3.0 * limits.acceleration_m_s2);
                    full.set_bounds(lo2, hi2, 3.0 * limits.acceleration_m_s2);
                }
                let target = PerLeg::from_fn(|i, _| {
                    let phase = 1e-3 * k as f64 * (1.0 + i as f64);
                    match (k / 400 + i) % 3 {
                        0 => lo - 0.02 + (hi - lo + 0.04) * uniform(&mut rng),
                        1 => 0.5 * (lo + hi) + 0.6 * (hi - lo) * libm::sin(phase * 20.0),
                        _ => hi + 0.01 * libm::cos(phase),
                    }
                });
                for i in 0..6 {
                    let u = limits.acceleration_m_s2 * t;
                    let v = fast.velocity_m_s[i].abs() + u;
                    let d = (fast.hi_m - fast.position_m[i]).min(fast.position_m[i] - fast.lo_m);
                    if t * (v * v / (2.0 * u) + v) <= d {
                        shortcuts += 1;
                    } else {
                        near += 1;
                    }
                }
                let a = fast.step_with::<true>(&target);
                let b = full.step_with::<false>(&target);
                assert_eq!(
                    fast.emergency_braked(),
                    full.emergency_braked(),
                    "{case} {k}"
                );
                emergencies += usize::from(full.emergency_braked());
                for i in 0..6 {
                    assert_eq!(a.0[i].to_bits(), b.0[i].to_bits(), "case {case}, step {k}");
                    assert_eq!(a.1[i].to_bits(), b.1[i].to_bits(), "case {case}, step {k}");
                }
                assert_eq!(fast, full, "case {case}, step {k}");
            }
        }
        // Both paths taken, and the bounds' braking in play.
        assert!(shortcuts > 10_000 && near > 10_000, "{shortcuts} / {near}");
        assert!(emergencies > 10, "{emergencies}");
    }
}
