//! A Kalman filter whose state holds the external load: per leg, the leg-space momentum and the
//! external force as a random walk, fed by the model and the drives' currents. Needs no
//! accelerations; its covariance is the estimate's uncertainty.
//!
//! Per leg i (the leg-space momentum equations decouple given the known part, see
//! [`super::momentum`]): state `x = [p_i, f_i]`, `p_k = p_{k-1} + dt (u_i + f_i)` with the known
//! part `u_i` at the interval's middle (drive force from the measured current, friction,
//! velocity and gravity terms, `M_dot l_dot`), `f_k = f_{k-1} + w`, `E[w^2] = q dt`; the current
//! noise enters `p` as process noise `(dt F_i sigma_i)^2`; the measurement is the momentum
//! `p = (M_l + M_r) l_dot` from the measured velocities, with a small variance (encoder
//! quantization).

use super::momentum::LegForceEstimate;
use super::observer::EstimatorInput;
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::pose::PerLeg;
use nalgebra::{Matrix2, Vector2};

/// The filter's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchKalman {
    force_noise_n2_per_s: f64,
    force_prior_n2: f64,
    x: [Vector2<f64>; 6],
    p: [Matrix2<f64>; 6],
    previous: super::momentum::PreviousBalance,
    samples: u32,
    /// The force estimate carries on after a [`WrenchKalman::resync`].
    warm: bool,
    /// The last correction's gains per leg: momentum (dimensionless), force (1/s).
    gains: (PerLeg, PerLeg),
}

/// Variance of the momentum measurement, (N s)^2. A leg carries about 80 kg (its drive's
/// reflected inertia and its own mass), and its velocity comes from encoder differences: with a
/// 2^20-count encoder on a 10 mm lead over 0.1 ms, quantization alone is 4e-5 m/s, and the
/// difference's timing against the momentum's instant adds more. 1e-4 (0.01 N s, 1.2e-4 m/s)
/// was 1e-6 until it was measured: that over-trusted the momentum and passed its noise into the
/// force. At 4 kHz the RMS error fell from 8.7-10.5 N to 5.4-6.9 N, with 1 kHz unchanged to
/// within 0.2 N and the 1 kHz rise 16-18 ms (docs/estimation.md).
pub(crate) const MOMENTUM_VARIANCE: f64 = 1e-4;
/// Initial variance of the external force, N^2 (a recording may start under load).
const FORCE_PRIOR: f64 = 1e6;

impl WrenchKalman {
    /// A filter for the external-force random walk density `q` (N^2/s, > 0).
    pub fn new(force_noise_n2_per_s: f64) -> Self {
        Self {
            force_noise_n2_per_s,
            force_prior_n2: FORCE_PRIOR,
            x: [Vector2::zeros(); 6],
            p: [Matrix2::identity(); 6],
            previous: super::momentum::PreviousBalance::zero(),
            samples: 0,
            warm: false,
            gains: (PerLeg::zeros(), PerLeg::zeros()),
        }
    }

    /// The last sample's gains per leg, momentum (dimensionless) and force (1/s): how a
    /// leg-force error reached the estimate (for the adaptation,
    /// [`super::adaptation::Response::Momentum`]).
    pub fn gains(&self) -> (PerLeg, PerLeg) {
        self.gains
    }

    /// Drop the history, keep the force and its variance: the next sample re-anchors the
    /// momentum (a sample whose interval the drives' period-averaged currents no longer cover:
    /// [`super::estimator::PaperEstimator::resync`]).
    pub fn resync(&mut self) {
        self.samples = 0;
        self.warm = true;
    }

    /// The external force's initial variance, N^2 (default 1e6: unknown). A loop enabled
    /// without contact knows it is near zero; a small prior keeps the first samples from being
    /// passed at a high gain (at 8 kHz in the loop: a 270 N start-up spike; 74 N with a 10 N
    /// prior; 27 N once the momentum variance was measured).
    pub fn set_force_prior(&mut self, variance_n2: f64) {
        self.force_prior_n2 = variance_n2;
    }

    /// Forget the state.
    pub fn reset(&mut self) {
        self.samples = 0;
        self.warm = false;
    }

    /// One sample after the previous (arguments as [`super::momentum::MomentumObserver`]).
    pub fn update(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &EstimatorInput,
        current_noise_std_a: f64,
    ) -> Result<LegForceEstimate> {
        self.update_reusing(model, data, input, current_noise_std_a, false)
    }

    /// [`WrenchKalman::update`]; with `reuse`, the position stage in `data` if it is at
    /// `input.pose` ([`crate::kinematics::update_position_reusing`]).
    pub(crate) fn update_reusing(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &EstimatorInput,
        current_noise_std_a: f64,
        reuse: bool,
    ) -> Result<LegForceEstimate> {
        let zero = PerLeg::zeros();
        let leg_rates_m_s = input.leg_rates_m_s.as_ref().unwrap_or(&zero);
        let (pose, currents_a, dt_s) = (&input.pose, &input.currents_a, input.dt_s);
        let now =
            super::momentum::leg_balance(model, data, pose, leg_rates_m_s, currents_a, reuse)?;
        let momentum = now.momentum;
        let mut out = LegForceEstimate {
            leg_forces_n: PerLeg::zeros(),
            variance_n2: PerLeg::repeat(f64::INFINITY),
            coulomb_direction: PerLeg::repeat(f64::NAN),
        };
        if self.samples == 0 {
            for i in 0..6 {
                let (force, variance) = if self.warm {
                    (self.x[i][1], self.p[i][(1, 1)])
                } else {
                    (0.0, self.force_prior_n2)
                };
                self.x[i] = Vector2::new(momentum[i], force);
                self.p[i] = Matrix2::new(MOMENTUM_VARIANCE, 0.0, 0.0, variance);
            }
            self.warm = false;
        } else {
            let (u, direction) = self.previous.interval_known(
                model,
                &now,
                leg_rates_m_s,
                &input.leg_lengths_m,
                dt_s,
            );
            out.coulomb_direction = direction;
            let f = Matrix2::new(1.0, dt_s, 0.0, 1.0);
            for i in 0..6 {
                let s_u = dt_s * model.leg_drives[i].force_per_amp_n_a * current_noise_std_a;
                let q = Matrix2::new(s_u * s_u, 0.0, 0.0, self.force_noise_n2_per_s * dt_s);
                // Predict.
                let x = Vector2::new(self.x[i][0] + dt_s * (u[i] + self.x[i][1]), self.x[i][1]);
                let p = f * self.p[i] * f.transpose() + q;
                // Correct with the measured momentum.
                let s = p[(0, 0)] + MOMENTUM_VARIANCE;
                let k = Vector2::new(p[(0, 0)] / s, p[(1, 0)] / s);
                self.gains.0[i] = k[0];
                self.gains.1[i] = k[1];
                let innovation = momentum[i] - x[0];
                self.x[i] = x + k * innovation;
                let ikh = Matrix2::new(1.0 - k[0], 0.0, -k[1], 1.0);
                // Joseph form keeps the covariance symmetric positive.
                self.p[i] = ikh * p * ikh.transpose() + k * k.transpose() * MOMENTUM_VARIANCE;
                out.leg_forces_n[i] = self.x[i][1];
                out.variance_n2[i] = self.p[i][(1, 1)];
            }
        }
        self.previous
            .remember(&now, leg_rates_m_s, &input.leg_lengths_m);
        self.samples = self.samples.saturating_add(1);
        Ok(out)
    }
}
