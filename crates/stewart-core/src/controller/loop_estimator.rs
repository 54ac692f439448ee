//! The estimator inside the control loop: the paper's (section 2.1, equations 28-37), or one of
//! the observers that need no differentiated accelerations (the generalized-momentum observer,
//! the Kalman filter with the external force in its state; see `observer.rs`). One enum, so
//! that the controller's state has a fixed size and its update allocates nothing.

use super::estimator::PaperEstimator;
use super::observer::{Method, ObserverParams, WrenchObserver};
use super::{AccelerationSource, EstimatorParams};
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::pose::{PerLeg, Pose, Wrench};

/// Which estimator the controller runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EstimatorMethod {
    /// The paper's: accelerations by differences, a Kalman filter on the current residual.
    Paper,
    /// Generalized-momentum observer: first-order response at `bandwidth_rad_s`, no
    /// accelerations.
    Momentum {
        /// Observer bandwidth, rad/s.
        bandwidth_rad_s: f64,
    },
    /// Kalman filter with the external force per leg as a random walk in its state.
    Kalman {
        /// Random-walk density of the external leg force, N^2/s.
        force_noise_n2_per_s: f64,
    },
}

/// What the loop's estimator reports each sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopEstimate {
    /// External wrench on the platform, base frame, about the platform origin, N and N m.
    pub wrench_base: Wrench,
    /// The paper estimator's filtered motor currents, A (NaN for the observers).
    pub currents_filtered_a: PerLeg,
    /// The paper estimator's model motor currents, A (NaN for the observers).
    pub currents_model_a: PerLeg,
}

/// The running estimator's state.
#[derive(Debug, Clone, PartialEq)]
// Kept inline on purpose: a Box would allocate, and the core builds without an allocator.
#[allow(clippy::large_enum_variant)]
pub enum LoopEstimator {
    /// The paper's estimator.
    Paper(PaperEstimator),
    /// A momentum-type observer.
    Observer(WrenchObserver),
}

impl LoopEstimator {
    /// The observer's settings for `params` (for the momentum-type methods).
    fn observer_params(params: &EstimatorParams) -> Option<ObserverParams> {
        let method = match params.method {
            EstimatorMethod::Paper => return None,
            EstimatorMethod::Momentum { bandwidth_rad_s } => Method::Momentum { bandwidth_rad_s },
            EstimatorMethod::Kalman {
                force_noise_n2_per_s,
            } => Method::Kalman {
                force_noise_n2_per_s,
            },
        };
        Some(ObserverParams {
            method,
            current_noise_std_a: libm::sqrt(params.current_measurement_noise_a2),
            contact_on_n: params.contact_threshold_n,
            contact_off_n: params.contact_threshold_n,
            // The controller flags contact itself, from the raw estimate.
            contact_time_constant_s: 0.0,
            // The supervisor watches the condition number itself.
            condition_limit: f64::INFINITY,
            use_drive_velocities: params.acceleration_source == AccelerationSource::DriveVelocities,
        })
    }

    /// Refuses settings the chosen method cannot run with (its own fields named).
    pub fn validate(params: &EstimatorParams) -> Result<()> {
        match Self::observer_params(params) {
            Some(p) => p.validate(),
            None => Ok(()),
        }
    }

    /// A fresh estimator for `params` at period `period_s` (s).
    pub fn new(params: &EstimatorParams, period_s: f64) -> Result<Self> {
        Ok(match Self::observer_params(params) {
            None => Self::Paper(PaperEstimator::new(
                params.current_process_noise_a2_per_s,
                params.current_measurement_noise_a2,
                period_s,
                params.acceleration_source,
            )),
            Some(p) => {
                let mut o = WrenchObserver::new(p, period_s)?;
                // Enabled without contact: within the contact threshold (at least 1 N).
                o.start_unloaded(params.contact_threshold_n.max(1.0));
                Self::Observer(o)
            }
        })
    }

    /// Forget the history.
    pub fn reset(&mut self) {
        match self {
            Self::Paper(p) => p.reset(),
            Self::Observer(o) => o.reset(),
        }
    }

    /// One sample, `dt_s` (s) after the last: the measured pose, leg lengths (m), the drives'
    /// leg rates (m/s) and the period-averaged motor currents (A).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        model: &Model,
        data: &mut Data,
        pose: &Pose,
        leg_lengths_m: &PerLeg,
        leg_rates_m_s: &PerLeg,
        currents_a: &PerLeg,
        dt_s: f64,
    ) -> Result<LoopEstimate> {
        match self {
            Self::Paper(p) => {
                let e = p.update(
                    model,
                    data,
                    pose,
                    leg_lengths_m,
                    leg_rates_m_s,
                    currents_a,
                    dt_s,
                )?;
                Ok(LoopEstimate {
                    wrench_base: e.wrench_base,
                    currents_filtered_a: e.currents_filtered_a,
                    currents_model_a: e.currents_model_a,
                })
            }
            Self::Observer(o) => {
                let e = o.update(
                    model,
                    data,
                    pose,
                    leg_lengths_m,
                    Some(leg_rates_m_s),
                    currents_a,
                    dt_s,
                )?;
                Ok(LoopEstimate {
                    wrench_base: e.wrench_base,
                    currents_filtered_a: PerLeg::repeat(f64::NAN),
                    currents_model_a: PerLeg::repeat(f64::NAN),
                })
            }
        }
    }
}
