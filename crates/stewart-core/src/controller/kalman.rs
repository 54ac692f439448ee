//! The paper's Kalman filter on each motor current, equations (33)-(37).
//!
//! State: the current (A), modelled as a random walk with process noise density `q` (A^2/s, so
//! that the filter behaves the same at any sample period: `Q = q T` per sample); measurement:
//! the current with noise variance `r` (A^2). The paper calls the covariance F; here `p`.

use crate::pose::PerLeg;

/// Six independent scalar Kalman filters, one per motor current.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentFilter {
    q_density: f64,
    q_per_sample: f64,
    r: f64,
    estimate: PerLeg,
    covariance: PerLeg,
    started: bool,
    /// Two-sided CUSUM of each channel's normalized innovation (up, down), when the change
    /// detector is on.
    cusum: [[f64; 2]; 6],
    /// Each channel's innovation variance as measured (a 1 s exponential mean), A^2: the
    /// detector's scale, so that noise the model does not know (encoder quantization through
    /// second differences at kHz rates, say) is not read as steps.
    innovation_var: PerLeg,
    /// Weight of a sample in the innovation variance (its interval over the time constant).
    var_weight: f64,
    detect: bool,
}

/// Time constant of the measured innovation variance, s.
const INNOVATION_VAR_S: f64 = 1.0;

/// The change detector's drift and threshold on the normalized innovation (in standard
/// deviations): a step of 2 sigma a sample is found in about 4 samples; noise alone crosses it
/// about once in 10^5 samples (Page's CUSUM, average run length for k = 0.5, h = 10).
const CUSUM_DRIFT: f64 = 0.5;
const CUSUM_THRESHOLD: f64 = 10.0;

impl CurrentFilter {
    /// A filter for process noise density `q_a2_per_s` (A^2/s), measurement variance `r_a2`
    /// (A^2) and sample period `period_s` (s). Values are checked by the controller's params.
    pub fn new(q_a2_per_s: f64, r_a2: f64, period_s: f64) -> Self {
        Self {
            q_density: q_a2_per_s,
            q_per_sample: q_a2_per_s * period_s,
            r: r_a2,
            estimate: PerLeg::zeros(),
            covariance: PerLeg::repeat(r_a2),
            started: false,
            cusum: [[0.0; 2]; 6],
            innovation_var: PerLeg::repeat(f64::NAN),
            var_weight: (period_s / INNOVATION_VAR_S).clamp(0.0, 1.0),
            detect: false,
        }
    }

    /// With a change detector: when a channel's innovations say its value has stepped (a
    /// CUSUM of the normalized innovation crosses its threshold), the filter reopens that
    /// channel (its covariance set to the measurement variance, as fresh), so it follows the
    /// step in a few samples instead of at its steady-state bandwidth; without a step it is the
    /// plain filter.
    pub fn with_change_detection(mut self) -> Self {
        self.detect = true;
        self
    }

    /// Forget the state: the next measurement initializes the estimate.
    pub fn reset(&mut self) {
        self.cusum = [[0.0; 2]; 6];
        self.innovation_var = PerLeg::repeat(f64::NAN);
        self.started = false;
        self.estimate = PerLeg::zeros();
        self.covariance = PerLeg::repeat(self.r);
    }

    /// Start from `value` (with the measurement variance as covariance) instead of from the
    /// first measurement.
    pub fn start_at(&mut self, value: &PerLeg) {
        self.cusum = [[0.0; 2]; 6];
        self.innovation_var = PerLeg::repeat(f64::NAN);
        self.estimate = *value;
        self.covariance = PerLeg::repeat(self.r);
        self.started = true;
    }

    /// Start from `value` with the steady-state covariance, as if the filter had been running
    /// on a steady signal: for a residual known to start near `value` (no load at enable), so
    /// that the first samples are not passed at the start-up gain of about 1/2 (at 8 kHz that
    /// let the current noise through as a 130 N spike and tripped the contact limit). The
    /// steady state of `P- = P + Q`, `P = P- r / (P- + r)`: `P- = (Q + sqrt(Q^2 + 4 Q r)) / 2`.
    pub fn start_at_steady_state(&mut self, value: &PerLeg) {
        self.cusum = [[0.0; 2]; 6];
        self.innovation_var = PerLeg::repeat(f64::NAN);
        let q = self.q_per_sample;
        let prior = 0.5 * (q + libm::sqrt(q * q + 4.0 * q * self.r));
        self.estimate = *value;
        self.covariance = PerLeg::repeat(prior * self.r / (prior + self.r));
        self.started = true;
    }

    /// One predict-correct cycle after `dt_s` seconds (non-uniform sampling); returns the
    /// filtered currents (A).
    pub fn update_dt(&mut self, measured_a: &PerLeg, dt_s: f64) -> PerLeg {
        self.q_per_sample = self.q_density * dt_s;
        self.var_weight = (dt_s / INNOVATION_VAR_S).clamp(0.0, 1.0);
        self.update(measured_a)
    }

    /// One predict-correct cycle with the measured currents (A); returns the filtered currents.
    pub fn update(&mut self, measured_a: &PerLeg) -> PerLeg {
        if !self.started {
            self.estimate = *measured_a;
            self.covariance = PerLeg::repeat(self.r);
            self.started = true;
            return self.estimate;
        }
        for i in 0..6 {
            // (33)-(34) predict: x- = x, P- = P + Q.
            let p_pred = self.covariance[i] + self.q_per_sample;
            // (35) gain, (36) correct, (37) covariance.
            let mut p_pred = p_pred;
            let innovation = measured_a[i] - self.estimate[i];
            if self.detect {
                let model = p_pred + self.r;
                let v = &mut self.innovation_var[i];
                let scale = if v.is_finite() { v.max(model) } else { model };
                let z = innovation / libm::sqrt(scale);
                *v = if v.is_finite() {
                    *v + (innovation * innovation - *v) * self.var_weight
                } else {
                    model
                };
                let g = &mut self.cusum[i];
                g[0] = (g[0] + z - CUSUM_DRIFT).max(0.0);
                g[1] = (g[1] - z - CUSUM_DRIFT).max(0.0);
                if g[0] > CUSUM_THRESHOLD || g[1] > CUSUM_THRESHOLD {
                    p_pred = p_pred.max(self.r);
                    *g = [0.0; 2];
                }
            }
            let k = p_pred / (p_pred + self.r);
            self.estimate[i] += k * innovation;
            self.covariance[i] = (1.0 - k) * p_pred;
        }
        self.estimate
    }

    /// The current estimate (A).
    pub fn estimate(&self) -> &PerLeg {
        &self.estimate
    }

    /// The estimate's variance per leg (A^2).
    pub fn variance(&self) -> &PerLeg {
        &self.covariance
    }

    /// The last sample's gain per leg (equation 35, dimensionless): the weight of the
    /// measurement in the estimate, `x += k (z - x)`. After (37), `P = (1 - k) P- = k r`, so
    /// it is `P / r` (1 on the first sample, which takes the measurement whole).
    pub fn gain(&self) -> PerLeg {
        self.covariance / self.r
    }
}
