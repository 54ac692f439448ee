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
//! same at any period), and `L` the prior information (`prior_s` seconds of each parameter's
//! own excitation over the window, `prior_s diag(S) / T`, at least that at the reference
//! speed: [`Adaptation`]'s `prior`) that holds what the motion cannot tell apart (one way at
//! one speed: Coulomb, viscous and offset are one regressor) at zero correction, or at a
//! calibration started from, and pulls every parameter by the same share of its data. After a
//! tare taken while the legs moved, the constant it holds at zero is the one beyond the
//! friction share the tare took ([`Adaptation::set_tare`]).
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
//! The estimate's lag (issue 11, the harder machine): every method filters what it reads along
//! a leg (the paper method's residual filter, ~30 ms at its default; the momentum observer's
//! first order; the kalman method's filter of the momentum), so a leg-force error reaches the
//! raw estimate through that filter, `r = F(-phi^T theta)`. Fitting that `r` against the
//! regressor at the sample's own leg rates `phi(v)`, and adding `phi(v)^T theta` back
//! unfiltered, is wrong wherever `phi` changes fast: at each reversal the Coulomb term flips
//! within a few ms, the raw estimate follows over tens, and the correction, flipped at once,
//! reads as a swing of twice the learnt Coulomb force per leg (measured: -70 to +110 N in fz at
//! friction x1.5) that the admittance turns into motion. So the observer passes each sample's
//! filter ([`Response`], [`Adaptation::follow`]) and the adaptation runs its regressors through
//! the same recursion, `psi = F(phi)`: it fits `-r` against `psi` and corrects by `psi^T theta`
//! ([`Adaptation::update_filtered`], [`Adaptation::filtered_correction`]), the correction
//! lagging exactly as the error it cancels. [`Adaptation::update`] and
//! [`Adaptation::correction`] are the same for an estimate without lag (`psi = phi`).
//!
//! Allocation-free: fixed 3x3 systems per leg.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::pose::PerLeg;
use nalgebra::{Matrix3, Vector3};

/// How a method's leg-force estimate followed a leg-force error over one sample: the linear
/// recursion [`Adaptation::follow`] runs the regressors through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// First order, `y_k = y_{k-1} + g_k (u_k - y_{k-1})` with each leg's weight `g_k` of the
    /// sample (in [0, 1]): the paper method's residual filter (its Kalman gain, equation 35),
    /// the momentum observer (`1 - exp(-K dt)`). `midpoint`: `u` is the interval's mean (the
    /// mean of the regressor at this and the previous sample's leg rates: the momentum-type
    /// observers take the known forces at the interval's middle), else at this sample's rates.
    FirstOrder {
        /// The weight of this sample per leg.
        gain: PerLeg,
        /// Whether the input is the interval's mean.
        midpoint: bool,
    },
    /// A Kalman filter of the leg momentum with the force as a random walk (the kalman
    /// method): with the momentum's error `e` (measured, which integrates the error force `u`
    /// at the interval's middle, less predicted) and the force estimate `y`,
    /// `e- = e + dt (u - y)`, `y += k_f e-`, `e = (1 - k_p) e-`, with the filter's gains
    /// of the sample, `k_p` (momentum, dimensionless) and `k_f` (force, 1/s).
    Momentum {
        /// The momentum state's gain per leg.
        momentum_gain: PerLeg,
        /// The force state's gain per leg, 1/s.
        force_gain: PerLeg,
        /// The interval, s.
        dt_s: f64,
    },
}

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
    /// Prior information, s of each parameter's own excitation over the window, at least at
    /// `reference_speed_m_s` (regularizes towards no correction, or the calibration started
    /// from).
    pub prior_s: f64,
    /// The slowest speed the prior's viscous term is weighed at (it is weighed at the window's
    /// RMS leg speed if faster), and that of a calibration started from
    /// ([`Adaptation::start_from`]: `confidence_s` seconds of motion at this speed), m/s.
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
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptation {
    params: AdaptationParams,
    info: [Matrix3<f64>; 6],
    moment: [Vector3<f64>; 6],
    /// The weighted time of the samples in `info`, per leg, s.
    time_s: [f64; 6],
    theta: [Vector3<f64>; 6],
    /// Where the prior holds what the data do not determine (no correction, or a calibration
    /// started from).
    prior_mean: [Vector3<f64>; 6],
    since_contact_s: f64,
    smoothing_m_s: f64,
    /// Time adapted since the start, s.
    elapsed_s: f64,
    /// The regressors through the estimate's filter, per leg (`psi`, [`Adaptation::follow`]).
    filtered: [Vector3<f64>; 6],
    /// For [`Response::Momentum`]: the momentum error's share of each regressor, per leg.
    momentum_error: [Vector3<f64>; 6],
    /// The regressors at the previous sample's leg rates (the interval's start).
    previous: [Vector3<f64>; 6],
    /// The friction terms a moving tare took, per leg (`[s, v, 0]`, [`Adaptation::set_tare`]).
    tare: [Vector3<f64>; 6],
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
            time_s: [0.0; 6],
            theta: [Vector3::zeros(); 6],
            prior_mean: [Vector3::zeros(); 6],
            since_contact_s: params.settle_s - STARTUP_S,
            smoothing_m_s,
            elapsed_s: 0.0,
            filtered: [Vector3::zeros(); 6],
            momentum_error: [Vector3::zeros(); 6],
            previous: [Vector3::zeros(); 6],
            tare: [Vector3::zeros(); 6],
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
        self.time_s = [0.0; 6];
        self.theta = [Vector3::zeros(); 6];
        self.prior_mean = [Vector3::zeros(); 6];
        self.since_contact_s = self.params.settle_s - STARTUP_S;
        self.elapsed_s = 0.0;
        self.tare = [Vector3::zeros(); 6];
        self.restart_response();
    }

    /// The estimate's filter starts again from zero (the method was reset): so do the
    /// filtered regressors. What was learnt is kept.
    pub fn restart_response(&mut self) {
        self.filtered = [Vector3::zeros(); 6];
        self.momentum_error = [Vector3::zeros(); 6];
    }

    /// The friction law's terms over a tare's window, per leg (`direction`: the mean Coulomb
    /// direction; `leg_rates_m_s`: the mean rate, m/s; both as the estimate's filter passed
    /// them), or zeros for a tare at rest or none: the share of the friction error the tare
    /// took, `dc s + db v`, is then a constant per leg in what the adaptation learns from (the
    /// observer carries it with the legs, `WrenchObserver::offset_at`). The prior holds the
    /// constant beyond it at zero, `do + dc s + db v`, not `do` (see [`Adaptation`]'s `learn`).
    pub fn set_tare(&mut self, direction: &PerLeg, leg_rates_m_s: &PerLeg) {
        for i in 0..6 {
            self.tare[i] = Vector3::new(direction[i], leg_rates_m_s[i], 0.0);
        }
    }

    /// The estimate's filter re-anchored its momentum to the measured one (a resync of the
    /// kalman method): the momentum error's share starts again from zero; the rest is kept.
    pub fn resync_response(&mut self) {
        self.momentum_error = [Vector3::zeros(); 6];
    }

    /// One sample of the estimate's filter at leg rates `leg_rates_m_s` (m/s): the regressors
    /// `phi(v)` through `response` into `psi` (see the module's text). `None`: the method gave
    /// no estimate this sample (not ready); only the rates are kept, as the next interval's
    /// start.
    pub fn follow(&mut self, leg_rates_m_s: &PerLeg, response: Option<&Response>) {
        for i in 0..6 {
            let phi = self.regressor(leg_rates_m_s[i]);
            let mid = (phi + self.previous[i]) * 0.5;
            self.previous[i] = phi;
            if !phi.iter().all(|x| x.is_finite()) {
                continue;
            }
            match response {
                None => {}
                Some(Response::FirstOrder { gain, midpoint }) => {
                    let u = if *midpoint { mid } else { phi };
                    let g = gain[i].clamp(0.0, 1.0);
                    self.filtered[i] += (u - self.filtered[i]) * g;
                }
                Some(Response::Momentum {
                    momentum_gain,
                    force_gain,
                    dt_s,
                }) => {
                    let e = self.momentum_error[i] + (mid - self.filtered[i]) * *dt_s;
                    self.filtered[i] += e * force_gain[i];
                    self.momentum_error[i] = e * (1.0 - momentum_gain[i]);
                }
            }
        }
    }

    /// The filtered regressor of leg `i` (`psi`: its Coulomb direction, its rate in m/s and the
    /// constant, each as the estimate's filter passed it).
    pub fn filtered_regressor(&self, i: usize) -> Vector3<f64> {
        self.filtered[i]
    }

    /// Whether the warm-up is under way (see [`AdaptationParams::warmup_s`]).
    pub fn warming_up(&self) -> bool {
        self.params.enabled && self.elapsed_s < self.params.warmup_s
    }

    /// Starts from known corrections (a calibration), with `confidence_s` seconds of
    /// excitation's worth of information behind them.
    pub fn start_from(&mut self, corrections: &[LegCorrection; 6], confidence_s: f64) {
        let v = self.params.reference_speed_m_s;
        let time = confidence_s.max(0.0);
        let info = Matrix3::from_diagonal(&Vector3::new(1.0, v * v, 1.0)) * time;
        for (i, c) in corrections.iter().enumerate() {
            let th = Vector3::new(c.coulomb_n, c.viscous_n_s_m, c.offset_n);
            self.info[i] = info;
            self.time_s[i] = time;
            self.moment[i] = info * th;
            // What the data do not determine stays at the calibration.
            self.prior_mean[i] = th;
            self.theta[i] = th;
        }
    }

    /// The prior information for a leg's window information `info` (`S`) over its weighted
    /// time `time_s` (`T`), on the diagonal: `prior_s` seconds of each parameter's own
    /// excitation, `prior_s S_jj / T` (the mean of `phi_j^2` over the window), but at least
    /// that of a leg at `reference_speed_m_s` (`prior_s [1, v_ref^2, 1]`). In effect the
    /// viscous term is held at the window's RMS leg speed, or at the reference speed if the
    /// legs moved slower (the Coulomb direction's mean square is at most 1, the constant's 1).
    ///
    /// Scaled by the parameter's own excitation, not at a fixed reference speed: the pull is
    /// then the same share of the data for every parameter. At a fixed reference (0.05 m/s,
    /// the default before) the viscous term of a motion at 0.1-0.16 m/s was held 4-10 times
    /// more weakly than the Coulomb term and the offset; with the Coulomb and viscous
    /// regressors 0.9 correlated (a sine's `sign(v)` and `v`), the fit moved Coulomb's share
    /// into the viscous term: at the harder machine's warm-up end Coulomb 7.7-9.3 N of 10.9,
    /// viscous 129-143 N s/m of 109, an over-learnt viscous term that reads as negative
    /// damping, and the Coulomb error flipping at each reversal. The floor: with the own
    /// excitation alone, a few slow samples (the first 20 ms of a push, before the freeze
    /// filter sees it) held the viscous term 25 times more weakly than before, and it learnt
    /// the push (`tests/test_simulation.py`, the sustained push to the edge).
    fn prior(&self, info: &Matrix3<f64>, time_s: f64) -> Matrix3<f64> {
        let p = &self.params;
        let v = p.reference_speed_m_s;
        let floor = Vector3::new(1.0, v * v, 1.0);
        let own = if time_s > 0.0 {
            info.diagonal() / time_s
        } else {
            Vector3::zeros()
        };
        Matrix3::from_diagonal(&(own.zip_map(&floor, f64::max) * p.prior_s))
    }

    fn regressor(&self, v: f64) -> Vector3<f64> {
        Vector3::new(self.coulomb_direction(v), v, 1.0)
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

    /// The correction (N) to add to the raw estimated external force of each leg, for an
    /// estimate that lags: `psi^T theta`, the filtered regressors of [`Adaptation::follow`]
    /// (the model's error as the estimate's filter passed it).
    pub fn filtered_correction(&self) -> PerLeg {
        if !self.params.enabled {
            return PerLeg::zeros();
        }
        PerLeg::from_fn(|i, _| self.filtered[i].dot(&self.theta[i]))
    }

    /// The friction share of the correction (N per leg), `dc_i s_i + db_i v_i`, for the
    /// friction law's direction terms `s_i` (the mean of `tanh(v / v_s)` over a window,
    /// [`Adaptation::coulomb_direction`], or of the filtered regressor's first term,
    /// [`Adaptation::filtered_regressor`]) and mean leg rates `v_i` (m/s, or the second term's):
    /// what the model's friction error made the raw estimate read over that window, negated
    /// (the offset term left out).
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
        let phi: [Vector3<f64>; 6] = core::array::from_fn(|i| self.regressor(leg_rates_m_s[i]));
        self.learn(raw_leg_forces_n, &phi, leg_rates_m_s, free, dt_s);
    }

    /// As [`Adaptation::update`], for an estimate that lags: the fit on the filtered
    /// regressors of [`Adaptation::follow`] (called for this sample first).
    pub fn update_filtered(
        &mut self,
        raw_leg_forces_n: &PerLeg,
        leg_rates_m_s: &PerLeg,
        free: bool,
        dt_s: f64,
    ) {
        let psi = self.filtered;
        self.learn(raw_leg_forces_n, &psi, leg_rates_m_s, free, dt_s);
    }

    fn learn(
        &mut self,
        raw_leg_forces_n: &PerLeg,
        regressors: &[Vector3<f64>; 6],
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
        let max = Vector3::new(p.max_coulomb_n, p.max_viscous_n_s_m, p.max_offset_n);
        for i in 0..6 {
            let v = leg_rates_m_s[i];
            let r = raw_leg_forces_n[i];
            let phi = regressors[i];
            if !(v.abs() > p.min_speed_m_s) || !r.is_finite() || !phi.iter().all(|x| x.is_finite())
            {
                continue;
            }
            // The raw estimate reads minus the model's error: learn theta from -r.
            self.info[i] = self.info[i] * forget + phi * phi.transpose() * dt_s;
            self.moment[i] = self.moment[i] * forget + phi * (-r * dt_s);
            self.time_s[i] = self.time_s[i] * forget + dt_s;
            // Solved in the coordinates the prior holds at zero: with a moving tare, the
            // constant beyond the friction share it took, `phi' = A phi`,
            // `A = [[1, 0, -s], [0, 1, -v], [0, 0, 1]]`, `theta = A^T theta'`. Without, A = I.
            // The tare's share is 25-28 N per leg at friction x1.5 and 0.14 m/s: held at zero
            // as `do`, the prior's pull on it (its share of the data) left 0.5 N per leg.
            let r = self.tare[i];
            // Each parameter's own excitation, as it moves (not centred: a Coulomb term the
            // motion has not yet reversed has little centred information, and needs the prior).
            let prior = self.prior(&self.info[i], self.time_s[i]);
            let mean = self.prior_mean[i];
            let th = if r == Vector3::zeros() {
                let b = self.moment[i] + prior * mean;
                (self.info[i] + prior).cholesky().map(|c| c.solve(&b))
            } else {
                let a = Matrix3::new(1.0, 0.0, -r[0], 0.0, 1.0, -r[1], 0.0, 0.0, 1.0);
                let info = a * self.info[i] * a.transpose();
                let mean =
                    Vector3::new(mean[0], mean[1], mean[2] + r[0] * mean[0] + r[1] * mean[1]);
                let b = a * self.moment[i] + prior * mean;
                (info + prior)
                    .cholesky()
                    .map(|c| a.transpose() * c.solve(&b))
            };
            if let Some(th) = th {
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
