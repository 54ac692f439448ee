//! The lag of the drives' reported currents, a known first-order filter's, undone
//! (docs/estimation.md, "Drives that filter their reported current").
//!
//! Some servo drives report their current (CiA 402 0x6078) through a first-order filter of
//! time constant `tau`; every estimator compares that current with what the motion needs now,
//! so at a reference's corner (the drives' whole answer to a velocity step, 2 kN a leg of
//! inertial force on the reference platform) the lag reads as a force: a 0.5 ms filter at
//! 1 kHz read 147-223 N and stopped every method on the contact limit, against 20-71 N
//! without it (corrected: 12-91 N). Unlike the velocities' lag ([`super::velocity_lag`]) it cannot be measured
//! from the measurements alone (the current's relation to the motion is the model, whose
//! error it would take), so it is a setting: the drive's filter constant.
//!
//! The inversion is exact for a current that is constant over each period, as a
//! position-mode drive's is between the commands it gets at each sample (its current loop
//! answers a new command within a fraction of a period): over a period `T` with current `c`
//! the filtered current `f` goes from `f0` to `f1 = c + (f0 - c) a`, `a = exp(-T / tau)`, and
//! its mean, what the drive reports, is `m = c + (f0 - c) b`, `b = (tau / T) (1 - a)`; so
//! `c = (m - b f0) / (1 - b)`, with `f` carried from report to report. The price is noise:
//! the inversion's gain on white current noise is 2.2 at `tau = T / 2` and 13.7 at `tau = 2 T`
//! (its pole `a - (1 - a) b / (1 - b)` nears -1 as `tau / T` grows), so a lag beyond
//! [`MAX_PERIODS`] periods is refused. A lead on the reports (`m_k + (tau / T) (m_k -
//! m_{k-1})`, exact on a ramp) was measured and not kept: at 2 ms and 1 kHz it left the ramp's
//! corner at 130-178 N from positions where this left 27-92 N (both before the simulated
//! filter's half-step fix).

use crate::error::{Error, Result};
use crate::pose::PerLeg;

/// The largest lag corrected, in controller periods: beyond, the inversion's noise gain
/// (13.7 at 2) swamps what it corrects; turn the drive's filter down or raise the rate.
pub const MAX_PERIODS: f64 = 2.0;

/// The longest controller period at which a lag is corrected, s (the velocity lag's bound,
/// and its tolerance on a period's float value). Over a longer one the current is not
/// constant over a period, the inversion's model: measured at 50 Hz, a corrected 2 ms filter
/// drove the loop into an oscillation at half the rate at the push and stopped every method,
/// where uncorrected it ran as without a filter; at 200 and 400 Hz 2-5 ms filters stopped
/// every method uncorrected and none corrected.
pub const MAX_PERIOD_S: f64 = super::velocity_lag::AUTO_MAX_PERIOD_S;

/// How far beyond [`MAX_PERIOD_S`] a period may be, a fraction (float time stamps).
pub const PERIOD_TOLERANCE: f64 = super::velocity_lag::PERIOD_TOLERANCE;

/// One step of a first-order filter `tau f' + f = u` with its input held over the step: from
/// `f0` to `u + (f0 - u) a`, with the mean `u + (f0 - u) b` over the step, `a = exp(-dt / tau)`,
/// `b = (tau / dt) (1 - a)`. The simulated drives' report filters (`sim::plant`) step it and
/// [`CurrentLag`] inverts it: one step, so that the correction is the filter's exact inverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldStep {
    /// The step's length, s (0 before the first).
    dt_s: f64,
    /// `1 - a`.
    alpha: f64,
    /// `b`.
    b: f64,
}

impl HeldStep {
    /// Factors to be set by the first [`HeldStep::set`].
    pub const UNSET: Self = Self {
        dt_s: 0.0,
        alpha: 0.0,
        b: 0.0,
    };

    /// The factors for time constant `tau_s` (s, > 0) over a step of `dt_s` (s, > 0),
    /// recomputed only when the step's length changes.
    pub fn set(&mut self, tau_s: f64, dt_s: f64) {
        if self.dt_s != dt_s {
            let a = libm::exp(-dt_s / tau_s);
            *self = Self {
                dt_s,
                alpha: 1.0 - a,
                b: tau_s / dt_s * (1.0 - a),
            };
        }
    }

    /// The filter's value at the step's end, from `f0` with input `u` held.
    pub fn end(&self, f0: &PerLeg, u: &PerLeg) -> PerLeg {
        f0 + (u - f0) * self.alpha
    }

    /// The filter's mean over the step, from `f0` with input `u` held.
    pub fn mean(&self, f0: &PerLeg, u: &PerLeg) -> PerLeg {
        u + (f0 - u) * self.b
    }

    /// The input held over the step, from the filter's mean over it and `f0`:
    /// [`HeldStep::mean`]'s inverse.
    pub fn input_from_mean(&self, mean: &PerLeg, f0: &PerLeg) -> PerLeg {
        (mean - f0 * self.b) / (1.0 - self.b)
    }
}

/// A known lag of the reported currents, and the drives' filter as reconstructed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentLag {
    /// The filter's time constant, s (0: no correction).
    tau_s: f64,
    /// The drives' filtered current at the last report, as reconstructed, A.
    filtered_a: PerLeg,
    /// The filter's step over the last interval.
    step: HeldStep,
}

impl CurrentLag {
    /// A lag of `tau_s` (s, from 0, none, to [`MAX_PERIODS`] times `nominal_period_s`).
    /// Refused outside, naming `estimator.current_lag`.
    pub fn new(tau_s: f64, nominal_period_s: f64) -> Result<Self> {
        if !(tau_s >= 0.0 && tau_s <= MAX_PERIODS * nominal_period_s) {
            return Err(Error::InvalidParameter {
                field: "estimator.current_lag",
                value: tau_s,
                rule: "must be >= 0 s and at most twice the period (the inversion's noise \
                       gain is 14 there)",
            });
        }
        if tau_s > 0.0 && nominal_period_s > MAX_PERIOD_S * (1.0 + PERIOD_TOLERANCE) {
            return Err(Error::InvalidParameter {
                field: "estimator.current_lag",
                value: tau_s,
                rule: "is corrected only at controller periods up to 5 ms: over a longer one \
                       the drives' current is not constant (their velocity loops answer each \
                       command over tens of ms); set 0",
            });
        }
        Ok(Self {
            tau_s,
            filtered_a: PerLeg::zeros(),
            step: HeldStep::UNSET,
        })
    }

    /// The lag corrected, s.
    pub fn tau_s(&self) -> f64 {
        self.tau_s
    }

    /// The period's currents without the filter's lag, A, from the reported `currents_a`
    /// (`dt_s` after the last report; `previous`: there was one since the observer's start or
    /// resynchronization, else the filter is taken as settled at the report).
    pub fn currents(&mut self, currents_a: &PerLeg, dt_s: f64, previous: bool) -> PerLeg {
        if !(previous && dt_s > 0.0) {
            self.filtered_a = *currents_a;
            return *currents_a;
        }
        self.step.set(self.tau_s, dt_s);
        let c = self.step.input_from_mean(currents_a, &self.filtered_a);
        self.filtered_a = self.step.end(&self.filtered_a, &c);
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Period means of `i` through a first-order filter of `tau`, integrated finely (the
    /// simulated drive's report, `plant.drive.current_filter`).
    fn filtered_means(i: impl Fn(f64) -> f64, tau: f64, period: f64, n: usize) -> Vec<f64> {
        let steps = 1000;
        let h = period / steps as f64;
        let (mut f, mut out) = (i(0.0), Vec::new());
        for k in 0..n {
            let mut sum = 0.0;
            for s in 0..steps {
                let t = (k * steps + s) as f64 * h;
                // The input held at the step's midpoint, the step's mean by the trapezoid.
                let before = f;
                f += (i(t + 0.5 * h) - f) * (1.0 - libm::exp(-h / tau));
                sum += 0.5 * (before + f);
            }
            out.push(sum / steps as f64);
        }
        out
    }

    fn corrected(means: &[f64], tau: f64, period: f64) -> Vec<f64> {
        let mut lag = CurrentLag::new(tau, period).unwrap();
        let c: Vec<f64> = means
            .iter()
            .enumerate()
            .map(|(k, m)| lag.currents(&PerLeg::repeat(*m), period, k > 0)[0])
            .collect();
        c
    }

    #[test]
    fn a_current_step_at_a_sample_is_recovered_where_the_report_lags() {
        // A drive's answer to a new command: 4 A more from the 10th period on.
        let (tau, period) = (2e-3, 1e-3);
        let step = |t: f64| if t < 10.0 * period { 3.0 } else { 7.0 };
        let means = filtered_means(step, tau, period, 30);
        let c = corrected(&means, tau, period);
        for (k, ck) in c.iter().enumerate() {
            let truth = if k < 10 { 3.0 } else { 7.0 };
            // The fine integration's own error is below 1e-6 A.
            assert!((ck - truth).abs() < 1e-5, "{k}: {ck} vs {truth}");
        }
        // Uncorrected, the report at the step is 3.15 A short, 1.91 A a period later.
        assert!(
            (truth_gap(&means, 10) - 3.15).abs() < 0.01,
            "{}",
            truth_gap(&means, 10)
        );
        assert!(
            (truth_gap(&means, 11) - 1.91).abs() < 0.01,
            "{}",
            truth_gap(&means, 11)
        );
    }

    fn truth_gap(means: &[f64], k: usize) -> f64 {
        7.0 - means[k]
    }

    #[test]
    fn a_ramp_is_followed_within_a_hundredth_of_its_lag() {
        // Within a period the current is not constant on a ramp: what is left of the 80 mA the
        // report lags by (40 A/s over 2 ms) alternates and decays with the inversion's pole.
        let (tau, period) = (2e-3, 1e-3);
        let ramp = |t: f64| 3.0 + 40.0 * t;
        let means = filtered_means(ramp, tau, period, 60);
        let c = corrected(&means, tau, period);
        for (k, ck) in c.iter().enumerate().skip(40) {
            let truth = ramp((k as f64 + 0.5) * period);
            assert!((ck - truth).abs() < 8e-4, "{k}: {ck} vs {truth}");
            assert!((means[k] - truth + 40.0 * tau).abs() < 1e-6, "{k}");
        }
    }

    #[test]
    fn no_lag_passes_the_currents_unchanged_and_out_of_range_is_refused() {
        let mut none = CurrentLag::new(0.0, 1e-3).unwrap();
        let c = PerLeg::from_fn(|i, _| i as f64 - 2.5);
        assert_eq!(none.currents(&c, 1e-3, false), c);
        assert!((none.currents(&(c * 2.0), 1e-3, true) - c * 2.0).norm() < 1e-15);
        for bad in [-1e-6, 2.0001e-3, f64::NAN, f64::INFINITY] {
            let e = CurrentLag::new(bad, 1e-3).unwrap_err();
            assert!(std::format!("{e}").contains("estimator.current_lag"), "{e}");
        }
        assert!(CurrentLag::new(2e-3, 1e-3).is_ok() && CurrentLag::new(1e-2, 5e-3).is_ok());
        // Not at 50 Hz (none may be set there).
        let e = CurrentLag::new(2e-3, 0.02).unwrap_err();
        assert!(std::format!("{e}").contains("up to 5 ms"), "{e}");
        assert!(CurrentLag::new(0.0, 0.02).is_ok());
        // The first report after a start is taken as it is, the filter as settled there.
        let mut lag = CurrentLag::new(1e-3, 1e-3).unwrap();
        assert_eq!(lag.currents(&c, 1e-3, false), c);
        assert!((lag.currents(&c, 1e-3, true) - c).norm() < 1e-14);
    }
}
