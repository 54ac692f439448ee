//! Self-calibration while the machine moves freely: per leg, the share of the estimated external
//! leg force that the model's friction and offset do not explain, learnt online and removed from
//! the estimate.
//!
//! In free motion the estimated external force along leg `i` is the model's error there:
//! `r_i = -(dc_i s(v_i) + db_i v_i + do_i)` with `s(v) = tanh(v / v_s)` (the friction law of
//! equation 28), `dc` the Coulomb and `db` the viscous friction the machine has beyond the model
//! (N, N s/m), and `do` a constant leg force (N: a current offset times the force per ampere,
//! and the static share of a payload the model does not know). The parameters
//! `theta_i = [dc_i, db_i, do_i]` are the regularized least-squares fit over an exponentially
//! weighted window of free, moving samples: `theta = (S + L)^-1 b`, with
//! `S = sum w_k dt_k phi phi^T`, `b = sum w_k dt_k phi (-r)`, `phi = [s(v), v, 1]`, weights
//! `w = exp(-age / tau)` over the time the leg was moving (a time constant in seconds, so the
//! same at any period), and `L` the prior information (`prior_s` seconds of excitation at the
//! reference speed) that holds a parameter the motion does not excite at zero correction.
//!
//! Rules:
//! - only while free: the observer passes `free = false` while the estimated force or moment
//!   (low-passed over 20 ms) exceeds `freeze_force_n` or `freeze_moment_n_m`, and nothing is
//!   learnt for `settle_s` after; only for a leg moving faster than `min_speed_m_s` (at rest, stiction makes the
//!   friction anything within its Coulomb band: nothing is learnt there);
//! - nothing forgotten while not adapting: a parameter not excited is not moved;
//! - the corrections are bounded (`max_*`); one at its bound is reported as runaway
//!   ([`Adaptation::runaway`]), for the supervisor.
//!
//! Allocation-free: fixed 3x3 systems per leg.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::pose::PerLeg;
use nalgebra::{Matrix3, Vector3};

/// After a start or a reset, adaptation begins this soon, s: long enough for the estimators'
/// filters to settle (tens of ms), short against the error a mismatched model makes meanwhile
/// (5 % more friction: 15 N, 30 mm through the paper's 2 mm/N, per second of motion).
const STARTUP_S: f64 = 0.1;

/// Settings of the online adaptation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptationParams {
    /// Whether it runs.
    pub enabled: bool,
    /// Time constant of the window, s (of moving time).
    pub time_constant_s: f64,
    /// Prior information, s of excitation at `reference_speed_m_s` (regularizes towards no
    /// correction).
    pub prior_s: f64,
    /// Speed at which the prior's viscous term is weighed, m/s.
    pub reference_speed_m_s: f64,
    /// A leg slower than this is not adapted, m/s.
    pub min_speed_m_s: f64,
    /// Adaptation freezes while the estimated force (adapted, its magnitude) exceeds this, N,
    /// and for `settle_s` after. Above the contact threshold on purpose: a model error the
    /// adaptation is there to remove reads as a force too (5 % more friction than the model is
    /// some 15 N on the reference platform); a push above it is never learnt.
    pub freeze_force_n: f64,
    /// The same for the estimated moment's magnitude, N m.
    pub freeze_moment_n_m: f64,
    /// After a freeze ends, no adaptation for this long, s.
    pub settle_s: f64,
    /// Warm-up, s of adaptation after the start: meanwhile nothing freezes it and the
    /// controller holds compliance off (pure position mode), so that a machine far from its
    /// platform file (friction 1.5 times, say: errors of 100 N and more) is learnt before the
    /// estimate moves it. The machine must be free of contact then. 0: none.
    pub warmup_s: f64,
    /// Bound of the Coulomb correction, N.
    pub max_coulomb_n: f64,
    /// Bound of the viscous correction, N s/m.
    pub max_viscous_n_s_m: f64,
    /// Bound of the constant leg-force correction, N.
    pub max_offset_n: f64,
}

impl Default for AdaptationParams {
    /// On, with a 10 s window: longer than the half period of slow motions (so both
    /// directions of motion are in it), short against the warm-up of a machine (minutes).
    /// Bounds: 100 N Coulomb, 1000 N s/m viscous, 200 N constant, several times what a model
    /// error of the reference platform's drives could be.
    fn default() -> Self {
        Self {
            enabled: true,
            time_constant_s: 10.0,
            prior_s: 0.2,
            reference_speed_m_s: 0.05,
            min_speed_m_s: 0.005,
            freeze_force_n: 30.0,
            // The force's level at 0.3 m.
            freeze_moment_n_m: 10.0,
            settle_s: 1.0,
            warmup_s: 0.0,
            max_coulomb_n: 100.0,
            max_viscous_n_s_m: 1000.0,
            max_offset_n: 200.0,
        }
    }
}

impl AdaptationParams {
    /// No adaptation.
    pub fn off() -> Self {
        Self {
            enabled: false,
            ..Self::default()
        }
    }

    /// Refuses out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("estimator.adaptation.time_constant", self.time_constant_s),
            ("estimator.adaptation.prior", self.prior_s),
            (
                "estimator.adaptation.reference_speed",
                self.reference_speed_m_s,
            ),
            ("estimator.adaptation.max_coulomb", self.max_coulomb_n),
            ("estimator.adaptation.max_viscous", self.max_viscous_n_s_m),
            ("estimator.adaptation.max_offset", self.max_offset_n),
            ("estimator.adaptation.freeze_force", self.freeze_force_n),
            ("estimator.adaptation.freeze_moment", self.freeze_moment_n_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidParameter {
                    field,
                    value: v,
                    rule: "must be finite and > 0",
                });
            }
        }
        for (field, v) in [
            ("estimator.adaptation.min_speed", self.min_speed_m_s),
            ("estimator.adaptation.settle", self.settle_s),
            ("estimator.adaptation.warmup", self.warmup_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidParameter {
                    field,
                    value: v,
                    rule: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }
}

/// The learnt corrections of one leg beyond the model: Coulomb (N), viscous (N s/m) and a
/// constant leg force (N).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegCorrection {
    /// Coulomb friction beyond the model's, N.
    pub coulomb_n: f64,
    /// Viscous friction beyond the model's, N s/m.
    pub viscous_n_s_m: f64,
    /// Constant leg force beyond the model's (offset, unknown static load), N.
    pub offset_n: f64,
}

/// The adaptation's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Adaptation {
    params: AdaptationParams,
    info: [Matrix3<f64>; 6],
    moment: [Vector3<f64>; 6],
    theta: [Vector3<f64>; 6],
    /// Where the prior holds what the data do not determine (no correction, or a calibration
    /// started from).
    prior_mean: [Vector3<f64>; 6],
    since_contact_s: f64,
    smoothing_m_s: f64,
    /// Time adapted since the start, s.
    elapsed_s: f64,
}

impl Adaptation {
    /// A validated adaptation for `model` (its friction smoothing velocity), starting from no
    /// correction.
    pub fn new(params: AdaptationParams, model: &Model) -> Result<Self> {
        params.validate()?;
        let smoothing_m_s = model
            .params
            .actuator
            .friction_smoothing_velocity
            .unwrap_or(crate::params::ActuatorParams::DEFAULT_FRICTION_SMOOTHING_VELOCITY);
        Ok(Self {
            params,
            info: [Matrix3::zeros(); 6],
            moment: [Vector3::zeros(); 6],
            theta: [Vector3::zeros(); 6],
            prior_mean: [Vector3::zeros(); 6],
            since_contact_s: params.settle_s - STARTUP_S,
            smoothing_m_s,
            elapsed_s: 0.0,
        })
    }

    /// The settings.
    pub fn params(&self) -> &AdaptationParams {
        &self.params
    }

    /// Forget everything learnt.
    pub fn reset(&mut self) {
        self.info = [Matrix3::zeros(); 6];
        self.moment = [Vector3::zeros(); 6];
        self.theta = [Vector3::zeros(); 6];
        self.prior_mean = [Vector3::zeros(); 6];
        self.since_contact_s = self.params.settle_s - STARTUP_S;
        self.elapsed_s = 0.0;
    }

    /// Whether the warm-up is under way (see [`AdaptationParams::warmup_s`]).
    pub fn warming_up(&self) -> bool {
        self.params.enabled && self.elapsed_s < self.params.warmup_s
    }

    /// Starts from known corrections (a calibration), with `confidence_s` seconds of
    /// excitation's worth of information behind them.
    pub fn start_from(&mut self, corrections: &[LegCorrection; 6], confidence_s: f64) {
        for (i, c) in corrections.iter().enumerate() {
            let th = Vector3::new(c.coulomb_n, c.viscous_n_s_m, c.offset_n);
            let info = self.prior() * (confidence_s / self.params.prior_s).max(0.0);
            self.info[i] = info;
            self.moment[i] = (info + self.prior()) * th;
            self.theta[i] = th;
        }
    }

    fn prior(&self) -> Matrix3<f64> {
        let p = &self.params;
        let v = p.reference_speed_m_s;
        Matrix3::from_diagonal(&Vector3::new(p.prior_s, p.prior_s * v * v, p.prior_s))
    }

    fn regressor(&self, v: f64) -> Vector3<f64> {
        Vector3::new(libm::tanh(v / self.smoothing_m_s), v, 1.0)
    }

    /// The correction (N) to add to the raw estimated external force of each leg moving at
    /// `leg_rates_m_s` (m/s): `phi(v)^T theta`, the force the model's error makes the raw
    /// estimate read.
    pub fn correction(&self, leg_rates_m_s: &PerLeg) -> PerLeg {
        if !self.params.enabled {
            return PerLeg::zeros();
        }
        PerLeg::from_fn(|i, _| self.regressor(leg_rates_m_s[i]).dot(&self.theta[i]))
    }

    /// The friction share of the correction (N per leg), `dc_i s_i + db_i v_i`, for the
    /// friction law's direction terms `s_i` (the mean of `tanh(v / v_s)` over a window,
    /// [`Adaptation::coulomb_direction`]) and mean leg rates `v_i` (m/s): what the model's friction
    /// error made the raw estimate read over that window, negated (the offset term left out).
    pub fn friction_correction(&self, direction: &PerLeg, leg_rates_m_s: &PerLeg) -> PerLeg {
        if !self.params.enabled {
            return PerLeg::zeros();
        }
        PerLeg::from_fn(|i, _| {
            self.theta[i][0] * direction[i] + self.theta[i][1] * leg_rates_m_s[i]
        })
    }

    /// The Coulomb term's direction at a leg rate (m/s): `tanh(v / v_s)`, dimensionless.
    pub fn coulomb_direction(&self, leg_rate_m_s: f64) -> f64 {
        libm::tanh(leg_rate_m_s / self.smoothing_m_s)
    }

    /// One sample of `dt_s` (s): learns from the raw estimated external leg forces (N) at the
    /// leg rates (m/s) if `free` (no contact now) and long enough since the last contact.
    pub fn update(
        &mut self,
        raw_leg_forces_n: &PerLeg,
        leg_rates_m_s: &PerLeg,
        free: bool,
        dt_s: f64,
    ) {
        let p = self.params;
        if !(p.enabled && dt_s > 0.0 && dt_s.is_finite()) {
            return;
        }
        let warming_up = self.warming_up();
        self.elapsed_s += dt_s;
        // During the warm-up the machine is free by assumption: nothing freezes.
        let free = free || warming_up;
        if !free {
            self.since_contact_s = 0.0;
            return;
        }
        self.since_contact_s += dt_s;
        if self.since_contact_s < p.settle_s {
            return;
        }
        let forget = libm::exp(-dt_s / p.time_constant_s);
        let prior = self.prior();
        let max = Vector3::new(p.max_coulomb_n, p.max_viscous_n_s_m, p.max_offset_n);
        for i in 0..6 {
            let v = leg_rates_m_s[i];
            let r = raw_leg_forces_n[i];
            if !(v.abs() > p.min_speed_m_s) || !r.is_finite() || !v.is_finite() {
                continue;
            }
            let phi = self.regressor(v);
            // The raw estimate reads minus the model's error: learn theta from -r.
            self.info[i] = self.info[i] * forget + phi * phi.transpose() * dt_s;
            self.moment[i] = self.moment[i] * forget + phi * (-r * dt_s);
            let b = self.moment[i] + prior * self.prior_mean[i];
            if let Some(th) = (self.info[i] + prior).cholesky().map(|c| c.solve(&b)) {
                self.theta[i] = th.zip_map(&max, |t, m| t.clamp(-m, m));
            }
        }
    }

    /// The learnt corrections per leg.
    pub fn corrections(&self) -> [LegCorrection; 6] {
        core::array::from_fn(|i| LegCorrection {
            coulomb_n: self.theta[i][0],
            viscous_n_s_m: self.theta[i][1],
            offset_n: self.theta[i][2],
        })
    }

    /// Whether a correction sits at its bound: the adaptation is explaining something the
    /// friction and offset model cannot (a contact below the threshold, a broken drive).
    pub fn runaway(&self) -> bool {
        let p = &self.params;
        let max = [p.max_coulomb_n, p.max_viscous_n_s_m, p.max_offset_n];
        p.enabled
            && self
                .theta
                .iter()
                .any(|th| (0..3).any(|k| th[k].abs() >= max[k] * (1.0 - 1e-9)))
    }
}

/// The platform's parameters with learnt corrections folded in: what the controller would start
/// from to need no adaptation (a calibrated platform file, the `[calibration]` section that
/// `stewart identify` writes).
///
/// Per leg `i`, from the drive the file gives it (its `[calibration]` section, or the actuator
/// section with no offset and a unit torque-constant factor):
/// Coulomb `F_c,i + dc_i` (N), viscous `b_i + db_i` (N s/m) and current offset
/// `o_i + do_i / k_i` (A), with `k_i` the leg's force per ampere (`2 pi eta K_t / P` times its
/// torque-constant factor). The sign: the raw estimate is `-k_i (i - i_model)` and the
/// correction `phi^T theta` is added to it, so the machine draws `(dc s(v) + db v + do) / k`
/// more current than the file says; with these values [`Model::leg_motor_current`] gives
/// exactly that much more. Torque-constant factors, payload (mass, CoM) and every other
/// section are the file's. Not validated here: [`Model::new`] refuses what a reader would
/// (a friction that the corrections make negative, say).
pub fn calibrated_params(
    nominal: &crate::params::ModelParams,
    corrections: &[LegCorrection; 6],
) -> crate::params::ModelParams {
    let mut p = nominal.clone();
    let a = &p.actuator;
    let mut cal = p.calibration.unwrap_or(crate::params::CalibrationParams {
        coulomb_friction: [a.coulomb_friction; 6],
        viscous_friction: [a.viscous_friction; 6],
        current_offset: [0.0; 6],
        torque_constant_scale: [1.0; 6],
    });
    let fpa = crate::actuator::force_per_amp(a);
    for (i, c) in corrections.iter().enumerate() {
        cal.coulomb_friction[i] += c.coulomb_n;
        cal.viscous_friction[i] += c.viscous_n_s_m;
        cal.current_offset[i] += c.offset_n / (fpa * cal.torque_constant_scale[i]);
    }
    p.calibration = Some(cal);
    p
}
