//! One front for every wrench estimator: method selection, tare (offset removal at rest), a
//! contact flag with hysteresis, an uncertainty per component, and validity near singularities.
//! Allocation-free per sample; accepts non-uniform sample times (recordings).

use super::estimator::PaperEstimator;
use super::momentum::MomentumObserver;
use super::wrench_kalman::WrenchKalman;
use super::AccelerationSource;
use crate::data::Data;
use crate::error::{Error, Result};
use crate::kinematics::{condition_number, leg_forces_to_wrench, update_position};
use crate::model::Model;
use crate::pose::{linear, PerLeg, Pose, Wrench};

/// Which estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// The paper's: differenced positions, Kalman-filtered current residual.
    Paper {
        /// Process noise density of the residual filter, A^2/s.
        current_process_noise_a2_per_s: f64,
    },
    /// Generalized-momentum observer: no accelerations, first-order response.
    Momentum {
        /// Observer bandwidth K, rad/s.
        bandwidth_rad_s: f64,
    },
    /// Kalman filter with the external force per leg as a random walk in its state.
    Kalman {
        /// Random-walk density of the external force, N^2/s.
        force_noise_n2_per_s: f64,
    },
}

/// Settings of a [`WrenchObserver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverParams {
    /// The estimator.
    pub method: Method,
    /// Standard deviation of the current measurements, A (for the filters and uncertainty).
    pub current_noise_std_a: f64,
    /// Contact is flagged when the estimated force rises above this, N.
    pub contact_on_n: f64,
    /// ... and cleared when it falls below this, N (<= `contact_on_n`).
    pub contact_off_n: f64,
    /// Time constant of the first-order low-pass on the estimated force vector that the contact
    /// flag looks at, s (0: the raw estimate). The force's magnitude is taken after the
    /// filter, since the magnitude of noise has a positive mean. 20 ms cuts the false contacts of
    /// the momentum observer at 1 kHz from 42 % to 7 % for 7 ms of detection delay
    /// (docs/estimation.md). The estimate itself is not filtered.
    pub contact_time_constant_s: f64,
    /// Above this condition number of the scaled Jacobian the estimate is marked invalid.
    pub condition_limit: f64,
    /// Use the drives' leg velocities (instead of differenced positions) where given.
    pub use_drive_velocities: bool,
}

impl ObserverParams {
    /// Refuses out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, value: f64, rule: &'static str| {
            Err(Error::InvalidParameter { field, value, rule })
        };
        match self.method {
            Method::Paper {
                current_process_noise_a2_per_s: q,
            } => {
                if !(q.is_finite() && q > 0.0) {
                    return bad(
                        "estimator.current_process_noise",
                        q,
                        "must be finite and > 0",
                    );
                }
            }
            Method::Momentum { bandwidth_rad_s: k } => {
                if !(k.is_finite() && k > 0.0 && k <= 1e5) {
                    return bad("estimator.bandwidth", k, "must be in (0, 1e5] rad/s");
                }
            }
            Method::Kalman {
                force_noise_n2_per_s: q,
            } => {
                if !(q.is_finite() && q > 0.0) {
                    return bad("estimator.force_noise", q, "must be finite and > 0");
                }
            }
        }
        if !(self.current_noise_std_a.is_finite() && self.current_noise_std_a > 0.0) {
            return bad(
                "estimator.current_noise_std",
                self.current_noise_std_a,
                "must be finite and > 0",
            );
        }
        if !(self.contact_time_constant_s.is_finite() && self.contact_time_constant_s >= 0.0) {
            return bad(
                "estimator.contact_time_constant",
                self.contact_time_constant_s,
                "must be finite and >= 0",
            );
        }
        if !(self.contact_off_n.is_finite()
            && self.contact_off_n >= 0.0
            && self.contact_off_n <= self.contact_on_n
            && self.contact_on_n.is_finite())
        {
            return bad(
                "estimator.contact_off",
                self.contact_off_n,
                "need 0 <= contact_off <= contact_on, finite",
            );
        }
        if !(self.condition_limit > 1.0) {
            return bad(
                "estimator.condition_limit",
                self.condition_limit,
                "must be > 1",
            );
        }
        Ok(())
    }
}

/// One sample's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverOutput {
    /// External wrench on the platform, base frame, about the platform origin, N and N m, tare
    /// removed.
    pub wrench_base: Wrench,
    /// One standard deviation per component from the current noise, N and N m.
    pub sigma_base: Wrench,
    /// Contact flag (hysteresis on the force magnitude).
    pub contact: bool,
    /// False until the estimator is ready, and near a singular configuration.
    pub valid: bool,
}

#[derive(Debug, Clone, PartialEq)]
enum State {
    Paper(PaperEstimator),
    Momentum(MomentumObserver),
    Kalman(WrenchKalman),
}

/// A wrench estimator with tare, contact hysteresis, uncertainty and validity.
#[derive(Debug, Clone, PartialEq)]
pub struct WrenchObserver {
    params: ObserverParams,
    state: State,
    offset: Wrench,
    last_raw: Wrench,
    contact: bool,
    /// The low-passed force the contact flag looks at, N, base frame; NaN before the first
    /// sample.
    contact_force_n: nalgebra::Vector3<f64>,
    positions: [PerLeg; 2],
    prev_pose: Pose,
    prev_currents: PerLeg,
    prev_dt_s: f64,
    samples: u32,
}

impl WrenchObserver {
    /// A validated observer; `nominal_period_s` seeds the paper estimator's first interval.
    pub fn new(params: ObserverParams, nominal_period_s: f64) -> Result<Self> {
        params.validate()?;
        let r = params.current_noise_std_a * params.current_noise_std_a;
        let source = if params.use_drive_velocities {
            AccelerationSource::DriveVelocities
        } else {
            AccelerationSource::Positions
        };
        let state = match params.method {
            Method::Paper {
                current_process_noise_a2_per_s: q,
            } => State::Paper(PaperEstimator::new(q, r, nominal_period_s, source)),
            Method::Momentum { bandwidth_rad_s: k } => State::Momentum(MomentumObserver::new(k)),
            Method::Kalman {
                force_noise_n2_per_s: q,
            } => State::Kalman(WrenchKalman::new(q)),
        };
        Ok(Self {
            params,
            state,
            offset: Wrench::zeros(),
            last_raw: Wrench::zeros(),
            contact: false,
            contact_force_n: nalgebra::Vector3::repeat(f64::NAN),
            positions: [PerLeg::zeros(); 2],
            prev_pose: Pose::new(nalgebra::Vector3::zeros(), nalgebra::Rotation3::identity()),
            prev_currents: PerLeg::zeros(),
            prev_dt_s: nominal_period_s,
            samples: 0,
        })
    }

    /// Assume the external force starts near zero, within `force_std_n` (N) per leg: for a
    /// control loop enabled without contact. Only the Kalman method keeps a prior (by default
    /// 1000 N, for recordings that may start under load); the others start from zero anyway.
    pub fn start_unloaded(&mut self, force_std_n: f64) {
        if let State::Kalman(k) = &mut self.state {
            k.set_force_prior(force_std_n * force_std_n);
        }
    }

    /// Forget the history (after a gap in the data); the tare is kept.
    pub fn reset(&mut self) {
        match &mut self.state {
            State::Paper(p) => p.reset(),
            State::Momentum(m) => m.reset(),
            State::Kalman(k) => k.reset(),
        }
        self.samples = 0;
        self.contact = false;
        self.contact_force_n = nalgebra::Vector3::repeat(f64::NAN);
    }

    /// Zero the estimate here: the current raw estimate becomes the offset (at rest, no load).
    pub fn tare(&mut self) {
        self.offset = self.last_raw;
    }

    /// Sets the tare offset (N and N m; base frame), e.g. the mean raw estimate over a window at
    /// rest.
    pub fn set_offset(&mut self, offset: Wrench) {
        self.offset = offset;
    }

    /// The raw estimate of the last sample, before the tare, N and N m.
    pub fn last_raw(&self) -> &Wrench {
        &self.last_raw
    }

    /// The tare offset, N and N m.
    pub fn offset(&self) -> &Wrench {
        &self.offset
    }

    /// One sample `dt_s` after the previous one (ignored on the first). `data` is workspace.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        model: &Model,
        data: &mut Data,
        pose: &Pose,
        leg_lengths_m: &PerLeg,
        leg_rates_m_s: Option<&PerLeg>,
        currents_a: &PerLeg,
        dt_s: f64,
    ) -> Result<ObserverOutput> {
        let drive_rates = match (leg_rates_m_s, self.params.use_drive_velocities) {
            (Some(r), true) => Some(*r),
            _ => None,
        };
        // The instant the momentum-type observers evaluate, with its velocity and the current
        // averaged over the interval that ends there. With the drives' velocities: now, over the
        // last interval. From positions: the previous sample, with the central difference
        // around it and the previous report (the interval before it), so that the momentum's
        // change and the averaged current cover the same interval.
        let instant = match drive_rates {
            Some(r) => Some((*pose, r, *currents_a, dt_s)),
            None if self.samples >= 2 => Some((
                self.prev_pose,
                (leg_lengths_m - self.positions[1]) / (dt_s + self.prev_dt_s),
                self.prev_currents,
                self.prev_dt_s,
            )),
            None => None,
        };
        let noise = self.params.current_noise_std_a;
        let (leg_forces, variance, ready) = match &mut self.state {
            State::Paper(p) => {
                let rates = drive_rates.unwrap_or_else(PerLeg::zeros);
                let e = p.update(model, data, pose, leg_lengths_m, &rates, currents_a, dt_s)?;
                // Back to leg space, where the uncertainty is kept per leg.
                let legs =
                    crate::kinematics::wrench_to_leg_forces_at(model, data, pose, &e.wrench_base)?;
                (
                    legs,
                    e.leg_force_variance_n2,
                    e.leg_force_variance_n2[0].is_finite(),
                )
            }
            State::Momentum(m) => match instant {
                Some((at, v, i, dt)) => {
                    let e = m.update(model, data, &at, &v, &i, noise, dt)?;
                    (e.leg_forces_n, e.variance_n2, e.variance_n2[0].is_finite())
                }
                None => (PerLeg::zeros(), PerLeg::repeat(f64::INFINITY), false),
            },
            State::Kalman(kf) => match instant {
                Some((at, v, i, dt)) => {
                    let e = kf.update(model, data, &at, &v, &i, noise, dt)?;
                    (e.leg_forces_n, e.variance_n2, e.variance_n2[0].is_finite())
                }
                None => (PerLeg::zeros(), PerLeg::repeat(f64::INFINITY), false),
            },
        };
        self.positions[1] = self.positions[0];
        self.prev_pose = *pose;
        self.prev_currents = *currents_a;
        self.prev_dt_s = dt_s;
        self.positions[0] = *leg_lengths_m;
        self.samples = self.samples.saturating_add(1);
        update_position(model, data, pose);
        let raw = leg_forces_to_wrench(data, &leg_forces);
        let sigma = Wrench::from_fn(|i, _| {
            let mut v = 0.0;
            for k in 0..6 {
                v += data.jacobian[(k, i)] * data.jacobian[(k, i)] * variance[k];
            }
            libm::sqrt(v)
        });
        // Skipped (one eigenvalue problem) when there is no limit to check it against.
        let condition = if self.params.condition_limit.is_finite() {
            condition_number(model, data)
        } else {
            0.0
        };
        self.last_raw = raw;
        let wrench = raw - self.offset;
        let tau = self.params.contact_time_constant_s;
        let f = linear(&wrench);
        self.contact_force_n = if self.contact_force_n[0].is_finite() && tau > 0.0 && dt_s > 0.0 {
            self.contact_force_n + (f - self.contact_force_n) * (dt_s / (tau + dt_s))
        } else {
            f
        };
        if !ready {
            // Not yet an estimate: the filter starts on the first real one.
            self.contact_force_n = nalgebra::Vector3::repeat(f64::NAN);
        }
        let force = if ready {
            self.contact_force_n.norm()
        } else {
            0.0
        };
        if force > self.params.contact_on_n {
            self.contact = true;
        } else if force < self.params.contact_off_n {
            self.contact = false;
        }
        Ok(ObserverOutput {
            wrench_base: wrench,
            sigma_base: sigma,
            contact: self.contact && ready,
            valid: ready && condition <= self.params.condition_limit,
        })
    }
}
