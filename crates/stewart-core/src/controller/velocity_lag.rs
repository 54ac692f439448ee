//! The lag of the drives' reported velocities behind their positions, measured online and
//! corrected (docs/estimation.md, "The velocities, too, must be the sample's").
//!
//! Many servo drives report their velocity loop's filtered feedback (CiA 402 0x606C), which lags
//! the position they report with it by the filter's time constant. With
//! `accelerations = "drive_velocities"` the estimators difference those velocities: a lag `tau`
//! reads `M tau` times the jerk as a force, which at a reference's corner is the drives' whole
//! answer to a velocity step (a 0.5 ms filter at 1 kHz: 147-275 N, every method stopped on the
//! contact limit, against 25-71 N without it).
//!
//! The lag is kinematic, so it is measured whatever the forces: over each interval the positions
//! moved `(l_k - l_{k-1}) / T`, and the velocities reported at its ends average
//! `(v_k + v_{k-1}) / 2`; for velocities that lag by `tau` the difference is `tau a` to first
//! order, `a = (v_k - v_{k-1}) / T`. The lag is the least-squares slope over every leg, with a
//! forgetting time of [`FORGETTING_S`], and its standard error from the residual (a sample's
//! legs counted as one); what is
//! corrected is the slope less [`CREDIBLE_ERRORS`] standard errors (a weak motion or a machine at
//! rest tells nothing: nothing is corrected), faded in from [`THRESHOLD_S`] (a drive's own
//! differencing over its servo tick reads half the tick, 0.05 ms on the simulated drives: not
//! corrected, and no step in the correction where the lag crosses the threshold), at most
//! [`MAX_LAG_S`], and only at periods up to [`AUTO_MAX_PERIOD_S`]. The correction filters the
//! currents as the velocities were filtered ([`VelocityLag::currents`]), so that the estimate
//! compares a current and a motion that lag alike (the estimate lags by as much: a push is
//! felt a filter's time constant later).

use crate::error::{Error, Result};
use crate::pose::PerLeg;

/// The measurement's forgetting time, s: the sums decay by `exp(-T / FORGETTING_S)` a sample.
pub const FORGETTING_S: f64 = 2.0;

/// A lag below this is not corrected, s; the correction fades in up to twice it.
pub const THRESHOLD_S: f64 = 1e-4;

/// The measured lag is corrected less this many of its standard errors.
pub const CREDIBLE_ERRORS: f64 = 3.0;

/// The longest sample interval at which a measured lag is corrected, s. At longer periods the
/// drives' own answer within each period (their velocity loops, near 50 Hz, answering each
/// period's step of the command) makes the velocities at the ends of an interval differ from
/// its mean motion as a lag would: undelayed drives read 6 ms at 50 Hz, 0.3-0.9 ms at 100 Hz,
/// none up to 200 Hz. There, a known lag may be set.
pub const AUTO_MAX_PERIOD_S: f64 = 5e-3;

/// How far beyond [`AUTO_MAX_PERIOD_S`] the mean interval may be (a fraction): a 5 ms period's
/// float time stamps are 5 ms give or take 1e-15 s, a machine's a few microseconds (before,
/// compared sample by sample, the correction switched on and off at 200 Hz and stopped a run).
pub const PERIOD_TOLERANCE: f64 = 0.02;

/// The fewest samples (as the forgetting counts them) before a measured lag is applied: the
/// standard error of a handful says little (at 200 Hz the first ten applied 2.9, 0, 0.5 and 0
/// ms in turn).
pub const MIN_SAMPLES: f64 = 20.0;

/// The largest lag corrected (and settable), s: the estimate lags by as much, and a drive that
/// filters its velocity longer should have the filter turned down.
pub const MAX_LAG_S: f64 = 0.01;

/// The velocity lag's setting and measurement, and the previous sample's velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityLag {
    /// A known lag, s (0: no correction), or None: measured online.
    known_s: Option<f64>,
    /// Forgotten sums: samples, and over their legs `r^2`, `r a`, `a^2` (m^2/s^2, m^2/s^3,
    /// m^2/s^4). A sample's six legs count as one for the standard error: they often move
    /// together and share a drive's noise (counted as six, a still machine's dithering read
    /// as a lag).
    count: f64,
    rr: f64,
    ra: f64,
    aa: f64,
    prev_lengths_m: PerLeg,
    prev_rates_m_s: PerLeg,
    /// The lag the last sample corrected, s.
    applied_s: f64,
    /// The forgetting factor's interval, s, and the factor.
    forget: (f64, f64),
    /// The sample interval averaged with the same forgetting, s (0 before the first).
    mean_dt_s: f64,
    /// The currents through the velocities' filter, and the last currents, A.
    filtered_a: PerLeg,
    prev_currents_a: PerLeg,
}

impl VelocityLag {
    /// Measured online (`known_s` None) or a known lag, s, in `[0, MAX_LAG_S]`.
    pub fn new(known_s: Option<f64>) -> Result<Self> {
        if let Some(tau) = known_s {
            if !(tau.is_finite() && (0.0..=MAX_LAG_S).contains(&tau)) {
                return Err(Error::InvalidParameter {
                    field: "estimator.velocity_lag",
                    value: tau,
                    rule: "must be in [0, 0.01] s (absent: measured online)",
                });
            }
        }
        Ok(Self {
            known_s,
            count: 0.0,
            rr: 0.0,
            ra: 0.0,
            aa: 0.0,
            prev_lengths_m: PerLeg::zeros(),
            prev_rates_m_s: PerLeg::zeros(),
            applied_s: 0.0,
            forget: (f64::NAN, 1.0),
            mean_dt_s: 0.0,
            filtered_a: PerLeg::zeros(),
            prev_currents_a: PerLeg::zeros(),
        })
    }

    /// The measured lag, s (the least-squares slope; NaN before any motion), and its standard
    /// error, s.
    pub fn measured_s(&self) -> (f64, f64) {
        if !(self.aa > 0.0 && self.count > 1.0) {
            return (f64::NAN, f64::NAN);
        }
        let slope = self.ra / self.aa;
        let residual = (self.rr - slope * self.ra).max(0.0) / (self.count - 1.0);
        (slope, libm::sqrt(residual / self.aa))
    }

    /// The lag the last sample corrected, s.
    pub fn applied_s(&self) -> f64 {
        self.applied_s
    }

    /// Measures the lag on the velocities `rates_m_s` reported with `lengths_m`, `dt_s` after
    /// the previous sample (`previous`: whether there was one since the last restart), and sets
    /// the lag the currents are matched to ([`VelocityLag::currents`]).
    pub fn measure(&mut self, lengths_m: &PerLeg, rates_m_s: &PerLeg, dt_s: f64, previous: bool) {
        if previous && dt_s > 0.0 {
            let accel = (rates_m_s - self.prev_rates_m_s) / dt_s;
            let moved = (lengths_m - self.prev_lengths_m) / dt_s;
            let residual = moved - (rates_m_s + self.prev_rates_m_s) * 0.5;
            if self.forget.0 != dt_s {
                self.forget = (dt_s, libm::exp(-dt_s / FORGETTING_S));
            }
            let w = self.forget.1;
            // The interval, averaged as the sums are: a machine at 200 Hz whose time stamps
            // jitter about 5 ms (or whose float times do) is one case, not two in turn.
            self.mean_dt_s = if self.mean_dt_s > 0.0 {
                w * self.mean_dt_s + (1.0 - w) * dt_s
            } else {
                dt_s
            };
            self.count = w * self.count + 1.0;
            self.rr = w * self.rr + residual.dot(&residual);
            self.ra = w * self.ra + residual.dot(&accel);
            self.aa = w * self.aa + accel.dot(&accel);
            self.applied_s = match self.known_s {
                Some(tau) => tau,
                None if self.mean_dt_s > AUTO_MAX_PERIOD_S * (1.0 + PERIOD_TOLERANCE) => 0.0,
                None if self.count < MIN_SAMPLES => 0.0,
                None => {
                    let (slope, error) = self.measured_s();
                    let credible = slope - CREDIBLE_ERRORS * error;
                    if credible.is_finite() {
                        fade_in(credible).min(MAX_LAG_S)
                    } else {
                        0.0
                    }
                }
            };
        }
        self.prev_lengths_m = *lengths_m;
        self.prev_rates_m_s = *rates_m_s;
    }

    /// The currents `currents_a` (A, each the mean over the interval of `dt_s` that ends at
    /// this sample) through the filter the velocities went through: a first-order low pass of
    /// the applied lag's time constant, exact for currents linear between the samples
    /// (first-order hold: `y_k = e y_{k-1} + b0 u_k + b1 u_{k-1}`, `e = exp(-T / tau)`,
    /// `b0 = 1 - tau (1 - e) / T`, `b1 = tau (1 - e) / T - e`). The estimate then compares a
    /// current and a motion filtered alike: the inertial force at a corner is some 2 kN a leg
    /// on the reference, so the two must match to a few per cent. (A velocity filter's
    /// inverse, a lead, differences its kinks again: at a ramp's corner it halved the error of
    /// a 0.5 ms filter and did nothing for a 2 ms one; a first-order filter of the sampled
    /// currents with the same delay left 55 / 150 N.) Without a lag, the currents as they are.
    pub fn currents(&mut self, currents_a: &PerLeg, dt_s: f64, previous: bool) -> PerLeg {
        let tau = self.applied_s;
        if previous && dt_s > 0.0 && tau > 0.0 {
            let e = libm::exp(-dt_s / tau);
            let ramp = tau * (1.0 - e) / dt_s;
            self.filtered_a =
                self.filtered_a * e + currents_a * (1.0 - ramp) + self.prev_currents_a * (ramp - e);
        } else {
            self.filtered_a = *currents_a;
        }
        self.prev_currents_a = *currents_a;
        self.filtered_a
    }
}

/// 0 below [`THRESHOLD_S`], the lag itself from twice it, linear between.
fn fade_in(lag_s: f64) -> f64 {
    if lag_s <= THRESHOLD_S {
        0.0
    } else if lag_s >= 2.0 * THRESHOLD_S {
        lag_s
    } else {
        2.0 * (lag_s - THRESHOLD_S)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FINE_S: f64 = 1e-5;

    /// A signal through a first-order filter of `tau` integrated at a fine step (exactly, for
    /// the signal held over each), sampled every `period`: positions, filtered velocities,
    /// true velocities, the velocities' period means.
    fn filtered_sine(tau: f64, period: f64, n: usize) -> Vec<[PerLeg; 4]> {
        let w = 2.0 * core::f64::consts::PI * 2.0;
        let steps = (period / FINE_S).round() as usize;
        let alpha = if tau > 0.0 {
            1.0 - libm::exp(-FINE_S / tau)
        } else {
            1.0
        };
        let (mut v_f, mut t) = (0.05 * w, 0.0);
        let mut out = Vec::new();
        for _ in 0..n {
            let start = 0.05 * libm::sin(w * t);
            for _ in 0..steps {
                t += FINE_S;
                v_f += alpha * (0.05 * w * libm::cos(w * t) - v_f);
            }
            let l = 0.05 * libm::sin(w * t);
            let mean = (l - start) / period;
            out.push([
                PerLeg::repeat(1.0 + l),
                PerLeg::repeat(v_f),
                PerLeg::repeat(0.05 * w * libm::cos(w * t)),
                PerLeg::repeat(mean),
            ]);
        }
        out
    }

    #[test]
    fn a_filtered_velocity_is_measured_and_the_currents_filtered_alike() {
        for tau in [5e-4, 2e-3] {
            let samples = filtered_sine(tau, 1e-3, 3000);
            let mut lag = VelocityLag::new(None).unwrap();
            let (mut before, mut after) = (0.0f64, 0.0f64);
            for (k, [l, v, _, mean]) in samples.iter().enumerate() {
                lag.measure(l, v, 1e-3, k > 0);
                // A "current" proportional to the mean velocity over the interval: filtered,
                // it should be the filtered velocities' mean over the interval.
                let c = lag.currents(mean, 1e-3, k > 0);
                if k > 2000 {
                    let seen = (v + samples[k - 1][1]) * 0.5;
                    before = before.max((mean - seen).amax());
                    after = after.max((c - seen).amax());
                }
            }
            let (slope, error) = lag.measured_s();
            assert!(
                (slope - tau).abs() < 0.05 * tau,
                "{tau}: {slope} +- {error}"
            );
            assert!(
                (lag.applied_s() - tau).abs() < 0.05 * tau,
                "{}",
                lag.applied_s()
            );
            assert!(after < 0.05 * before, "{tau}: {after} vs {before}");
        }
    }

    #[test]
    fn the_current_filter_is_exact_for_currents_linear_between_samples() {
        // A first-order filter integrated finely on a piecewise-linear input, against the
        // discrete filter on its samples.
        let (tau, period) = (1.5e-3, 1e-3);
        let mut lag = VelocityLag::new(Some(tau)).unwrap();
        let input = |t: f64| libm::sin(37.0 * t) + 0.3 * libm::cos(91.0 * t);
        let steps = (period / FINE_S).round() as usize;
        let (mut y, mut worst) = (input(0.0), 0.0f64);
        lag.measure(&PerLeg::zeros(), &PerLeg::zeros(), period, false);
        lag.currents(&PerLeg::repeat(y), period, false);
        for k in 1..500 {
            let (u0, u1) = (input((k - 1) as f64 * period), input(k as f64 * period));
            for j in 0..steps {
                // The exact response over the fine step to the input linear across it.
                let (s0, s1) = (j as f64 / steps as f64, (j + 1) as f64 / steps as f64);
                let (a, b) = (u0 + (u1 - u0) * s0, u0 + (u1 - u0) * s1);
                let e = libm::exp(-FINE_S / tau);
                let ramp = tau * (1.0 - e) / FINE_S;
                y = y * e + b * (1.0 - ramp) + a * (ramp - e);
            }
            lag.measure(&PerLeg::zeros(), &PerLeg::zeros(), period, true);
            let c = lag.currents(&PerLeg::repeat(u1), period, true);
            worst = worst.max((c[0] - y).abs());
        }
        assert!(worst < 1e-12, "{worst}");
    }

    #[test]
    fn velocities_without_lag_leave_the_currents_as_they_are() {
        let samples = filtered_sine(0.0, 1e-3, 3000);
        let mut lag = VelocityLag::new(None).unwrap();
        for (k, [l, v, _, mean]) in samples.iter().enumerate() {
            lag.measure(l, v, 1e-3, k > 0);
            assert_eq!(lag.currents(mean, 1e-3, k > 0), *mean);
        }
        assert_eq!(lag.applied_s(), 0.0);
    }

    #[test]
    fn at_rest_noise_is_not_taken_for_a_lag() {
        // Velocities of pure noise (a quantized encoder dithering), positions still.
        let mut lag = VelocityLag::new(None).unwrap();
        let mut x = 12345u64;
        for k in 0..5000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let n = ((x >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 1e-3;
            lag.measure(&PerLeg::repeat(1.0), &PerLeg::repeat(n), 1e-3, k > 0);
            assert_eq!(lag.applied_s(), 0.0, "at {k}");
        }
    }

    #[test]
    fn above_the_longest_period_a_measured_lag_is_not_applied() {
        let samples = filtered_sine(2e-3, 0.02, 300);
        let mut lag = VelocityLag::new(None).unwrap();
        for (k, [l, v, ..]) in samples.iter().enumerate() {
            lag.measure(l, v, 0.02, k > 0);
            assert_eq!(lag.applied_s(), 0.0);
        }
        assert!(lag.measured_s().0 > 1e-3, "{:?}", lag.measured_s());
    }

    #[test]
    fn regression_at_a_5_ms_period_the_correction_flickered_with_the_time_stamps() {
        // Float times k * 0.005 differ from 5 ms by 1e-15 s either way: compared sample by
        // sample, the lag was applied at one and not at the next (a run stopped on it).
        let samples = filtered_sine(2e-3, 5e-3, 600);
        let mut lag = VelocityLag::new(None).unwrap();
        let mut applied = Vec::new();
        for (k, [l, v, ..]) in samples.iter().enumerate() {
            let dt = if k % 2 == 0 {
                5e-3 + 1e-15
            } else {
                5e-3 - 1e-15
            };
            lag.measure(l, v, dt, k > 0);
            applied.push(lag.applied_s());
        }
        let on = applied.iter().position(|&a| a > 0.0).expect("applied");
        assert!(applied[on..].iter().all(|&a| a > 0.0), "{applied:?}");
        assert!((applied[599] - 2e-3).abs() < 0.2e-3, "{}", applied[599]);
    }

    #[test]
    fn a_known_lag_is_applied_and_a_bad_one_refused() {
        let mut lag = VelocityLag::new(Some(1e-3)).unwrap();
        lag.measure(&PerLeg::zeros(), &PerLeg::zeros(), 0.02, false);
        lag.measure(&PerLeg::zeros(), &PerLeg::zeros(), 0.02, true);
        assert_eq!(lag.applied_s(), 1e-3);
        // A constant current passes unchanged (the filter's gain is one).
        lag.currents(&PerLeg::repeat(2.0), 0.02, false);
        let c = lag.currents(&PerLeg::repeat(2.0), 0.02, true);
        assert!((c[0] - 2.0).abs() < 1e-15, "{c}");
        for bad in [-1e-3, 0.02, f64::NAN] {
            let e = VelocityLag::new(Some(bad)).unwrap_err().to_string();
            assert!(e.contains("estimator.velocity_lag"), "{e}");
        }
    }
}
