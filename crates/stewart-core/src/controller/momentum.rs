//! A generalized-momentum observer of the external load (after De Luca and Mattone), in leg
//! space for the closed-chain platform. Needs leg velocities, not accelerations.
//!
//! With the leg-space model `(M_l + M_r) l_ddot + Q_l l_dot + G_l = f_drive - F_f(l_dot) + f_ext`
//! (equation 28 with the drives' reflected inertia `M_r` and friction `F_f`, and `f_ext = J^-T
//! W_ext` the external wrench seen at the legs), the momentum `p = (M_l + M_r) l_dot` obeys
//! `p_dot = f_drive - F_f - Q_l l_dot - G_l + M_l_dot l_dot + f_ext`. The observer
//! `r_dot = K (p_dot - [known part] - r)` makes the residual r follow `f_ext` with a first-order
//! lag of bandwidth K. Discretely, per sample interval: the known part at the interval's middle,
//! `p_dot` as `(p_k - p_{k-1}) / dt`, and the first-order lag applied exactly
//! (`r_k = a r_{k-1} + (1 - a) raw_k`, `a = exp(-K dt)`), stable at any sample period. The
//! current is the drives' period average, matching `(p_k - p_{k-1}) / dt`, the period's mean of
//! `p_dot`, exactly when the velocities are instantaneous (the drives'); from positions they are
//! the interval means, good to second order.

use super::observer::EstimatorInput;
use crate::actuator::reflected_inertia_kg;
use crate::data::Data;
use crate::dynamics::joint_space_terms_inverted;
use crate::error::Result;
use crate::model::Model;
use crate::pose::{PerLeg, Pose};
use nalgebra::Matrix6;

/// The leg-space balance at one instant, shared by the momentum-type observers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegBalance {
    /// `M_l + M_r`, kg.
    pub mass: Matrix6<f64>,
    /// `p = (M_l + M_r) l_dot`, N s.
    pub momentum: PerLeg,
    /// Known forces without the drive, the friction and the `M_dot l_dot` term:
    /// `-Q_l l_dot - G_l`, N (the friction is taken over the interval,
    /// [`PreviousBalance::interval_known`]).
    pub known: PerLeg,
    /// Drive forces from the measured currents less their offsets, N.
    pub drive: PerLeg,
}

/// The leg-space balance at `pose` with leg rates (m/s) and currents (A).
pub(crate) fn leg_balance(
    model: &Model,
    data: &mut Data,
    pose: &Pose,
    leg_rates_m_s: &PerLeg,
    currents_a: &PerLeg,
    reuse: bool,
) -> Result<LegBalance> {
    // The joint-space terms take the platform twist: from the leg rates through J^-1 (one
    // factorization of J for that solve; the terms' J^-1 the one forward kinematics' condition
    // bound left with it at this pose, if it did). With `reuse`, the position stage in `data`
    // if it is at `pose` (`update_position_reusing`).
    crate::kinematics::update_position_reusing(model, data, pose, reuse);
    let (lu, j_inv) = crate::kinematics::factor_and_invert_jacobian(data)?;
    let twist = lu.solve_finite(leg_rates_m_s)?;
    let terms = joint_space_terms_inverted(model, data, &j_inv, &twist)?;
    let mass =
        terms.mass_kg + Matrix6::from_diagonal_element(reflected_inertia_kg(model.actuator()));
    let known = -terms.velocity_n - terms.gravity_n;
    let drive = PerLeg::from_fn(|i, _| {
        let d = &model.leg_drives[i];
        (currents_a[i] - d.current_offset_a) * d.force_per_amp_n_a
    });
    Ok(LegBalance {
        mass,
        momentum: mass * leg_rates_m_s,
        known,
        drive,
    })
}

/// The previous sample's balance, for the known part over the interval that ends now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PreviousBalance {
    mass: Matrix6<f64>,
    known: PerLeg,
    velocity: PerLeg,
}

impl PreviousBalance {
    pub(crate) fn zero() -> Self {
        Self {
            mass: Matrix6::zeros(),
            known: PerLeg::zeros(),
            velocity: PerLeg::zeros(),
        }
    }

    /// Known forces over the interval of `dt_s` seconds to `now` (N): the known part at the
    /// interval's middle, the friction's mean over the interval ([`interval_friction`]),
    /// `M_dot l_dot` by the change of the mass matrix, and the drive force (the
    /// period-averaged current covers the interval).
    pub(crate) fn interval_known(
        &self,
        model: &Model,
        now: &LegBalance,
        leg_rates_m_s: &PerLeg,
        dt_s: f64,
    ) -> PerLeg {
        let v_mid = (leg_rates_m_s + self.velocity) * 0.5;
        let m_dot_v = (now.mass - self.mass) / dt_s * v_mid;
        let friction =
            PerLeg::from_fn(|i, _| interval_friction(model, i, self.velocity[i], leg_rates_m_s[i]));
        (now.known + self.known) * 0.5 - friction + m_dot_v + now.drive
    }

    /// Keeps `now` for the next interval.
    pub(crate) fn remember(&mut self, now: &LegBalance, leg_rates_m_s: &PerLeg) {
        self.mass = now.mass;
        self.known = now.known;
        self.velocity = *leg_rates_m_s;
    }
}

/// Leg `i`'s friction (N, [`Model::leg_friction_force`]) averaged over an interval whose leg
/// rate goes linearly from `v0_m_s` to `v1_m_s` (m/s): the viscous part's mean is its value at
/// the mean rate, the Coulomb part's `c tanh(v / v_s)` is `c v_s (ln cosh(v1 / v_s) - ln
/// cosh(v0 / v_s)) / (v1 - v0)`.
///
/// The average of the two ends, taken before, is wrong by up to the whole Coulomb force where
/// the rate crosses `v_s` (1 mm/s) within the interval: a leg reversing, or a loop's motion
/// around its reversal. At 50 Hz that error, through the estimate and the admittance, kept the
/// legs reversing: the momentum-type observers oscillated at 50 Hz once the contact gate let
/// them through (z 10-12 mm peak to peak, the legs' rates stepping 30 mm/s a sample, on the
/// reference platform without noise and friction mismatch; without Coulomb friction 0.07 mm).
pub(crate) fn interval_friction(model: &Model, i: usize, v0_m_s: f64, v1_m_s: f64) -> f64 {
    let d = &model.leg_drives[i];
    let vs = model
        .params
        .actuator
        .friction_smoothing_velocity
        .unwrap_or(crate::params::ActuatorParams::DEFAULT_FRICTION_SMOOTHING_VELOCITY);
    let (x0, x1) = (v0_m_s / vs, v1_m_s / vs);
    let mean_tanh = if (x1 - x0).abs() > 1e-6 {
        (ln_cosh(x1) - ln_cosh(x0)) / (x1 - x0)
    } else {
        libm::tanh(0.5 * (x0 + x1))
    };
    d.coulomb_n * mean_tanh + d.viscous_n_s_m * 0.5 * (v0_m_s + v1_m_s)
}

/// `ln cosh x` without overflow: `|x| + ln(1 + exp(-2 |x|)) - ln 2`; beyond `|x| = 19` the
/// middle term is below 1e-16 of it and is left out (a leg moving faster than 19 `v_s`: most
/// samples, without an exponential and a logarithm).
fn ln_cosh(x: f64) -> f64 {
    let a = x.abs();
    if a > 19.0 {
        a - core::f64::consts::LN_2
    } else {
        a + libm::log1p(libm::exp(-2.0 * a)) - core::f64::consts::LN_2
    }
}

/// The momentum observer's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumObserver {
    bandwidth_rad_s: f64,
    residual_n: PerLeg,
    momentum: PerLeg,
    previous: PreviousBalance,
    samples: u32,
    /// The residual carries on after a [`MomentumObserver::resync`] (not restarted from zero).
    warm: bool,
}

/// One step's result of a momentum-type observer (this one, and
/// [`super::wrench_kalman::WrenchKalman`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegForceEstimate {
    /// External force per leg (`J^-T W_ext`), N; zero until the observer is ready.
    pub leg_forces_n: PerLeg,
    /// Its variance per leg, N^2 (from the current noise, or the filter's covariance;
    /// infinite until ready).
    pub variance_n2: PerLeg,
}

impl MomentumObserver {
    /// An observer with bandwidth K (rad/s, > 0; checked by the caller's params).
    pub fn new(bandwidth_rad_s: f64) -> Self {
        Self {
            bandwidth_rad_s,
            residual_n: PerLeg::zeros(),
            momentum: PerLeg::zeros(),
            previous: PreviousBalance::zero(),
            samples: 0,
            warm: false,
        }
    }

    /// Drop the history, keep the residual: the next sample starts the momentum's differences
    /// again and the one after goes on from the residual (a sample whose interval the drives'
    /// period-averaged currents no longer cover: [`super::estimator::PaperEstimator::resync`]).
    pub fn resync(&mut self) {
        self.samples = 0;
        self.warm = true;
    }

    /// Forget the state.
    pub fn reset(&mut self) {
        self.samples = 0;
        self.residual_n = PerLeg::zeros();
        self.warm = false;
    }

    /// One sample `input.dt_s` after the previous: the measured `pose` of the instant, its leg
    /// velocities (`leg_rates_m_s`, m/s: the drives' or from differenced positions; zero if
    /// absent), the currents averaged over the interval that ends there (A), and the current
    /// noise standard deviation (A) for the variance. Refused if the Jacobian is singular.
    pub fn update(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &EstimatorInput,
        current_noise_std_a: f64,
    ) -> Result<LegForceEstimate> {
        self.update_reusing(model, data, input, current_noise_std_a, false)
    }

    /// [`MomentumObserver::update`]; with `reuse`, the position stage in `data` if it is at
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
        let now = leg_balance(model, data, pose, leg_rates_m_s, currents_a, reuse)?;
        let mut out = LegForceEstimate {
            leg_forces_n: PerLeg::zeros(),
            variance_n2: PerLeg::repeat(f64::INFINITY),
        };
        if self.samples >= 1 {
            let known = self
                .previous
                .interval_known(model, &now, leg_rates_m_s, dt_s);
            let raw = (now.momentum - self.momentum) / dt_s - known;
            let a = libm::exp(-self.bandwidth_rad_s * dt_s);
            self.residual_n = if self.samples == 1 && !self.warm {
                raw * (1.0 - a)
            } else {
                self.residual_n * a + raw * (1.0 - a)
            };
            self.warm = false;
            out.leg_forces_n = self.residual_n;
            out.variance_n2 = PerLeg::from_fn(|i, _| {
                let s = model.leg_drives[i].force_per_amp_n_a * current_noise_std_a;
                s * s * (1.0 - a) / (1.0 + a)
            });
        }
        self.momentum = now.momentum;
        self.previous.remember(&now, leg_rates_m_s);
        self.samples = self.samples.saturating_add(1);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::interval_friction;

    /// The closed form against the friction law integrated numerically (Simpson, 20 000
    /// panels) over a rate ramp: across zero, within the smoothing, far beyond it, equal ends.
    #[test]
    fn the_interval_friction_is_the_mean_of_the_friction_law_over_the_ramp() {
        let model = crate::platform_file::model_from_toml(include_str!(
            "../../../../presets/reference.toml"
        ))
        .unwrap();
        let cases = [
            (-0.02, 0.03),
            (0.0005, -0.0004),
            (0.0, 0.001),
            (0.15, 0.16),
            (-0.3, -0.29),
            (0.01, 0.01),
            (0.0002, 0.0002 + 1e-12),
            (-0.05, 0.05),
        ];
        for (v0, v1) in cases {
            let n = 20_000;
            let h = 1.0 / n as f64;
            let mut sum = 0.0;
            for k in 0..=n {
                let w = if k == 0 || k == n {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                sum += w * model.leg_friction_force(2, v0 + (v1 - v0) * k as f64 * h);
            }
            let numeric = sum * h / 3.0;
            let closed = interval_friction(&model, 2, v0, v1);
            assert!(
                (closed - numeric).abs() < 1e-6 * (1.0 + numeric.abs()),
                "{v0} .. {v1}: {closed} against {numeric}"
            );
        }
        // Across a reversal the ends' average (0 here) is wrong by most of the Coulomb force.
        let c = model.leg_drives[2].coulomb_n;
        let across = interval_friction(&model, 2, -0.001, 0.02);
        let ends = 0.5 * (model.leg_friction_force(2, -0.001) + model.leg_friction_force(2, 0.02));
        assert!(across - ends > 0.3 * c, "{across} against {ends}");
    }
}
