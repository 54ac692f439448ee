//! The paper's sensorless estimator of the external wrench (section 2.1, equations 28-37).
//!
//! Per sample: leg rates and accelerations by differencing the measured leg positions (as the
//! paper does); the platform twist and its rate from them through the Jacobian; the drive
//! forces of the model for that motion (inverse dynamics, equations 7-20) and the model current
//! through the drive's inertia and Coulomb-viscous friction (equation 28); the Kalman filter
//! (33-37); the current difference turned into an extra axial force per leg,
//! `delta_f = 2 pi eta K_t delta_i / P` (equation 32, corrected), and into the external wrench on
//! the platform through the Jacobian (equation 20): `W_ext = -J^T delta_f` (the drives push back
//! against the external load, so the extra drive force is opposite to it).
//!
//! One departure from the paper, found in the closed loop: the paper filters the measured
//! current and subtracts an unfiltered model current. The filter's lag (tens of ms) then turns
//! every acceleration of the legs into a phantom force, which the admittance turns into motion,
//! which the drives accelerate: a loop that rings or diverges at 1 kHz. Here the Kalman filter
//! runs on the difference `i_measured - i_model` (the external load's share, which is what the
//! random-walk model of the filter describes), so both terms see the same lag. The filtered
//! measured current is still computed, for the logs and the paper's figure 5.
use super::kalman::CurrentFilter;
use super::observer::EstimatorInput;
use super::AccelerationSource;
use crate::data::Data;
use crate::dynamics::inverse_dynamics_factored;
use crate::error::Result;
use crate::kinematics::{factor_jacobian, leg_accelerations, update_velocity_stage};
use crate::model::Model;
use crate::pose::{PerLeg, Pose, TwistRate, Wrench};

/// What the estimator reports each sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Estimated external force along each leg (the share of the drive force the model does
    /// not explain; positive pushes the leg out), N. The front maps it to the platform.
    pub leg_forces_n: PerLeg,
    /// Kalman-filtered motor currents, A.
    pub currents_filtered_a: PerLeg,
    /// Motor currents the model predicts for the measured motion without external load, A (one
    /// period old, see [`PaperEstimator`]; the measured currents until the estimator is ready).
    pub currents_model_a: PerLeg,
    /// Leg rates from differenced positions, m/s.
    pub leg_rates_m_s: PerLeg,
    /// Leg accelerations from differenced positions, m/s^2.
    pub leg_accelerations_m_s2: PerLeg,
    /// Variance of the estimated external force per leg (from the filter's covariance), N^2.
    pub leg_force_variance_n2: PerLeg,
}

/// The paper's estimator: differenced positions, nominal model, Kalman-filtered currents.
///
/// The motion and the current it is compared with must belong to the same instant. The drives
/// report the current averaged over each controller period (a cycle-synchronous current
/// filter, as EtherCAT drives offer). At sample k the estimator therefore evaluates the instant
/// `t_{k-1}`: central differences `l_dot = (l_k - l_{k-2}) / 2T` and
/// `l_ddot = (l_k - 2 l_{k-1} + l_{k-2}) / T^2` (a triangular window centred on `t_{k-1}`),
/// the pose at `t_{k-1}`, and the
/// mean of the last two current reports (a box window over the same two periods, also centred
/// on `t_{k-1}`). The inertial part of the current is linear in the acceleration, so the two
/// agree to second order. Windows that are not centred on the same instant (a backward
/// difference against the latest report, say) are off by half a period: at 50 Hz that reads as
/// a phantom inertia of tens of kg, more than the admittance's virtual mass, and the loop
/// oscillates. The estimate is thus one period old, and zero until three samples were seen.
///
/// Even centred, a second difference and a period average weigh the motion differently (a
/// triangle against a box); for the servo's own dynamics near 10 Hz, sampled at 50 Hz, that is
/// still some 10 % of the machine's inertia. With [`AccelerationSource::DriveVelocities`] the
/// estimator evaluates the last period instead, with its mean acceleration
/// `(v_k - v_{k-1}) / T` from the drives' velocities and its mean rate `(l_k - l_{k-1}) / T`:
/// the same box as the current, exact for the inertial part at any rate, without the delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperEstimator {
    filter: CurrentFilter,
    residual_filter: CurrentFilter,
    lengths: [PerLeg; 2],
    currents: PerLeg,
    pose: Pose,
    rates: PerLeg,
    samples: u32,
    last_dt_s: f64,
    source: AccelerationSource,
}

impl PaperEstimator {
    /// An estimator for the sample period (s) with the current filter's noise settings.
    pub fn new(q_a2_per_s: f64, r_a2: f64, period_s: f64, source: AccelerationSource) -> Self {
        let mut residual_filter = CurrentFilter::new(q_a2_per_s, r_a2, period_s);
        // No external load is assumed at the start, rather than the first noisy residual.
        residual_filter.start_at_steady_state(&PerLeg::zeros());
        Self {
            filter: CurrentFilter::new(q_a2_per_s, r_a2, period_s),
            residual_filter,
            lengths: [PerLeg::zeros(); 2],
            currents: PerLeg::zeros(),
            pose: Pose::new(nalgebra::Vector3::zeros(), nalgebra::Rotation3::identity()),
            rates: PerLeg::zeros(),
            samples: 0,
            last_dt_s: period_s,
            source,
        }
    }

    /// With the residual filter's change detector ([`CurrentFilter::with_change_detection`]).
    pub fn with_change_detection(mut self) -> Self {
        self.residual_filter = self.residual_filter.with_change_detection();
        self.residual_filter.start_at_steady_state(&PerLeg::zeros());
        self
    }

    /// Drop the history, keep the filters: the differences start again at the next sample and
    /// the estimate goes on from where the filter is once they can be formed. For a sample
    /// whose interval the drives' period-averaged currents no longer cover (one the supervisor
    /// held back): its windows would not match.
    pub fn resync(&mut self) {
        self.samples = 0;
    }

    /// The residual filter's gain of the last sample per leg (equation 35): how a leg-force
    /// error reaches the estimate (for the adaptation, [`super::adaptation::Response`]).
    pub fn residual_gain(&self) -> PerLeg {
        self.residual_filter.gain()
    }

    /// Forget the history and the filters.
    pub fn reset(&mut self) {
        self.filter.reset();
        self.residual_filter.start_at_steady_state(&PerLeg::zeros());
        self.samples = 0;
    }

    /// One sample, `input.dt_s` seconds after the previous one (the differences use the actual
    /// intervals: controller samples held back, recordings with jitter). `input.pose` is the
    /// measured pose (forward kinematics of `input.leg_lengths_m`, m), `input.leg_rates_m_s`
    /// the drives' velocities (m/s; used only with [`AccelerationSource::DriveVelocities`],
    /// zero if absent), `input.currents_a` the period-averaged motor currents (A). `data` is
    /// used as workspace. Refused if the Jacobian is singular.
    pub fn update(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &EstimatorInput,
    ) -> Result<Estimate> {
        self.update_reusing(model, data, input, false)
    }

    /// [`PaperEstimator::update`]; with `reuse`, the position stage `data` holds is used if it
    /// is at the pose the estimator evaluates (the controller's workspaces:
    /// [`crate::kinematics::update_position_reusing`]).
    pub(crate) fn update_reusing(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &EstimatorInput,
        reuse: bool,
    ) -> Result<Estimate> {
        let (pose, leg_lengths_m, currents_a, dt_s) = (
            &input.pose,
            &input.leg_lengths_m,
            &input.currents_a,
            input.dt_s,
        );
        let zero = PerLeg::zeros();
        let leg_rates_m_s = input.leg_rates_m_s.as_ref().unwrap_or(&zero);
        let filtered = self.filter.update_dt(currents_a, dt_s);
        let ready = match self.source {
            AccelerationSource::Positions => self.samples >= 2,
            AccelerationSource::DriveVelocities => self.samples >= 1,
        };
        let mut out = Estimate {
            leg_forces_n: PerLeg::zeros(),
            currents_filtered_a: filtered,
            currents_model_a: *currents_a,
            leg_rates_m_s: PerLeg::zeros(),
            leg_accelerations_m_s2: PerLeg::zeros(),
            leg_force_variance_n2: PerLeg::repeat(f64::INFINITY),
        };
        if ready {
            let (h1, h2) = (self.last_dt_s, dt_s);
            let (l_dot, l_ddot, at, current) = match self.source {
                AccelerationSource::Positions => (
                    (leg_lengths_m - self.lengths[1]) / (h1 + h2),
                    ((leg_lengths_m - self.lengths[0]) / h2
                        - (self.lengths[0] - self.lengths[1]) / h1)
                        * (2.0 / (h1 + h2)),
                    self.pose,
                    (currents_a * h2 + self.currents * h1) / (h1 + h2),
                ),
                AccelerationSource::DriveVelocities => (
                    (leg_lengths_m - self.lengths[0]) / h2,
                    (leg_rates_m_s - self.rates) / h2,
                    Pose::new(
                        (pose.position_base + self.pose.position_base) * 0.5,
                        pose.rotation,
                    ),
                    *currents_a,
                ),
            };
            crate::kinematics::update_position_reusing(model, data, &at, reuse);
            // One factorization for the three solves (twist, twist rate, inverse dynamics):
            // the velocity stage is at the same pose.
            let lu = factor_jacobian(data)?;
            let twist = lu.solve_finite(&l_dot)?;
            update_velocity_stage(data, &twist);
            let jdot_twist = leg_accelerations(data, &TwistRate::zeros());
            let twist_rate = lu.solve_finite(&(l_ddot - jdot_twist))?;
            let f_model =
                inverse_dynamics_factored(model, data, &lu, &twist_rate, &Wrench::zeros())?;
            let mut i_model = PerLeg::zeros();
            for k in 0..6 {
                i_model[k] = model.leg_motor_current(k, f_model[k], l_dot[k], l_ddot[k]);
            }
            let fpa = PerLeg::from_fn(|k, _| model.leg_drives[k].force_per_amp_n_a);
            let residual = self.residual_filter.update_dt(&(current - i_model), dt_s);
            let delta_f = residual.component_mul(&fpa);
            out.leg_forces_n = -delta_f;
            out.currents_model_a = i_model;
            out.leg_rates_m_s = l_dot;
            out.leg_accelerations_m_s2 = l_ddot;
            out.leg_force_variance_n2 = self
                .residual_filter
                .variance()
                .component_mul(&fpa.component_mul(&fpa));
        }
        self.lengths[1] = self.lengths[0];
        self.lengths[0] = *leg_lengths_m;
        self.currents = *currents_a;
        self.rates = *leg_rates_m_s;
        self.pose = *pose;
        self.last_dt_s = dt_s;
        self.samples = self.samples.saturating_add(1);
        Ok(out)
    }
}
