//! Self-calibration while the machine moves freely: per leg, the share of the estimated external
//! leg force that the model's friction and offset do not explain, learnt online and removed from
//! the estimate.
//!
//! In free motion the estimated external force along leg `i` is the model's error there:
//! `r_i = -(dc_i s(v_i) + db_i v_i + do_i + dst_i st(v_i))` with `s(v) = tanh(v / v_s)` (the
//! friction law of equation 28), `dc` the Coulomb and `db` the viscous friction the machine has
//! beyond the model (N, N s/m), `do` a constant leg force (N: a current offset times the force
//! per ampere, and the static share of a payload the model does not know), and `dst` a
//! Stribeck (breakaway) friction beyond the model's, along
//! `st(v) = exp(-(v / v_st)^2) tanh(v / v_s)` at the file's Stribeck velocity (N;
//! [`AdaptationParams::stribeck`], zero with it off). The parameters
//! `theta_i = [dc_i, db_i, do_i, dst_i]` are the regularized least-squares fit over an
//! exponentially weighted window of free, moving samples: `theta = (S + L)^-1 b`, with
//! `S = sum w_k dt_k phi phi^T`, `b = sum w_k dt_k phi (-r)`, `phi = [s(v), v, 1, st(v)]`, weights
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
//!   (low-passed over 20 ms) exceeds `freeze_force_n` or `freeze_moment_n_m` (lifted
//!   above a held residual that has shown itself to be friction, with `freeze_lift`), or while the
//!   push test holds a step in it that the model's error does not make (`super::freeze`,
//!   `push_level`), and after a
//!   contact (a freeze as long as `lookback_s`) nothing is learnt for `settle_s`, after a
//!   shorter freeze for its length and `lookback_s`; only for a
//!   leg moving faster than `min_speed_m_s` (at rest, stiction makes the friction anything
//!   within its Coulomb band: nothing is learnt there; with `slow_motion`, on a leg that moves
//!   slowly throughout, down to a tenth of it, [`Adaptation::min_speed_of`]), and in a loop
//!   only while the
//!   reference moves it that fast too (a motion it did not command is a yield to an estimated force:
//!   [`Adaptation::update_with_split`]);
//! - undone on contact: a freeze as long as `lookback_s` takes the samples of the last
//!   `lookback_s` (to twice that) out of the window again: the freeze sees a push only once
//!   the estimate has risen through its filter, and the push's first samples are not learnt;
//! - nothing forgotten while not adapting: a parameter not excited is not moved;
//! - applied near the speeds learnt at: the learnt friction change fades beyond
//!   `speed_range` times the RMS speed of the samples learnt from ([`Adaptation::speed_fade`]);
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
//! The static split ([`StaticSplit`], `static_split`, off by default): a tare is one wrench at
//! one pose, and cannot tell per-leg current offsets from a payload; away from the tare's pose
//! they differ, and the adaptation can fit the leg-space share jointly with the per-leg terms.
//! On the paper's reference (one sine in z) it cannot do so reliably: the acceleration moves
//! with the pose, so a payload's inertia reads as the split (docs/estimation.md, "Offsets or
//! payload").
//!
//! Allocation-free: fixed 4x4 systems per leg (with the split, 4x6 couplings and a 6x6 Schur
//! complement).

use crate::controller::machine_scale::MachineScale;
use crate::error::{Error, Result};
use crate::kinematics::Lu6;
use crate::model::Model;
use crate::pose::{PerLeg, Wrench};
use nalgebra::{Matrix4, Matrix6, SMatrix, Vector4};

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

impl Response {
    /// One sample of leg `i`'s recursion on a quantity `u` the estimate's filter passes (`mid`:
    /// its mean over the interval, for the filters that take it), with the filter's output `y`
    /// and, for [`Response::Momentum`], the momentum error's share `e`. The one place the
    /// methods' filters are written for what follows them: the adaptation's regressors
    /// ([`Adaptation::follow`]) and the wrench map's rows (`super::wrench_map`).
    pub(crate) fn step<V>(&self, i: usize, u: V, mid: V, y: &mut V, e: &mut V)
    where
        V: Copy
            + core::ops::Add<Output = V>
            + core::ops::Sub<Output = V>
            + core::ops::Mul<f64, Output = V>,
    {
        match self {
            Response::FirstOrder { gain, midpoint } => {
                let u = if *midpoint { mid } else { u };
                let g = gain[i].clamp(0.0, 1.0);
                *y = *y + (u - *y) * g;
            }
            Response::Momentum {
                momentum_gain,
                force_gain,
                dt_s,
            } => {
                let m = *e + (mid - *y) * *dt_s;
                *y = *y + m * force_gain[i];
                *e = m * (1.0 - momentum_gain[i]);
            }
        }
    }
}

/// After a start or a reset, adaptation begins this soon, s: long enough for the estimators'
/// filters to settle (tens of ms), short against the error a mismatched model makes meanwhile
/// (5 % more friction: 15 N, 30 mm through the paper's 2 mm/N, per second of motion).
const STARTUP_S: f64 = 0.1;

/// The shortest look-back in a loop, in periods ([`AdaptationParams::lookback_s`]): three time
/// constants of the fastest filter a loop allows (0.15 rad per sample,
/// [`super::observer::LOOP_BANDWIDTH_PER_SAMPLE`]), so that a step push of 1.05 times the
/// freeze level has frozen the adaptation before its first sample would be learnt.
pub const LOOKBACK_PERIODS: f64 = 20.0;

/// The longest look-back, as a share of the window's time constant: a contact undoes up to
/// twice the look-back of the window, and with more the correction falls back towards the
/// prior at every push (measured: a 6 s look-back at the 10 s window stopped paper-mismatch
/// at its push, the estimate 54 N short).
pub const MAX_LOOKBACK_SHARE: f64 = 0.1;

/// The [`AdaptationParams::slow_motion`] measured (off by default): 5 (the shipped scenarios
/// and the unseen machines' bench move their legs at 16-36 times `min_speed`, and keep it).
pub const SLOW_MOTION: f64 = 5.0;

/// The least [`Adaptation::min_speed_of`], as a share of `min_speed_m_s` (a tenth: 0.5 mm/s on
/// the reference platform, five times its encoders' velocity quantum at rest).
pub const SLOW_FLOOR: f64 = 0.1;

/// [`AdaptationParams::speed_range`]'s default.
pub const DEFAULT_SPEED_RANGE: f64 = 2.0;

/// The largest [`AdaptationParams::slow_motion`].
const MAX_SLOW_MOTION: f64 = 100.0;

/// The largest [`AdaptationParams::speed_range`] (beyond, there is no fade in practice).
const MAX_SPEED_RANGE: f64 = 1000.0;

/// The largest time-like adaptation setting, s.
const MAX_TIME_S: f64 = 1e9;

/// The largest speed-like adaptation setting, m/s.
const MAX_SPEED_M_S: f64 = 10.0;

/// The largest lift of the fixed freeze levels (`AdaptationParams::freeze_lift`).
pub const MAX_FREEZE_LIFT: f64 = 100.0;

/// The largest push level (`AdaptationParams::push_level`): a multiple of the residual's
/// level, capped at the fixed level anyway.
const MAX_PUSH_LEVEL: f64 = 100.0;

/// The rules [`MAX_TIME_S`] and [`MAX_SPEED_M_S`] state.
const NO_INF_TIME: &str = "must be < 1e9 s (inf is not a value here)";
const NO_INF_SPEED: &str = "must be <= 10 m/s";

/// A leg's speed over the adaptation's window: the weighted sums of `v^2 dt` (m^2/s) and `dt`
/// (s), forgotten as the window is.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SpeedWindow {
    sq: f64,
    time_s: f64,
}

impl SpeedWindow {
    const EMPTY: Self = Self {
        sq: 0.0,
        time_s: 0.0,
    };

    /// One sample at rate `v` (m/s) lasting `dt_s`, after forgetting by `forget`.
    fn add(&mut self, v: f64, dt_s: f64, forget: f64) {
        self.sq = self.sq * forget + v * v * dt_s;
        self.time_s = self.time_s * forget + dt_s;
    }

    /// The mean square speed, m^2/s^2; None before a sample.
    fn mean_square(&self) -> Option<f64> {
        (self.time_s > 0.0).then(|| self.sq / self.time_s)
    }
}

/// Sums of the window's latest samples, which a contact may still undo (the look-back), per leg.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    info: [Matrix4<f64>; 6],
    moment: [Vector4<f64>; 6],
    time_s: [f64; 6],
}

impl Pending {
    const EMPTY: Self = Self {
        info: [Matrix4::new(
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ); 6],
        moment: [Vector4::new(0.0, 0.0, 0.0, 0.0); 6],
        time_s: [0.0; 6],
    };

    fn forget(&mut self, i: usize, forget: f64) {
        self.info[i] *= forget;
        self.moment[i] *= forget;
        self.time_s[i] *= forget;
    }
}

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
    /// After a contact (a freeze as long as `lookback_s`) ends, no adaptation for this long, s
    /// (after a shorter freeze: for its length and `lookback_s`, at most this).
    pub settle_s: f64,
    /// Look-back, s: a freeze as long as this (a contact) undoes what was learnt from the
    /// samples of the last `lookback_s` to twice that before it, and is followed by
    /// `settle_s`; a shorter one (a noise peak: at 50 Hz the noise alone freezes the
    /// adaptation every second or so, for up to 260 ms; or a short tap) only pauses the
    /// learning, for its length and the look-back (the estimate's tail after a tap). At most a tenth of `time_constant_s`
    /// ([`MAX_LOOKBACK_SHARE`]). The freeze sees a push only once the estimate has risen to the freeze level
    /// through its filter, and meanwhile the legs begin to yield: without the look-back those
    /// first samples, on a machine at rest the only excited ones, were learnt as friction and
    /// offset (measured on the paper's scenario held at one pose, quiet current sensor, by the
    /// push's end: 1.1-2.3 N per leg at 1 kHz, 3.0-4.6 N at 50 Hz; the z push 6-12 % shorter
    /// than with no adaptation). Free motion is learnt at once, as without it. The default,
    /// 0.1 s, is three time constants of the paper method's residual filter at 1 kHz (30 ms)
    /// and the freeze's 20 ms filter; it is at least [`LOOKBACK_PERIODS`] periods
    /// ([`AdaptationParams::at_period`], in the loop and offline). With `static_split` there
    /// is no undo (its joint sums are not kept for one); a short freeze is still a pause.
    /// 0: none.
    pub lookback_s: f64,
    /// Warm-up, s of adaptation after the start: meanwhile nothing freezes it and the
    /// controller holds compliance off (pure position mode), so that a machine far from its
    /// platform file (friction 1.5 times, say: errors of 100 N and more) is learnt before the
    /// estimate moves it. The machine must be free of contact then. 0: none.
    pub warmup_s: f64,
    /// Bound of the Coulomb correction, N.
    pub max_coulomb_n: f64,
    /// Bound of the viscous correction, N s/m.
    pub max_viscous_n_s_m: f64,
    /// Bound of the constant leg-force correction, N (and of the static split's share).
    pub max_offset_n: f64,
    /// The freeze's push test (`super::freeze`): the learning also freezes while the estimate
    /// exceeds this many times the mean magnitude the residual had while free (at least the
    /// contact level, at most the fixed levels above), so that a push below the fixed levels
    /// is not learnt once the model's error has been. 2 (3.2 deviations of a noise residual);
    /// 0: off (only the fixed levels).
    pub push_level: f64,
    /// Whether the adaptation also tells the leg-space share of a tare (current offsets) from
    /// its platform-fixed rest (a payload), [`StaticSplit`]. Off by default: on the paper's
    /// reference (one sine in z) the pose moves with the acceleration, and an unknown payload's
    /// inertia reads as the split (docs/estimation.md, "A harder machine").
    pub static_split: bool,
    /// How far beyond the speeds it was learnt at the learnt friction is trusted: per leg,
    /// up to this many times the RMS leg speed of the samples learnt from (over the window),
    /// beyond which the learnt Coulomb and viscous change (from no correction, or from the
    /// calibration started from) fades as `edge / |v|` ([`Adaptation::speed_fade`]), so that
    /// friction learnt on slow motion is not applied to a fast yield. 2 (a sine's peak is 1.4
    /// times its RMS, a triangle's 1.7); 0: no fade.
    pub speed_range: f64,
    /// A leg whose RMS speed is below this many times `min_speed_m_s` moves slowly throughout,
    /// and is learnt below `min_speed_m_s`, down to a tenth of it
    /// ([`Adaptation::min_speed_of`]). 0 by default (off: `min_speed_m_s` for every motion);
    /// 5 learns a slow motion on a machine that sticks ([`SLOW_MOTION`]), at a risk measured
    /// in docs/estimation.md.
    pub slow_motion: f64,
    /// Whether a Stribeck (breakaway) term is learnt per leg beyond the file's: `dst_i` (N)
    /// along `exp(-(v / v_st)^2) tanh(v / v_s)`, the platform file's Stribeck velocity `v_st`
    /// (`actuator.stribeck_velocity`, 0.01 m/s by default, [`Model::stribeck_shape`]). Friction
    /// that rises towards rest is common on ball screws; without the term the learnt Coulomb
    /// and viscous friction average it over the motion, and the estimate swings at each
    /// reversal (docs/estimation.md, "Stribeck friction in the adaptation"). On by default.
    pub stribeck: bool,
    /// While a residual held frozen has shown itself to be the model's friction error
    /// (`super::friction_evidence`), the fixed freeze levels are lifted above it, to at most
    /// this many times `freeze_force_n` and `freeze_moment_n_m`, until the estimate has stayed
    /// below those for `time_constant_s` while free. 1 (the default): no lift; 4 measured
    /// (`super::freeze::MEASURED_FREEZE_LIFT`). On a machine far from its file the model's
    /// error is above the fixed level from the first motion on, and held there it is never
    /// learnt without a warm-up; lifted, a push in the seconds after the lift is partly
    /// learnt, so the machine must be free meanwhile, as in a warm-up (docs/estimation.md, "A
    /// machine far from its file, without a warm-up").
    pub freeze_lift: f64,
}

impl Default for AdaptationParams {
    /// [`AdaptationParams::for_machine`] on the reference platform's scales: 30 N and 10 N m
    /// freeze levels; 0.05 and 0.005 m/s; bounds 100 N Coulomb, 1000 N s/m viscous, 200 N
    /// constant.
    fn default() -> Self {
        Self::for_machine(&MachineScale::REFERENCE)
    }
}

impl AdaptationParams {
    /// The defaults on a machine of these scales (`controller::machine_scale`, `F`, `M`, the
    /// legs' speed `v` and viscous friction `c`): on, with a 10 s window (longer than the half
    /// period of slow motions, so both directions of motion are in it; short against the
    /// warm-up of a machine, minutes); freezing above `1.5 F` and `1.5 M` (above the contact
    /// level `F / 2` on purpose: a model error the adaptation is there to remove reads as a
    /// force too); legs adapted above `v / 100`, the prior weighed at `v / 10`; bounds `5 F`
    /// Coulomb, `5 max(c, F / (0.2 v))` viscous and `10 F` constant, several times what a
    /// model error of the drives could be.
    pub fn for_machine(scale: &MachineScale) -> Self {
        let (f, m, v) = (scale.force_n, scale.moment_n_m, scale.speed_m_s);
        Self {
            enabled: true,
            time_constant_s: 10.0,
            prior_s: 0.2,
            reference_speed_m_s: 0.1 * v,
            min_speed_m_s: 0.01 * v,
            freeze_force_n: 1.5 * f,
            freeze_moment_n_m: 1.5 * m,
            settle_s: 1.0,
            lookback_s: 0.1,
            warmup_s: 0.0,
            max_coulomb_n: 5.0 * f,
            max_viscous_n_s_m: 5.0 * scale.viscous_n_s_m.max(f / (0.2 * v)),
            max_offset_n: 10.0 * f,
            push_level: super::freeze::DEFAULT_PUSH_LEVEL,
            static_split: false,
            speed_range: DEFAULT_SPEED_RANGE,
            slow_motion: 0.0,
            stribeck: true,
            freeze_lift: 1.0,
        }
    }

    /// Whether the freeze's lift is on (`freeze_lift` above 1): only then is its evidence
    /// gathered (`super::friction_evidence`).
    pub fn lifts(&self) -> bool {
        self.freeze_lift > 1.0
    }

    /// These settings at sample period `period_s` (s): the look-back, unless off, at least
    /// [`LOOKBACK_PERIODS`] periods (a slower rate has slower filters, and the freeze sees a
    /// push later). Used in the loop and offline alike.
    pub fn at_period(mut self, period_s: f64) -> Self {
        if self.lookback_s > 0.0 && period_s.is_finite() {
            // At most a tenth of the window, whatever the rate (below 5 Hz at the 10 s window).
            let floor =
                (LOOKBACK_PERIODS * period_s).min(MAX_LOOKBACK_SHARE * self.time_constant_s);
            self.lookback_s = self.lookback_s.max(floor);
        }
        self
    }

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
            ("estimator.adaptation.lookback", self.lookback_s),
            ("estimator.adaptation.warmup", self.warmup_s),
            ("estimator.adaptation.push_level", self.push_level),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidParameter {
                    field,
                    value: v,
                    rule: "must be finite and >= 0",
                });
            }
        }
        // Not limits: "no limit" (`inf` in a scenario, passed on as the largest float) is no
        // value for these. The speeds are weighed squared.
        for (field, v, max, rule) in [
            (
                "estimator.adaptation.time_constant",
                self.time_constant_s,
                MAX_TIME_S,
                NO_INF_TIME,
            ),
            (
                "estimator.adaptation.prior",
                self.prior_s,
                MAX_TIME_S,
                NO_INF_TIME,
            ),
            (
                "estimator.adaptation.settle",
                self.settle_s,
                MAX_TIME_S,
                NO_INF_TIME,
            ),
            (
                "estimator.adaptation.warmup",
                self.warmup_s,
                MAX_TIME_S,
                NO_INF_TIME,
            ),
            (
                "estimator.adaptation.reference_speed",
                self.reference_speed_m_s,
                MAX_SPEED_M_S,
                NO_INF_SPEED,
            ),
            (
                "estimator.adaptation.min_speed",
                self.min_speed_m_s,
                MAX_SPEED_M_S,
                NO_INF_SPEED,
            ),
        ] {
            if !(v <= max) {
                return Err(Error::InvalidParameter {
                    field,
                    value: v,
                    rule,
                });
            }
        }
        if !(self.slow_motion == 0.0 || (1.0..=MAX_SLOW_MOTION).contains(&self.slow_motion)) {
            return Err(Error::InvalidParameter {
                field: "estimator.adaptation.slow_motion",
                value: self.slow_motion,
                rule: "must be 0 (off) or within 1 ..= 100 (a multiple of min_speed)",
            });
        }
        if !(self.speed_range == 0.0 || (1.0..=MAX_SPEED_RANGE).contains(&self.speed_range)) {
            return Err(Error::InvalidParameter {
                field: "estimator.adaptation.speed_range",
                value: self.speed_range,
                rule: "must be 0 (no fade) or within 1 ..= 1000 (a multiple of the learnt RMS leg speed)",
            });
        }
        if !(1.0..=MAX_FREEZE_LIFT).contains(&self.freeze_lift) {
            return Err(Error::InvalidParameter {
                field: "estimator.adaptation.freeze_lift",
                value: self.freeze_lift,
                rule: "must be within 1 ..= 100 (a multiple of the fixed freeze levels; 1 is off)",
            });
        }
        if !(self.push_level <= MAX_PUSH_LEVEL) {
            return Err(Error::InvalidParameter {
                field: "estimator.adaptation.push_level",
                value: self.push_level,
                rule: "must be <= 100 (a multiple of the residual's level; inf is not a value here, 0 is off)",
            });
        }
        if !(self.lookback_s <= MAX_LOOKBACK_SHARE * self.time_constant_s) {
            return Err(Error::InvalidParameter {
                field: "estimator.adaptation.lookback",
                value: self.lookback_s,
                rule: "must be <= time_constant / 10 (a contact undoes up to twice the look-back of the window)",
            });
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
    /// Stribeck (breakaway) friction beyond the model's, N: the amplitude along
    /// `exp(-(v / v_st)^2) tanh(v / v_s)` ([`AdaptationParams::stribeck`]).
    pub stribeck_n: f64,
}

/// The adaptation's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptation {
    params: AdaptationParams,
    info: [Matrix4<f64>; 6],
    moment: [Vector4<f64>; 6],
    /// The weighted time of the samples in `info`, per leg, s.
    time_s: [f64; 6],
    /// Per leg, the learnt samples' mean square speed over the window
    /// ([`Adaptation::speed_fade`]); a calibration started from adds none.
    learnt_speed: [SpeedWindow; 6],
    /// Per leg, the same over every free sample the learning step sees, learnt or not: the
    /// leg's own motion ([`Adaptation::min_speed_of`]).
    motion_speed: [SpeedWindow; 6],
    theta: [Vector4<f64>; 6],
    /// Where the prior holds what the data do not determine (no correction, or a calibration
    /// started from).
    prior_mean: [Vector4<f64>; 6],
    since_contact_s: f64,
    smoothing_m_s: f64,
    /// `1 / v_st` (s/m) of the Stribeck regressor, the model's; 0 with the term off (then the
    /// regressor is zero and its parameter stays at the prior's mean).
    inv_stribeck_s_m: f64,
    /// Per leg, the file's friction at rest, `F_c + F_st` (N): the learnt Stribeck term is
    /// kept at least `-(F_c + dc + F_st)`, no negative friction at rest (what the platform
    /// reader refuses in a calibrated file).
    rest_friction_n: [f64; 6],
    /// Time adapted since the start, s.
    elapsed_s: f64,
    /// The regressors through the estimate's filter, per leg (`psi`, [`Adaptation::follow`]).
    filtered: [Vector4<f64>; 6],
    /// For [`Response::Momentum`]: the momentum error's share of each regressor, per leg.
    momentum_error: [Vector4<f64>; 6],
    /// The regressors at the previous sample's leg rates (the interval's start).
    previous: [Vector4<f64>; 6],
    /// The friction terms a moving tare took, per leg (`[s, v, 0, st]`, [`Adaptation::set_tare`]).
    tare: [Vector4<f64>; 6],
    /// The look-back's samples, older and newer half, learnt from and also kept here: the older
    /// is let go when the newer is `lookback_s` old, both are undone on a contact.
    pending: [Pending; 2],
    /// Time since the newer half began, s.
    pending_s: f64,
    /// How long the adaptation has been frozen, s (0 while free).
    frozen_s: f64,
    /// The static load's leg-space share behind a tare ([`StaticSplit`]).
    split: StaticSplit,
}

/// How much of a tare is a constant force along each leg (a current offset) rather than a
/// wrench fixed to the platform (a payload): the leg-space share `a` (N per leg, in the
/// corrections' sign: the raw estimate reads `-a` along the legs), learnt from how the static
/// load changes with the pose, jointly with the per-leg friction and offset.
///
/// A tare at the mean leg Jacobian `J0` measures `W0 = -J0^T a + b` (the legs' constants and a
/// platform-fixed wrench `b`, plus a moving tare's friction share): one wrench, which at one pose
/// cannot tell the two apart (each spans all six components). Away from `J0` they differ: the
/// static load is `-J^T a + b = W0 - (J - J0)^T a`, along the legs `J^-T W0 - B a` with
/// `B = J^-T (J - J0)^T = I - J^-T J0^T` (zero at the tare's pose). So the observer removes
/// `W0 - (J - J0)^T a` ([`Adaptation::split_offset`]) and the adaptation fits, per leg `i`, the
/// residual after the fixed tare as `psi_i^T theta_i + B_i a` (`B_i` the row of leg `i`): one
/// least-squares problem over the same window, priors and gates as the per-leg fit, solved
/// each sample through the per-leg 3x3 systems and a 6x6 Schur complement for `a`. Its prior:
/// `prior_s` seconds of `a`'s own excitation over the window (all legs' rows), at least
/// `prior_s SPLIT_FLOOR^2`, towards no split (the whole tare a fixed wrench, as without it): a
/// direction the motion does not excite is not moved. Bounded by `max_offset_n` (a bound
/// reached is runaway). Measured on the paper's reference (a z sine only, the current noise
/// alone, docs/estimation.md "A harder machine"): over 12 s the fit predicts the static load
/// at a pose 0.2 m off in x to 3.7 N (one sigma), where a wrench tare is 20 N off with 0.05 A
/// offsets on every leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticSplit {
    /// The tare's mean leg Jacobian (zero: no tare with legs, nothing learnt).
    jacobian0: Matrix6<f64>,
    /// Per leg, `sum w dt psi B_i` (3x6).
    coupling: [SMatrix<f64, 4, 6>; 6],
    /// Per leg, `sum w dt B_i^T B_i`.
    gram: [Matrix6<f64>; 6],
    /// Per leg, `sum w dt B_i^T (-r)`.
    moment: [PerLeg; 6],
    share_n: PerLeg,
}

/// The least excitation the static split's prior assumes, as the share of a leg's constant
/// force that a pose change moves to the other legs (dimensionless, the size of `B`): the prior
/// holds at least as firmly as `prior_s` seconds at this excitation. The paper's z sine
/// (+-0.2 m about the tare's pose) has 0.036 RMS; 0.02 holds the split while the platform has
/// hardly left the tare's pose, where a fit would extrapolate noise.
pub const SPLIT_FLOOR: f64 = 0.02;

/// The least mean square of the Stribeck regressor `exp(-(v / v_st)^2) tanh(v / v_s)` the
/// prior assumes (dimensionless): the prior holds the Stribeck term at least as firmly as
/// `prior_s` seconds of a motion that spends about 1 % of its time within `v_st` of rest. The
/// paper's z sine (0.16 m/s peak leg rate) has about 0.03 at `v_st` = 0.01 m/s; a motion that
/// hardly reverses is held.
pub const STRIBECK_FLOOR: f64 = 0.01;

impl StaticSplit {
    fn new() -> Self {
        Self {
            jacobian0: Matrix6::zeros(),
            coupling: [SMatrix::zeros(); 6],
            gram: [Matrix6::zeros(); 6],
            moment: [PerLeg::zeros(); 6],
            share_n: PerLeg::zeros(),
        }
    }

    fn active(&self) -> bool {
        self.jacobian0.iter().any(|&v| v != 0.0)
    }
}

impl Adaptation {
    /// Copies from `from` into `to` what one sample of the observer may change
    /// ([`Adaptation::follow`], the learning step, and a tare that ends: [`Adaptation::set_tare`],
    /// [`Adaptation::set_tare_jacobian`]): the controller's commit-on-success, which saves
    /// with it and puts back with it. Not the settings and the prior's mean, which do not
    /// change in a sample; the tare's terms and the static split's state (3 kB, half of the
    /// whole) only with `tare_and_split`, to be set when a tare is under way or the split is
    /// learnt ([`Adaptation::changes_tare_or_split`], before the sample).
    pub(crate) fn copy_changing(from: &Self, to: &mut Self, tare_and_split: bool) {
        to.info = from.info;
        to.moment = from.moment;
        to.time_s = from.time_s;
        to.learnt_speed = from.learnt_speed;
        to.motion_speed = from.motion_speed;
        to.theta = from.theta;
        to.since_contact_s = from.since_contact_s;
        to.elapsed_s = from.elapsed_s;
        to.filtered = from.filtered;
        to.momentum_error = from.momentum_error;
        to.previous = from.previous;
        to.pending = from.pending;
        to.pending_s = from.pending_s;
        to.frozen_s = from.frozen_s;
        if tare_and_split {
            to.tare = from.tare;
            to.split = from.split;
        }
    }

    /// Whether a sample may change the tare's terms or the static split's state
    /// ([`Adaptation::copy_changing`]): `taring`, a tare is under way (it may end in the
    /// sample), or the split is learnt.
    pub(crate) fn changes_tare_or_split(&self, taring: bool) -> bool {
        taring || self.learns_split()
    }
}

impl Adaptation {
    /// A validated adaptation for `model` (its friction smoothing velocity), starting from no
    /// correction.
    pub fn new(params: AdaptationParams, model: &Model) -> Result<Self> {
        params.validate()?;
        let smoothing_m_s = model.smoothing_velocity_m_s;
        let inv_stribeck_s_m = if params.stribeck {
            model.inv_stribeck_velocity_s_m
        } else {
            0.0
        };
        Ok(Self {
            params,
            info: [Matrix4::zeros(); 6],
            moment: [Vector4::zeros(); 6],
            time_s: [0.0; 6],
            learnt_speed: [SpeedWindow::EMPTY; 6],
            motion_speed: [SpeedWindow::EMPTY; 6],
            theta: [Vector4::zeros(); 6],
            prior_mean: [Vector4::zeros(); 6],
            since_contact_s: params.settle_s - STARTUP_S,
            smoothing_m_s,
            inv_stribeck_s_m,
            rest_friction_n: core::array::from_fn(|i| {
                let d = &model.leg_drives[i];
                d.coulomb_n + d.stribeck_n
            }),
            elapsed_s: 0.0,
            filtered: [Vector4::zeros(); 6],
            momentum_error: [Vector4::zeros(); 6],
            previous: [Vector4::zeros(); 6],
            tare: [Vector4::zeros(); 6],
            pending: [Pending::EMPTY; 2],
            pending_s: 0.0,
            frozen_s: 0.0,
            split: StaticSplit::new(),
        })
    }

    /// The settings.
    pub fn params(&self) -> &AdaptationParams {
        &self.params
    }

    /// Forget everything learnt.
    pub fn reset(&mut self) {
        self.info = [Matrix4::zeros(); 6];
        self.moment = [Vector4::zeros(); 6];
        self.time_s = [0.0; 6];
        self.learnt_speed = [SpeedWindow::EMPTY; 6];
        self.motion_speed = [SpeedWindow::EMPTY; 6];
        self.theta = [Vector4::zeros(); 6];
        self.prior_mean = [Vector4::zeros(); 6];
        self.since_contact_s = self.params.settle_s - STARTUP_S;
        self.elapsed_s = 0.0;
        self.tare = [Vector4::zeros(); 6];
        self.drop_pending();
        self.split = StaticSplit::new();
        self.restart_response();
    }

    /// The look-back's samples are forgotten without undoing them (a start or a calibration).
    fn drop_pending(&mut self) {
        self.pending = [Pending::EMPTY; 2];
        self.pending_s = 0.0;
        self.frozen_s = 0.0;
    }

    /// The window without the look-back's samples, leg `i`: its information, moment and
    /// weighted time (rounding kept from making the information indefinite; the prior keeps
    /// the solve definite either way).
    fn without_pending(&self, i: usize) -> (Matrix4<f64>, Vector4<f64>, f64) {
        let [older, newer] = &self.pending;
        let mut info = self.info[i] - (older.info[i] + newer.info[i]);
        for k in 0..4 {
            info[(k, k)] = info[(k, k)].max(0.0);
        }
        let moment = self.moment[i] - (older.moment[i] + newer.moment[i]);
        let time_s = (self.time_s[i] - (older.time_s[i] + newer.time_s[i])).max(0.0);
        (info, moment, time_s)
    }

    /// Whether leg `i` has samples in the look-back.
    fn has_pending(&self, i: usize) -> bool {
        self.pending[0].time_s[i] + self.pending[1].time_s[i] > 0.0
    }

    /// A freeze began: until it ends, or is long enough to be a contact, the parameters are
    /// those without the look-back's samples (the window is kept).
    fn set_aside_pending(&mut self) {
        for i in 0..6 {
            if self.has_pending(i) {
                let (info, moment, time_s) = self.without_pending(i);
                self.solve_with(i, info, moment, time_s);
            }
        }
    }

    /// A contact: the look-back's samples are taken out of the window.
    fn undo_pending(&mut self) {
        for i in 0..6 {
            if self.has_pending(i) {
                let (info, moment, time_s) = self.without_pending(i);
                self.info[i] = info;
                self.moment[i] = moment;
                self.time_s[i] = time_s;
                self.solve(i);
            }
        }
        self.drop_pending();
    }

    /// The estimate's filter starts again from zero (the method was reset): so do the
    /// filtered regressors. What was learnt is kept.
    pub fn restart_response(&mut self) {
        self.filtered = [Vector4::zeros(); 6];
        self.momentum_error = [Vector4::zeros(); 6];
    }

    /// The friction law's terms over a tare's window, per leg: the mean of the filtered
    /// regressor ([`Adaptation::filtered_regressor`]: the Coulomb direction, the rate in m/s,
    /// the constant (not used here), the Stribeck regressor; each as the estimate's filter
    /// passed it), or zeros for a tare at rest or none:
    /// the share of the friction error the tare took, `dc s + db v + dst st`, is then a
    /// constant per leg in what the adaptation learns from (the observer carries it with the
    /// legs, `WrenchObserver::offset_at`). The prior holds the constant beyond it at zero,
    /// `do + dc s + db v + dst st`, not `do` (see [`Adaptation`]'s `learn`).
    pub fn set_tare(&mut self, terms: &[Vector4<f64>; 6]) {
        for (tare, t) in self.tare.iter_mut().zip(terms) {
            *tare = Vector4::new(t[0], t[1], 0.0, t[3]);
        }
    }

    /// A tare's mean leg Jacobian (dimensionless and m, `kinematics` rows `[n, r x n]`), or
    /// zeros for none (a tare set by hand, or none): the static split ([`StaticSplit`]) starts
    /// again from none, relative to this tare.
    pub fn set_tare_jacobian(&mut self, jacobian0: &Matrix6<f64>) {
        self.split = StaticSplit::new();
        self.split.jacobian0 = *jacobian0;
    }

    /// The static load's leg-space share behind the tare, N per leg ([`StaticSplit`]; zeros
    /// without a tare or before it has learnt).
    pub fn static_split(&self) -> PerLeg {
        if !(self.params.enabled && self.params.static_split) {
            return PerLeg::zeros();
        }
        self.split.share_n
    }

    /// Whether the static split is learnt: on, and a tare with legs taken ([`StaticSplit`]).
    pub fn learns_split(&self) -> bool {
        self.params.enabled && self.params.static_split && self.split.active()
    }

    /// What the static split changes in the tare at the pose whose leg Jacobian is `jacobian`
    /// (N and N m, base frame): `-(J - J0)^T a` (see [`StaticSplit`]), to add to the tare.
    pub fn split_offset(&self, jacobian: &Matrix6<f64>) -> Wrench {
        if !self.learns_split() {
            return Wrench::zeros();
        }
        -(jacobian - self.split.jacobian0).transpose() * self.split.share_n
    }

    /// The static split's regressor at the pose whose leg Jacobian `lu` factors
    /// ([`crate::kinematics::factor_jacobian`], the pose's one LU): `B = I - J^-T J0^T`
    /// ([`StaticSplit`]), or `None` without a tare with legs (or where it is not finite).
    pub fn split_regressor(&self, lu: &Lu6) -> Option<Matrix6<f64>> {
        if !self.learns_split() {
            return None;
        }
        let j0 = &self.split.jacobian0;
        let mut m = Matrix6::zeros();
        for k in 0..6 {
            m.set_column(k, &lu.solve_transpose(&j0.row(k).transpose()));
        }
        let b = Matrix6::identity() - m;
        b.iter().all(|v| v.is_finite()).then_some(b)
    }

    /// As [`Adaptation::update_filtered`], with the static split learnt jointly: `split` is
    /// [`Adaptation::split_regressor`] at this sample's pose, and `raw_leg_forces_n` the raw
    /// estimate less the tare without the split's share (`W0` and a moving tare's friction
    /// share, along the legs).
    ///
    /// `commanded_leg_rates_m_s`, where the motion is commanded (a loop): the leg rates the
    /// reference asks for (m/s). A leg is then learnt only while the reference moves it too,
    /// faster than `min_speed_m_s`: a motion the reference did not command is the admittance
    /// yielding to an estimated force, and learning friction and offsets from it explains that
    /// force away. (Measured on `scenarios/push.toml`, the platform held at home and pushed
    /// along x, 60 N ramped over 0.3 s: the legs moved only by the push's yield, the learning
    /// took the push as Coulomb, viscous and offset corrections of up to 20 N, 150 N s/m and
    /// 26 N, the estimate fell below the freeze level as it learnt, and the platform yielded
    /// 0.035 m where the admittance says 0.10 m.) `None` (a recording offline): every leg that
    /// moves.
    #[allow(clippy::too_many_arguments)]
    pub fn update_with_split(
        &mut self,
        raw_leg_forces_n: &PerLeg,
        leg_rates_m_s: &PerLeg,
        free: bool,
        dt_s: f64,
        split: Option<&Matrix6<f64>>,
        commanded_leg_rates_m_s: Option<&PerLeg>,
    ) {
        let psi = self.filtered;
        self.learn(
            raw_leg_forces_n,
            &psi,
            leg_rates_m_s,
            free,
            dt_s,
            split,
            commanded_leg_rates_m_s,
        );
    }

    /// The estimate's filter re-anchored its momentum to the measured one (a resync of the
    /// kalman method): the momentum error's share starts again from zero; the rest is kept.
    pub fn resync_response(&mut self) {
        self.momentum_error = [Vector4::zeros(); 6];
    }

    /// One sample of the estimate's filter at leg rates `leg_rates_m_s` (m/s): the regressors
    /// `phi(v)` through `response` into `psi` (see the module's text). `None`: the method gave
    /// no estimate this sample (not ready); only the rates are kept, as the next interval's
    /// start.
    pub fn follow(&mut self, leg_rates_m_s: &PerLeg, response: Option<&Response>) {
        self.follow_interval(leg_rates_m_s, None, response);
    }

    /// [`Adaptation::follow`], with the interval's own mean regressor where the estimate took
    /// the friction over the interval as the momentum-type observers do
    /// (`super::momentum::interval_friction`): `interval` holds the legs' mean rates over it
    /// (m/s: their travel divided by its length) for the viscous term and their Coulomb
    /// directions' means over it (the observer's, `LegForceEstimate::coulomb_direction`), and
    /// for the Stribeck regressor that mean times the bell at the mean rate (the bell is
    /// smooth over `v_st`, 10 mm/s, against a period's change of rate; the file's own
    /// Stribeck term the observer takes along the rate's quadratic in 16 pieces,
    /// `super::momentum::interval_mean_stribeck`, which cost 5k instructions a tick here);
    /// without, the two ends' average.
    pub fn follow_interval(
        &mut self,
        leg_rates_m_s: &PerLeg,
        interval: Option<(&PerLeg, &PerLeg)>,
        response: Option<&Response>,
    ) {
        for i in 0..6 {
            let phi = self.regressor(leg_rates_m_s[i]);
            let mut mid = (phi + self.previous[i]) * 0.5;
            if let Some((travel, direction)) = interval {
                if travel[i].is_finite() && direction[i].is_finite() {
                    mid[0] = direction[i];
                    mid[1] = travel[i];
                    mid[3] = direction[i] * self.bell(travel[i]);
                }
            }
            self.previous[i] = phi;
            if !phi.iter().all(|x| x.is_finite()) {
                continue;
            }
            if let Some(r) = response {
                r.step(
                    i,
                    phi,
                    mid,
                    &mut self.filtered[i],
                    &mut self.momentum_error[i],
                );
            }
        }
    }

    /// The filtered regressor of leg `i` (`psi`: its Coulomb direction, its rate in m/s, the
    /// constant and the Stribeck regressor, each as the estimate's filter passed it).
    pub fn filtered_regressor(&self, i: usize) -> Vector4<f64> {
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
        let info =
            Matrix4::from_diagonal(&Vector4::new(1.0, v * v, 1.0, self.stribeck_floor())) * time;
        self.drop_pending();
        for (i, c) in corrections.iter().enumerate() {
            // With the Stribeck term off there is none to start from (it would be reported
            // and saved while its regressor is zero).
            let st = if self.inv_stribeck_s_m > 0.0 {
                c.stribeck_n
            } else {
                0.0
            };
            let th = Vector4::new(c.coulomb_n, c.viscous_n_s_m, c.offset_n, st);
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
    /// that of a leg at `reference_speed_m_s` (`prior_s [1, v_ref^2, 1, STRIBECK_FLOOR]`). In effect the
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
    ///
    /// The Stribeck term's prior holds what the motion does not tell from the Coulomb term.
    /// Below a few `v_st` its regressor is nearly the Coulomb one (`st = exp(-(v/v_st)^2) s`),
    /// and a diagonal prior split a slow motion's Coulomb error between the two (a 4 N error
    /// on a 10 mm/s sine: 2.9 N Coulomb and 1.8 N Stribeck), a law that is wrong wherever the
    /// legs move faster. So it is written in the coordinates of the Coulomb term and the
    /// Stribeck term's part the window cannot explain by the Coulomb term,
    /// `st - kappa s` (`kappa = S_sc / S_ss`, the window's regression of one on the other):
    /// `p_c (dc + kappa dst)^2 + p_st dst^2`, with `p_st` the prior of that part's own
    /// excitation (`S_st,st / T - kappa^2 S_ss / T`, at least [`STRIBECK_FLOOR`]). A motion that
    /// cannot tell them apart then learns a Coulomb change and no Stribeck term; with the term
    /// off, `kappa = 0` and the prior is diagonal as before.
    fn prior(&self, info: &Matrix4<f64>, time_s: f64) -> Matrix4<f64> {
        let p = &self.params;
        let v = p.reference_speed_m_s;
        let floor = Vector4::new(1.0, v * v, 1.0, self.stribeck_floor());
        let kappa = if info[(0, 0)] > 0.0 {
            info[(0, 3)] / info[(0, 0)]
        } else {
            0.0
        };
        let mut own = Vector4::zeros();
        if time_s > 0.0 {
            own = info.diagonal() / time_s;
            // The Stribeck regressor's part the Coulomb one does not explain (a Schur
            // complement: not negative but for rounding).
            own[3] -= kappa * info[(0, 3)] / time_s;
        }
        let d = own.zip_map(&floor, f64::max) * p.prior_s;
        let mut prior = Matrix4::from_diagonal(&d);
        if kappa != 0.0 {
            prior[(0, 3)] = d[0] * kappa;
            prior[(3, 0)] = d[0] * kappa;
            prior[(3, 3)] += d[0] * kappa * kappa;
        }
        prior
    }

    /// The least mean square of the Stribeck regressor the prior assumes: [`STRIBECK_FLOOR`]
    /// with the term on, 1 with it off (the regressor is then zero, and this holds its
    /// parameter at the prior's mean).
    fn stribeck_floor(&self) -> f64 {
        if self.inv_stribeck_s_m > 0.0 {
            STRIBECK_FLOOR
        } else {
            1.0
        }
    }

    /// `phi(v) = [tanh(v / v_s), v, 1, exp(-(v / v_st)^2) tanh(v / v_s)]` (the last 0 with the
    /// Stribeck term off).
    fn regressor(&self, v: f64) -> Vector4<f64> {
        let s = self.coulomb_direction(v);
        Vector4::new(s, v, 1.0, self.bell(v) * s)
    }

    /// The Stribeck bell `exp(-(v / v_st)^2)` at leg rate `v` (m/s): 0 beyond
    /// `STRIBECK_FAR` v_st (below 1e-15 there), and with the term off.
    #[inline]
    fn bell(&self, v: f64) -> f64 {
        let x = v * self.inv_stribeck_s_m;
        if self.inv_stribeck_s_m > 0.0 && x.abs() < super::momentum::STRIBECK_FAR {
            crate::model::stribeck_shape(v, self.inv_stribeck_s_m)
        } else {
            0.0
        }
    }

    /// The correction (N) to add to the raw estimated external force of each leg moving at
    /// `leg_rates_m_s` (m/s): `phi(v)^T theta`, the force the model's error makes the raw
    /// estimate read.
    pub fn correction(&self, leg_rates_m_s: &PerLeg) -> PerLeg {
        if !self.params.enabled {
            return PerLeg::zeros();
        }
        PerLeg::from_fn(|i, _| {
            let v = leg_rates_m_s[i];
            self.faded(i, &self.regressor(v), v)
        })
    }

    /// `phi^T theta` for leg `i`'s regressor `phi` (or its filtered `psi`) at leg rate `v`
    /// (m/s), the learnt friction change faded beyond the learnt speeds
    /// ([`Adaptation::speed_fade`]).
    #[inline]
    fn faded(&self, i: usize, phi: &Vector4<f64>, v: f64) -> f64 {
        let full = phi.dot(&self.theta[i]);
        let g = self.speed_fade(i, v);
        if g == 1.0 {
            return full;
        }
        let learnt = self.theta[i] - self.prior_mean[i];
        full - (1.0 - g) * (learnt[0] * phi[0] + learnt[1] * phi[1] + learnt[3] * phi[3])
    }

    /// The slowest rate (m/s) at which leg `i` is learnt (a sample below `min_speed_m_s` only
    /// if the leg's rate and, in a loop, the commanded rate are both between this and
    /// `min_speed_m_s`): `min_speed_m_s`, or, on a leg whose
    /// own motion is slow (its RMS speed `u` over the window, every free sample the learning
    /// step saw, below `k = slow_motion` times it), `min_speed_m_s (u / (k
    /// min_speed_m_s))^2`, at least [`SLOW_FLOOR`] of `min_speed_m_s` (continuous in `u`).
    ///
    /// Why: below `min_speed` a sample of a fast motion is a reversal's instant, where the
    /// friction (stiction, a Stribeck rise, the law's smoothing) is not the rest of the
    /// motion's, and a fit of the whole motion is better without it. On a motion slow
    /// throughout (a 20 mm, 0.2 Hz x sine moves the reference platform's legs at 10 mm/s at
    /// most, half the time below the default 5 mm/s) those samples are the motion: left out,
    /// a machine whose friction rises at low speed is never learnt and lags its reference by
    /// 10-21 mm. Off by default: with it, a stop after a slow motion and a gentle push during
    /// one were measured worse (docs/estimation.md, "A machine with Stribeck friction").
    pub fn min_speed_of(&self, i: usize) -> f64 {
        let min = self.params.min_speed_m_s;
        let k = self.params.slow_motion;
        match self.motion_speed[i].mean_square() {
            // (u / (k min))^2 without the square root.
            Some(u2) if min > 0.0 && k > 0.0 => {
                min * (u2 / (k * k * min * min)).clamp(SLOW_FLOOR, 1.0)
            }
            _ => min,
        }
    }

    /// The share (in (0, 1]) of leg `i`'s learnt friction change applied at leg rate `v`
    /// (m/s): 1 up to the edge `speed_range` times the RMS speed of the samples learnt from,
    /// `edge / |v|` beyond (the Coulomb change decays as `1 / |v|`, the viscous one holds its
    /// value at the edge). 1 with nothing learnt, or `speed_range = 0`.
    ///
    /// Why: the corrections are a fit of the model's error over the speeds the motion had.
    /// Applied far outside them they extrapolate a law the machine need not follow: on a
    /// machine whose friction rises at low speed (Stribeck), a slow motion teaches a larger
    /// Coulomb friction, which at a push's fast yield (10-20 times the learnt speeds) reads
    /// as a force along the motion, a negative damping (measured: a 25 N push on a 20 mm x
    /// sine yielded 120 mm and swung; docs/estimation.md, "A machine with Stribeck friction").
    /// Faded, the estimate falls back towards the file's law there: what it would read
    /// without adaptation, a friction error against the motion if any (damping).
    pub fn speed_fade(&self, i: usize, v: f64) -> f64 {
        let k = self.params.speed_range;
        let Some(u2) = self.learnt_speed[i].mean_square().filter(|_| k > 0.0) else {
            return 1.0;
        };
        let edge = k * libm::sqrt(u2);
        let a = v.abs();
        if a <= edge || !a.is_finite() {
            1.0
        } else {
            edge / a
        }
    }

    /// The correction (N) to add to the raw estimated external force of each leg, for an
    /// estimate that lags: `psi^T theta`, the filtered regressors of [`Adaptation::follow`]
    /// (the model's error as the estimate's filter passed it).
    pub fn filtered_correction(&self) -> PerLeg {
        if !self.params.enabled {
            return PerLeg::zeros();
        }
        // The fade at the last sample's rate (the regressor's own at the rates followed).
        PerLeg::from_fn(|i, _| self.faded(i, &self.filtered[i], self.filtered[i][1]))
    }

    /// The friction share of the correction (N per leg), `dc_i s_i + db_i v_i + dst_i st_i`,
    /// for the friction law's terms over a window per leg (`[s, v, _, st]`: the mean of the
    /// filtered regressor, [`Adaptation::filtered_regressor`], as [`Adaptation::set_tare`]
    /// takes them): what the model's friction error made the raw estimate read over that
    /// window, negated (the offset term left out).
    pub fn friction_correction(&self, terms: &[Vector4<f64>; 6]) -> PerLeg {
        if !self.params.enabled {
            return PerLeg::zeros();
        }
        PerLeg::from_fn(|i, _| {
            let (th, t) = (&self.theta[i], &terms[i]);
            th[0] * t[0] + th[1] * t[1] + th[3] * t[3]
        })
    }

    /// The friction law's smoothing velocity `v_s` the Coulomb term's direction uses, m/s.
    pub fn smoothing_m_s(&self) -> f64 {
        self.smoothing_m_s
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
        let phi: [Vector4<f64>; 6] = core::array::from_fn(|i| self.regressor(leg_rates_m_s[i]));
        self.learn(
            raw_leg_forces_n,
            &phi,
            leg_rates_m_s,
            free,
            dt_s,
            None,
            None,
        );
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
        self.update_with_split(raw_leg_forces_n, leg_rates_m_s, free, dt_s, None, None);
    }

    #[allow(clippy::too_many_arguments)]
    fn learn(
        &mut self,
        raw_leg_forces_n: &PerLeg,
        regressors: &[Vector4<f64>; 6],
        leg_rates_m_s: &PerLeg,
        free: bool,
        dt_s: f64,
        split: Option<&Matrix6<f64>>,
        commanded_leg_rates_m_s: Option<&PerLeg>,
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
            // From a freeze's first sample the parameters leave out the look-back's samples
            // (what the freeze may have come too late for: a push's first samples). One as
            // long as the look-back is a contact: they are undone, and the settle time runs
            // from its end. A shorter one (a noise peak: every second or so at 50 Hz, where
            // with the settle after each the adaptation hardly ran) only pauses it. Half a
            // sample early: a time read back from a file, rounded, decides the same. Without
            // a look-back, every freeze is a contact, as before it.
            if p.lookback_s > 0.0 && self.frozen_s == 0.0 {
                self.set_aside_pending();
            }
            self.frozen_s += dt_s;
            if self.frozen_s >= p.lookback_s - 0.5 * dt_s {
                if self.frozen_s.is_finite() {
                    self.undo_pending();
                    // A contact from here on (infinite: the undo is done once).
                    self.frozen_s = f64::INFINITY;
                }
                self.since_contact_s = 0.0;
            }
            return;
        }
        if self.frozen_s > 0.0 {
            if self.frozen_s.is_finite() {
                // A freeze shorter than the look-back ended (a noise peak, or a tap): back to
                // everything learnt, and a pause as long as the freeze and the look-back, so
                // that the estimate's tail after a tap is not learnt either (at most the
                // settle time).
                let pause = (self.frozen_s + p.lookback_s).min(p.settle_s);
                self.since_contact_s = self.since_contact_s.min(p.settle_s - pause);
            }
            if self.learns_split() {
                self.solve_with_split();
            } else {
                for i in 0..6 {
                    self.solve(i);
                }
            }
        }
        self.frozen_s = 0.0;
        self.since_contact_s += dt_s;
        if self.since_contact_s < p.settle_s {
            return;
        }
        let split = split.filter(|_| self.split.active());
        // The static split's sums have no look-back (docs/estimation.md): with the split on,
        // the per-leg sums have none either, so that the joint fit sees one window. Nor has
        // the warm-up: the machine is free then by the user's word, and nothing it taught is
        // undone (undoing its last samples at a push soon after moved the offline estimate's
        // bias at 50 Hz from 1.1-3.6 to 1.8-8.2 N).
        let lookback = p.lookback_s > 0.0 && !p.static_split && !warming_up;
        if lookback {
            self.pending_s += dt_s;
            if self.pending_s >= p.lookback_s - 0.5 * dt_s {
                // The older half is old enough that no freeze can still undo it.
                self.pending = [self.pending[1], Pending::EMPTY];
                self.pending_s = 0.0;
            }
        }
        let forget = libm::exp(-dt_s / p.time_constant_s);
        let mut moved = false;
        for i in 0..6 {
            let v = leg_rates_m_s[i];
            let r = raw_leg_forces_n[i];
            let phi = regressors[i];
            if v.is_finite() {
                self.motion_speed[i].add(v, dt_s, forget);
            }
            // Above `min_speed`, commanded too in a loop; or, on a leg that moves slowly
            // throughout, slow both as it moves and as commanded (a fast leg on a slow
            // commanded motion is a yield, and is left out as below `min_speed`).
            let (min, slow) = (p.min_speed_m_s, self.min_speed_of(i));
            let c = commanded_leg_rates_m_s.map(|c| c[i].abs());
            let usual = v.abs() > min && c.is_none_or(|c| c > min);
            let slow_band = |x: f64| x > slow && x <= min;
            let slowly = slow < min && slow_band(v.abs()) && c.is_none_or(slow_band);
            if !(usual || slowly) || !r.is_finite() || !phi.iter().all(|x| x.is_finite()) {
                continue;
            }
            moved = true;
            // The raw estimate reads minus the model's error: learn theta from -r. With a
            // look-back the sample is also kept in its newer half, forgotten as the window is,
            // so that a contact can undo it.
            let x_info = phi * phi.transpose() * dt_s;
            let x_moment = phi * (-r * dt_s);
            self.info[i] = self.info[i] * forget + x_info;
            self.moment[i] = self.moment[i] * forget + x_moment;
            self.time_s[i] = self.time_s[i] * forget + dt_s;
            self.learnt_speed[i].add(v, dt_s, forget);
            if lookback {
                self.pending[0].forget(i, forget);
                let newer = &mut self.pending[1];
                newer.forget(i, forget);
                newer.info[i] += x_info;
                newer.moment[i] += x_moment;
                newer.time_s[i] += dt_s;
            }
            if let Some(b) = split {
                let row = b.row(i).transpose();
                let s = &mut self.split;
                s.coupling[i] = s.coupling[i] * forget + phi * row.transpose() * dt_s;
                s.gram[i] = s.gram[i] * forget + row * row.transpose() * dt_s;
                s.moment[i] = s.moment[i] * forget + row * (-r * dt_s);
            } else {
                self.solve(i);
            }
        }
        if moved && split.is_some() {
            self.solve_with_split();
        }
    }

    /// Leg `i`'s parameters from its window.
    fn solve(&mut self, i: usize) {
        self.solve_with(i, self.info[i], self.moment[i], self.time_s[i]);
    }

    /// Leg `i`'s parameters from a window's sums (its information, moment and weighted time).
    fn solve_with(&mut self, i: usize, info: Matrix4<f64>, moment: Vector4<f64>, time_s: f64) {
        let (h, g, a) = self.leg_system_with(i, &info, &moment, time_s);
        if let Some(c) = h.cholesky() {
            self.theta[i] = self.clamp_leg(i, a.transpose() * c.solve(&g));
        }
    }

    /// Leg `i`'s system in the coordinates the prior holds at zero: `(A S A^T + P, A m + P mu',
    /// A)`. With a moving tare, the constant beyond the friction share it took, `phi' = A phi`,
    /// `A = [[1, 0, -s], [0, 1, -v], [0, 0, 1]]`, `theta = A^T theta'`. Without, A = I.
    /// The tare's share is 25-28 N per leg at friction x1.5 and 0.14 m/s: held at zero as `do`,
    /// the prior's pull on it (its share of the data) left 0.5 N per leg.
    fn leg_system(&self, i: usize) -> (Matrix4<f64>, Vector4<f64>, Matrix4<f64>) {
        self.leg_system_with(i, &self.info[i], &self.moment[i], self.time_s[i])
    }

    /// [`Adaptation::leg_system`] for a window's sums `info` (`S`), `moment` (`m`) and weighted
    /// time, s.
    fn leg_system_with(
        &self,
        i: usize,
        info: &Matrix4<f64>,
        moment: &Vector4<f64>,
        time_s: f64,
    ) -> (Matrix4<f64>, Vector4<f64>, Matrix4<f64>) {
        let r = self.tare[i];
        // Each parameter's own excitation, as it moves (not centred: a Coulomb term the motion
        // has not yet reversed has little centred information, and needs the prior).
        let prior = self.prior(info, time_s);
        let mean = self.prior_mean[i];
        if r == Vector4::zeros() {
            // No moving tare (most runs): A = I, the same sums without the products by it.
            return (info + prior, moment + prior * mean, Matrix4::identity());
        }
        #[rustfmt::skip]
        let a = Matrix4::new(
            1.0, 0.0, -r[0], 0.0,
            0.0, 1.0, -r[1], 0.0,
            0.0, 0.0, 1.0, 0.0,
            0.0, 0.0, -r[3], 1.0,
        );
        let mean = Vector4::new(
            mean[0],
            mean[1],
            mean[2] + r[0] * mean[0] + r[1] * mean[1] + r[3] * mean[3],
            mean[3],
        );
        (
            a * info * a.transpose() + prior,
            a * moment + prior * mean,
            a,
        )
    }

    /// Leg `i`'s parameters within their bounds (`max_*`), and with the Stribeck term on, its
    /// Stribeck change no lower than what leaves the leg's friction at rest non-negative,
    /// `-(F_c + dc + F_st)` (the file's Coulomb and Stribeck friction and the learnt Coulomb
    /// change): a breakaway below zero is no friction law (the platform reader refuses it in a
    /// calibrated file), and on a machine with little Coulomb friction the fit's noise went
    /// there (measured: a 2 N Coulomb file, the learnt law negative near rest most of the run).
    fn clamp_leg(&self, i: usize, th: Vector4<f64>) -> Vector4<f64> {
        let p = &self.params;
        let max = Vector4::new(
            p.max_coulomb_n,
            p.max_viscous_n_s_m,
            p.max_offset_n,
            p.max_coulomb_n,
        );
        let mut th = th.zip_map(&max, |t, m| t.clamp(-m, m));
        if self.inv_stribeck_s_m > 0.0 {
            th[3] = th[3].max(-(self.rest_friction_n[i] + th[0]));
        }
        th
    }

    /// The joint fit of every leg's `theta` and the static split's `a` ([`StaticSplit`]): per
    /// leg `H theta' + K a = g` (`K = A C`), and for `a` `sum K^T theta' + (G + P_a) a = h`;
    /// `theta'` eliminated leg by leg, `a` from the 6x6 Schur complement.
    fn solve_with_split(&mut self) {
        let p = self.params;
        let mut schur = Matrix6::zeros();
        let mut rhs = PerLeg::zeros();
        let mut gram = Matrix6::zeros();
        let mut time_s = 0.0;
        let mut legs: [(SMatrix<f64, 4, 6>, Vector4<f64>, Matrix4<f64>); 6] =
            [(SMatrix::zeros(), Vector4::zeros(), Matrix4::identity()); 6];
        for (i, leg) in legs.iter_mut().enumerate() {
            let (h, g, a) = self.leg_system(i);
            let Some(c) = h.cholesky() else {
                return;
            };
            let k = a * self.split.coupling[i];
            let x = c.solve(&k);
            let y = c.solve(&g);
            schur += k.transpose() * x;
            rhs += self.split.moment[i] - k.transpose() * y;
            gram += self.split.gram[i];
            time_s += self.time_s[i];
            *leg = (x, y, a);
        }
        // `prior_s` seconds of every leg's rows at their mean excitation, at least the floor.
        let floor = p.prior_s * SPLIT_FLOOR * SPLIT_FLOOR;
        let own = if time_s > 0.0 {
            gram.diagonal() * (6.0 / time_s)
        } else {
            PerLeg::zeros()
        };
        let prior = Matrix6::from_diagonal(&own.map(|v| (v * p.prior_s).max(floor)));
        let Some(c) = (gram + prior - schur).cholesky() else {
            return;
        };
        let share = c.solve(&rhs);
        if !share.iter().all(|v| v.is_finite()) {
            return;
        }
        let share = share.map(|v| v.clamp(-p.max_offset_n, p.max_offset_n));
        self.split.share_n = share;
        for (i, (x, y, a)) in legs.iter().enumerate() {
            self.theta[i] = self.clamp_leg(i, a.transpose() * (y - x * share));
        }
    }

    /// The learnt corrections per leg.
    pub fn corrections(&self) -> [LegCorrection; 6] {
        core::array::from_fn(|i| LegCorrection {
            coulomb_n: self.theta[i][0],
            viscous_n_s_m: self.theta[i][1],
            offset_n: self.theta[i][2],
            stribeck_n: self.theta[i][3],
        })
    }

    /// Whether a correction (or the static split's share, [`StaticSplit`]) sits at its bound:
    /// the adaptation is explaining something the friction and offset model cannot (a contact
    /// below the threshold, a broken drive).
    pub fn runaway(&self) -> bool {
        let p = &self.params;
        let max = [
            p.max_coulomb_n,
            p.max_viscous_n_s_m,
            p.max_offset_n,
            p.max_coulomb_n,
        ];
        p.enabled
            && (self
                .theta
                .iter()
                .any(|th| (0..4).any(|k| th[k].abs() >= max[k] * (1.0 - 1e-9)))
                || self
                    .split
                    .share_n
                    .iter()
                    .any(|a| a.abs() >= p.max_offset_n * (1.0 - 1e-9)))
    }
}

/// The platform's parameters with learnt corrections folded in: what the controller would start
/// from to need no adaptation (a calibrated platform file, the `[calibration]` section that
/// `stewart identify` writes).
///
/// Per leg `i`, from the drive the file gives it (its `[calibration]` section, or the actuator
/// section with no offset and a unit torque-constant factor):
/// Coulomb `F_c,i + dc_i` (N), viscous `b_i + db_i` (N s/m), current offset
/// `o_i + do_i / k_i` (A) and, where a Stribeck term was learnt, Stribeck friction
/// `F_st,i + dst_i` (N, at the file's Stribeck velocity, which the adaptation learnt at), with `k_i` the leg's force per ampere (`2 pi eta K_t / P` times its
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
        stribeck_friction: None,
        stribeck_velocity: None,
    });
    let fpa = crate::actuator::force_per_amp(a);
    for (i, c) in corrections.iter().enumerate() {
        cal.coulomb_friction[i] += c.coulomb_n;
        cal.viscous_friction[i] += c.viscous_n_s_m;
        cal.current_offset[i] += c.offset_n / (fpa * cal.torque_constant_scale[i]);
    }
    // The Stribeck term per leg only where one was learnt (a file without stays without).
    if corrections.iter().any(|c| c.stribeck_n != 0.0) {
        let base = a.stribeck_friction.unwrap_or(0.0);
        let mut st = cal.stribeck_friction.unwrap_or([base; 6]);
        for (v, c) in st.iter_mut().zip(corrections) {
            *v += c.stribeck_n;
        }
        cal.stribeck_friction = Some(st);
    }
    p.calibration = Some(cal);
    p
}
