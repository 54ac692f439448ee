//! Whether a residual the freeze holds is the model's friction error, not a push.
//!
//! A machine far from its file reads its friction error as a force from its first motion on,
//! above the freeze's fixed level (`super::freeze`): held frozen as a contact, it was never
//! learnt (measured: a MuJoCo plant with 30 % more friction than its file and a breakaway the
//! file lacks ran 104 mm off its free sine for good, the supervisor Running). Its shape tells
//! it from a push: along each leg the friction error follows the leg's direction of motion
//! (`e_i = -(dc s_i + db v_i + dst st_i)`, `s_i` the Coulomb direction), so over a stretch in
//! which the leg moves both ways it flips with the leg; a push is a force fixed in the base
//! (or slowly changing), whose share along a leg does not flip when the leg reverses.
//!
//! The evidence, over the samples held frozen since the learning was last free for
//! [`EVIDENCE_GAP_S`] (a friction error passes zero where a leg reverses, and the learning is
//! free there for a while: 0.6 s on paper-1khz with 30 % more friction): for each leg that
//! moves (faster than the adaptation's `min_speed`), the time it moved, the balance of its
//! directions, and the least-squares fit of the residual
//! along it to `a_i d_i + c_i`, `d_i` its Coulomb direction through the estimate's filter (the
//! adaptation's regressor `psi_0`): `a_i` the friction's share that flips with the leg, `c_i`
//! what does not (a push's share, an offset). It shows friction when at least one leg moved,
//! every leg that moved did so for [`EVIDENCE_MIN_S`] with its minority direction at least
//! [`EVIDENCE_BALANCE`] of its motion, the fit explains at least [`EVIDENCE_FIT`] of the
//! residual's square over the moving legs, and what does not flip is at most
//! [`EVIDENCE_CONSTANT`] of what does (`sum c_i^2 <= share^2 sum a_i^2`; `a_i` of either sign:
//! the machine's friction may be above or below its file's). A push held while the legs move
//! one way is refused by the balance; one held through a reversal by its constant share (a
//! 40 N push along z on a slow x sine whose breakaway error flipped beside it was lifted and
//! learnt by a correlation test without it).

use crate::pose::PerLeg;

/// The evidence is forgotten once the learning has been free this long, s.
pub const EVIDENCE_GAP_S: f64 = 2.0;

/// Each leg that moved must have moved at least this long in the evidence, s.
pub const EVIDENCE_MIN_S: f64 = 1.0;

/// ... with its minority direction at least this share of its motion (time weighted by the
/// Coulomb direction's magnitude): the leg reversed and moved back a while.
pub const EVIDENCE_BALANCE: f64 = 0.2;

/// The least share of the residual's square (over the moving legs) the fit `a_i d_i + c_i`
/// explains.
pub const EVIDENCE_FIT: f64 = 0.8;

/// The largest share of what does not flip against what does, `|c| <= share |a|`.
pub const EVIDENCE_CONSTANT: f64 = 0.25;

/// The sums over the samples held frozen (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionEvidence {
    /// Per leg: the time it moved, s.
    moved_s: [f64; 6],
    /// Per leg: the sum of its Coulomb direction times the period, s (signed).
    direction_s: [f64; 6],
    /// Per leg: the sum of the direction's magnitude times the period, s.
    magnitude_s: [f64; 6],
    /// Per leg: the sum of the direction squared times the period, s.
    direction2_s: [f64; 6],
    /// Per leg: the sum of the residual times the period, N s.
    residual_s: [f64; 6],
    /// Per leg: the sum of the residual times the direction times the period, N s.
    cross_s: [f64; 6],
    /// Per leg: the sum of the residual squared times the period, N^2 s.
    residual2_s: [f64; 6],
    /// How long the learning has been free since the last sample held, s.
    free_s: f64,
}

impl Default for FrictionEvidence {
    fn default() -> Self {
        Self::new()
    }
}

impl FrictionEvidence {
    /// No samples.
    pub const fn new() -> Self {
        Self {
            moved_s: [0.0; 6],
            direction_s: [0.0; 6],
            magnitude_s: [0.0; 6],
            direction2_s: [0.0; 6],
            residual_s: [0.0; 6],
            cross_s: [0.0; 6],
            residual2_s: [0.0; 6],
            free_s: 0.0,
        }
    }

    /// Forget the samples.
    pub fn clear(&mut self) {
        *self = Self::new();
    }

    /// One sample of `dt_s` (s) on which the learning was free: the samples are forgotten once
    /// that has lasted [`EVIDENCE_GAP_S`].
    pub fn free(&mut self, dt_s: f64) {
        if self.moved_s == [0.0; 6] {
            return;
        }
        self.free_s += dt_s.max(0.0);
        if !(self.free_s < EVIDENCE_GAP_S) {
            self.clear();
        }
    }

    /// One sample held frozen, `dt_s` (s) long: the residual along each leg (N, the raw
    /// estimate less the tare), each leg's Coulomb direction through the estimate's filter,
    /// and each leg's rate (m/s; the reference's in a loop) against `min_speed_m_s`. Samples
    /// that are not finite are skipped.
    pub fn add(
        &mut self,
        residual_n: &PerLeg,
        direction: &[f64; 6],
        leg_rates_m_s: &PerLeg,
        min_speed_m_s: f64,
        dt_s: f64,
    ) {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return;
        }
        self.free_s = 0.0;
        for i in 0..6 {
            let (r, d, v) = (residual_n[i], direction[i], leg_rates_m_s[i]);
            if !(r.is_finite() && d.is_finite() && libm::fabs(v) > min_speed_m_s) {
                continue;
            }
            self.moved_s[i] += dt_s;
            self.direction_s[i] += d * dt_s;
            self.magnitude_s[i] += libm::fabs(d) * dt_s;
            self.direction2_s[i] += d * d * dt_s;
            self.residual_s[i] += r * dt_s;
            self.cross_s[i] += r * d * dt_s;
            self.residual2_s[i] += r * r * dt_s;
        }
    }

    /// Whether the samples show the model's friction error (see the module doc).
    pub fn shows_friction(&self) -> bool {
        let (mut flips, mut stays, mut explained, mut total) = (0.0, 0.0, 0.0, 0.0);
        let mut any = false;
        for i in 0..6 {
            let t = self.moved_s[i];
            if t == 0.0 {
                continue;
            }
            let m = self.magnitude_s[i];
            let minority = 0.5 * (m - libm::fabs(self.direction_s[i]));
            if !(t >= EVIDENCE_MIN_S && minority >= EVIDENCE_BALANCE * m) {
                return false;
            }
            // [sum d^2, sum d; sum d, t] [a; c] = [sum r d; sum r].
            let (dd, d1) = (self.direction2_s[i], self.direction_s[i]);
            let (rd, r1) = (self.cross_s[i], self.residual_s[i]);
            let det = dd * t - d1 * d1;
            if !(det > 0.0) {
                return false;
            }
            let a = (rd * t - d1 * r1) / det;
            let c = (dd * r1 - d1 * rd) / det;
            flips += a * a;
            stays += c * c;
            explained += a * rd + c * r1;
            total += self.residual2_s[i];
            any = true;
        }
        any && total > 0.0
            && explained >= EVIDENCE_FIT * total
            && stays <= EVIDENCE_CONSTANT * EVIDENCE_CONSTANT * flips
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two legs on a sine of 4 s period (0.5 m/s amplitude) for `seconds` at 1 ms, leg 2
    /// opposite to leg 1; `residual(t, direction)` along each.
    fn run(seconds: f64, residual: impl Fn(f64, f64) -> f64) -> FrictionEvidence {
        let mut e = FrictionEvidence::new();
        let n = (seconds / 1e-3) as usize;
        for k in 0..n {
            let t = k as f64 * 1e-3;
            let v = 0.5 * libm::cos(2.0 * core::f64::consts::PI * t / 4.0);
            let rates = PerLeg::from_row_slice(&[v, -v, 0.0, 0.0, 0.0, 0.0]);
            let mut dir = [0.0; 6];
            let mut r = PerLeg::zeros();
            for i in 0..2 {
                dir[i] = libm::tanh(rates[i] / 0.01);
                r[i] = residual(t, dir[i]);
            }
            e.add(&r, &dir, &rates, 0.005, 1e-3);
        }
        e
    }

    #[test]
    fn a_friction_error_across_a_reversal_shows_friction() {
        // 15 N Coulomb too low in the file, noise-free, over 1 s before and 1.5 s after the
        // reversal at 1 s: friction.
        assert!(run(2.5, |_, d| -15.0 * d).shows_friction());
        // The file's friction too high: the other sign, friction too.
        assert!(run(2.5, |_, d| 15.0 * d).shows_friction());
    }

    #[test]
    fn one_direction_only_shows_nothing() {
        // Before the first reversal (at 1 s) a Coulomb error is one constant per leg, as a
        // push's share or an offset is.
        assert!(!run(0.99, |_, d| -15.0 * d).shows_friction());
    }

    #[test]
    fn a_push_held_through_a_reversal_is_no_friction() {
        // A constant share along each leg: it does not flip.
        assert!(!run(2.5, |_, _| 40.0).shows_friction());
        // A push with a larger friction error flipping beside it: its share still stays.
        assert!(!run(2.5, |_, d| 7.0 - 10.0 * d).shows_friction());
        // A small constant beside the friction error (an offset the tare left): friction.
        assert!(run(2.5, |_, d| 2.0 - 15.0 * d).shows_friction());
    }

    #[test]
    fn a_residual_the_fit_does_not_explain_is_no_friction() {
        // A residual that swings on its own (a person's force, not the legs' motion).
        assert!(!run(2.5, |t, d| 30.0 * libm::sin(7.0 * t) - 3.0 * d).shows_friction());
    }

    #[test]
    fn a_leg_that_never_moves_is_left_out_and_nothing_moving_shows_nothing() {
        assert!(!FrictionEvidence::new().shows_friction());
        let mut e = run(2.5, |_, d| -15.0 * d);
        // A leg at rest adds nothing, whatever its residual.
        let r = PerLeg::from_row_slice(&[0.0, 0.0, 50.0, 0.0, 0.0, 0.0]);
        e.add(&r, &[0.0; 6], &PerLeg::zeros(), 0.005, 1e-3);
        assert!(e.shows_friction());
        e.clear();
        assert!(!e.shows_friction());
    }

    #[test]
    fn a_free_spell_at_a_reversal_keeps_the_evidence_a_long_one_forgets_it() {
        let mut e = run(2.5, |_, d| -15.0 * d);
        let before = e;
        for _ in 0..1500 {
            e.free(1e-3);
        }
        assert!(e.shows_friction());
        // A sample held again: the gap starts over.
        let rates = PerLeg::from_row_slice(&[0.5, -0.5, 0.0, 0.0, 0.0, 0.0]);
        let r = PerLeg::from_row_slice(&[-15.0, 15.0, 0.0, 0.0, 0.0, 0.0]);
        e.add(&r, &[1.0, -1.0, 0.0, 0.0, 0.0, 0.0], &rates, 0.005, 1e-3);
        for _ in 0..1500 {
            e.free(1e-3);
        }
        assert!(e.shows_friction());
        for _ in 0..600 {
            e.free(1e-3);
        }
        assert!(!e.shows_friction());
        assert_eq!(e, FrictionEvidence::new());
        assert_ne!(before, e);
    }

    #[test]
    fn non_finite_samples_are_skipped() {
        let mut e = run(2.5, |_, d| -15.0 * d);
        let before = e;
        let r = PerLeg::from_row_slice(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let rates = PerLeg::from_row_slice(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        e.add(&r, &[1.0; 6], &rates, 0.005, 1e-3);
        e.add(&r, &[1.0; 6], &rates, 0.005, f64::NAN);
        assert_eq!(e, before);
    }
}
