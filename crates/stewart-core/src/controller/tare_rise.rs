//! How far the estimate has risen to a static load since the start tare began.
//!
//! The methods' filters start at zero (no external load assumed) when the estimator is first
//! ready, which is when the start tare begins; a static load the model does not know (an
//! unknown payload, current offsets) is then a step through the estimate's filter. A tare that
//! averages before the filter has risen takes only part of it, and the rest reads as an
//! external force from the tare's end on. The filters' time constants grow with the period:
//! the paper method's residual filter with the default noise settings is about 30 ms at 1 kHz,
//! 67 ms at 200 Hz and 130 ms at 50 Hz. Averaged over the second half of a 0.3 s tare, the
//! estimate had risen to about 96 % at 200 Hz and to 60-80 % at 50 Hz: measured on the
//! reference platform held at home with an unknown 30 kg (294 N), -13.7 N of fz were left at
//! 200 Hz, and -93 N at 50 Hz, past the contact force limit (the supervisor stopped).
//!
//! `TareRise` runs a unit step through the very recursion each sample's estimate took
//! ([`Response`], the one the adaptation's regressors run through): its output is the share of
//! a static load present since the tare began that the estimate shows now, per leg, exactly.
//! The tare averages only once every leg's share is within [`RISEN_WITHIN`] of one and no
//! longer moving by more than that per sample (a second-order response passing through one on
//! its way to an overshoot is not risen); the window is then at least half the tare's length,
//! so the tare lasts longer where the filter is slower (`WrenchObserver::taring`).

use super::adaptation::Response;
use crate::pose::PerLeg;

/// How close to one every leg's share of a static load must be before the tare averages: the
/// share of an unknown static load the tare can miss (1 N of 1 kN).
pub const RISEN_WITHIN: f64 = 1e-3;

/// The longest a start tare waits for the estimate to rise beyond its own length, s; then it
/// averages what it has (a filter so slow has other troubles: it is beyond every default).
pub const RISE_WAIT_LIMIT_S: f64 = 10.0;

/// A unit step through the estimate's filter since the tare began (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TareRise {
    /// The share of a static load the estimate shows, per leg (0 at the start, 1 risen).
    share: PerLeg,
    /// The change of `share` over the last sample, per leg.
    change: PerLeg,
    /// For [`Response::Momentum`]: the momentum error's share, per leg.
    momentum: PerLeg,
    /// Time averaged so far, s.
    averaged_s: f64,
}

impl TareRise {
    /// Nothing risen yet, nothing averaged.
    pub(crate) fn new() -> Self {
        Self {
            share: PerLeg::zeros(),
            change: PerLeg::repeat(1.0),
            momentum: PerLeg::zeros(),
            averaged_s: 0.0,
        }
    }

    /// One ready sample, whose estimate took `response` (None: the method said nothing of
    /// its filter, and the share is taken as risen).
    pub(crate) fn step(&mut self, response: Option<&Response>) {
        let Some(response) = response else {
            self.share = PerLeg::repeat(1.0);
            self.change = PerLeg::zeros();
            return;
        };
        for i in 0..6 {
            let before = self.share[i];
            response.step(i, 1.0, 1.0, &mut self.share[i], &mut self.momentum[i]);
            self.change[i] = self.share[i] - before;
        }
    }

    /// Whether every leg's share is within [`RISEN_WITHIN`] of one and settled there.
    pub(crate) fn risen(&self) -> bool {
        (0..6).all(|i| {
            (1.0 - self.share[i]).abs() <= RISEN_WITHIN && self.change[i].abs() <= RISEN_WITHIN
        })
    }

    /// Counts `dt_s` of averaging.
    pub(crate) fn averaged(&mut self, dt_s: f64) {
        self.averaged_s += dt_s;
    }

    /// Time averaged so far, s.
    pub(crate) fn averaged_s(&self) -> f64 {
        self.averaged_s
    }

    /// The share of a static load the estimate shows, per leg.
    #[cfg(test)]
    pub(crate) fn share(&self) -> &PerLeg {
        &self.share
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order filter of weight `g` per sample is risen after the first `n` with
    /// `(1 - g)^n <= RISEN_WITHIN` and `g (1 - g)^(n-1)`, its change, too; not before.
    #[test]
    fn a_first_order_rise_matches_its_closed_form() {
        for g in [0.033, 0.0745, 0.149, 0.5, 1.0] {
            let response = Response::FirstOrder {
                gain: PerLeg::repeat(g),
                midpoint: false,
            };
            let mut rise = TareRise::new();
            let mut n = 0;
            while !rise.risen() {
                rise.step(Some(&response));
                n += 1;
                let closed: f64 = 1.0 - (1.0_f64 - g).powi(n);
                assert!(
                    (rise.share()[0] - closed).abs() < 1e-12,
                    "g {g}, sample {n}"
                );
                assert!(n < 10_000);
            }
            let tail = |k: i32| (1.0_f64 - g).powi(k);
            let first = (1..)
                .find(|&k| tail(k) <= RISEN_WITHIN && g * tail(k - 1) <= RISEN_WITHIN)
                .unwrap();
            assert_eq!(n, first, "g {g}");
        }
    }

    /// The kalman method's momentum filter overshoots; passing through one on the way is not
    /// risen, and once risen the share stays within the band.
    #[test]
    fn a_momentum_rise_that_overshoots_is_not_risen_on_the_way() {
        let dt = 1e-3;
        let response = Response::Momentum {
            momentum_gain: PerLeg::repeat(0.2),
            force_gain: PerLeg::repeat(150.0),
            dt_s: dt,
        };
        let mut rise = TareRise::new();
        let mut crossed_before_risen = false;
        let mut n = 0;
        while !rise.risen() {
            let before = rise.share()[0];
            rise.step(Some(&response));
            if (before - 1.0) * (rise.share()[0] - 1.0) < 0.0 && !rise.risen() {
                crossed_before_risen = true;
            }
            n += 1;
            assert!(n < 100_000);
        }
        assert!(
            crossed_before_risen,
            "the case must overshoot to test anything"
        );
        for _ in 0..1000 {
            rise.step(Some(&response));
            assert!((1.0 - rise.share()[0]).abs() <= 2.0 * RISEN_WITHIN);
        }
    }

    /// Without a response the share is taken as risen (the tare does not wait for nothing).
    #[test]
    fn no_response_is_risen() {
        let mut rise = TareRise::new();
        assert!(!rise.risen());
        rise.step(None);
        assert!(rise.risen());
    }
}
