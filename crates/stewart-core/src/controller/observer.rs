//! One front for every wrench estimator, in the control loop and over recordings: each method
//! returns external leg forces and their variance from one [`EstimatorInput`]; the front does,
//! once for all of them, the differencing the observers need, the online adaptation of friction
//! and offsets ([`super::adaptation`]), the map to the platform (equation 20), tare (offset
//! removal at rest), a contact flag with hysteresis, an uncertainty per component, and validity
//! near singularities. Allocation-free per sample; accepts non-uniform sample times.

use super::adaptation::{Adaptation, AdaptationParams, LegCorrection, Response};
use super::current_lag::CurrentLag;
use super::estimator::PaperEstimator;
use super::freeze::{Freeze, FreezeLimits, Reversals, PUSH_NOISE_SIGMAS, REVERSAL_SMOOTHINGS};
use super::friction_evidence::FrictionEvidence;
use super::load_inertia::{FitTiming, LoadInertia};
use super::momentum::MomentumObserver;
use super::tare_rise::{TareRise, RISE_WAIT_LIMIT_S};
use super::tare_weight::TareWeight;
use super::velocity_lag::VelocityLag;
use super::wrench_kalman::WrenchKalman;
use super::wrench_map::WrenchMap;
use super::AccelerationSource;
use crate::data::Data;
use crate::error::{Error, Result};
use crate::kinematics::condition_number;
use crate::model::Model;
use crate::pose::{linear, PerLeg, Pose, Twist, Wrench};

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

/// One sample for an estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorInput {
    /// Measured pose (forward kinematics of the encoders), base frame.
    pub pose: Pose,
    /// Leg lengths from the encoders, m.
    pub leg_lengths_m: PerLeg,
    /// Leg velocities the drives report, m/s, if they do.
    pub leg_rates_m_s: Option<PerLeg>,
    /// Motor currents averaged over the interval that ends at this sample, A.
    pub currents_a: PerLeg,
    /// Time since the previous sample, s (ignored on the first).
    pub dt_s: f64,
    /// The twist the reference commands at this sample, `[v; omega]`, base frame, m/s and
    /// rad/s, in a loop; the adaptation learns a leg only while this moves it
    /// ([`super::adaptation::Adaptation::update_with_split`]). `None` (a recording offline):
    /// from whatever motion the legs make.
    pub reference_twist_base: Option<Twist>,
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
    /// Both contact levels are raised to at least this many times the rms magnitude of the
    /// force estimate's noise (`sqrt(sigma_fx^2 + sigma_fy^2 + sigma_fz^2)` from its own
    /// uncertainty), keeping their ratio: a force the estimate cannot tell from its noise is no
    /// contact, whatever the rate and the machine (0: the fixed levels only).
    pub contact_noise_sigmas: f64,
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
    /// With `use_drive_velocities`: the lag of the drives' velocities behind their positions,
    /// s, corrected ([`VelocityLag`]; 0: none); None: measured online and corrected.
    pub velocity_lag_s: Option<f64>,
    /// The lag of the drives' reported currents, s: a known first-order filter's time
    /// constant, undone by inverting the filter ([`CurrentLag`]; 0: none).
    pub current_lag_s: f64,
    /// Online adaptation of friction and offsets while free.
    pub adaptation: AdaptationParams,
    /// The paper method's change detector (`CurrentFilter::with_change_detection`): a step is
    /// followed in a few samples instead of at the filter's bandwidth. On for recordings; off
    /// in the loop by default, where it also passes the start transients of aggressive motions
    /// (they tripped the contact limit, docs/estimation.md).
    pub detect_changes: bool,
    /// Tare at start: for this long after the estimator is first ready (and after each
    /// [`WrenchObserver::restart_tare`]), s, the raw estimate is averaged (over the second
    /// half of the window, once the estimate's filter has risen to a static load:
    /// [`super::tare_rise`]; a slower filter makes the tare longer, by up to
    /// [`RISE_WAIT_LIMIT_S`]) and then subtracted as the offset; meanwhile the estimate reads
    /// zero and is not valid. The machine must be
    /// without contact then (as a force sensor is zeroed). It takes up what the model does not
    /// know of the static load: an unknown payload, current offsets. 0: no tare at start.
    pub start_tare_s: f64,
    /// Whether the share of a window's tare along gravity, taken as a load's weight (its moment
    /// turns with the platform: `tare_weight`), also brings the load's inertia: its force to
    /// accelerate, which the model does not ask of the drives, is added to the estimate through
    /// the estimate's filter (`load_inertia::LoadInertia`). Off: the tare is the static load
    /// only, and an unknown payload reads as a push against every acceleration.
    pub tare_inertia: bool,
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
        if !(self.contact_noise_sigmas.is_finite() && self.contact_noise_sigmas >= 0.0) {
            return bad(
                "estimator.noise_sigmas",
                self.contact_noise_sigmas,
                "must be finite and >= 0",
            );
        }
        if !(self.contact_time_constant_s.is_finite() && self.contact_time_constant_s >= 0.0) {
            return bad(
                "estimator.contact_filter",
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
        if !(self.start_tare_s.is_finite() && self.start_tare_s >= 0.0) {
            return bad(
                "estimator.start_tare",
                self.start_tare_s,
                "must be finite and >= 0",
            );
        }
        self.adaptation.validate()
    }

    /// These settings for an estimator in a loop closed every `period_s` seconds on `model`:
    /// the current noise the filters assume is raised where needed so that no filter is faster
    /// than [`LOOP_BANDWIDTH_PER_SAMPLE`] / `period_s`, whatever the sensor.
    ///
    /// The filters' speed follows from their process noise against the current noise: with a
    /// quiet current sensor (a drive with a fine, filtered current measurement, or a simulation
    /// without noise) the paper method's residual filter and the Kalman method's force state
    /// would pass each sample almost whole, and with them every start transient and whatever
    /// of the drives' dynamics the model does not have. Measured on the reference platform with
    /// no current noise: the paper method stopped on a false contact at 100 Hz to 1 kHz (within
    /// 2 ms of the start at 1 kHz), the Kalman method diverged at 50 Hz (and did at 0.003 A);
    /// with the floor every method ran stable at 50 Hz to 1 kHz (docs/estimation.md). The floor
    /// is that of a scalar random-walk Kalman filter whose steady-state gain is
    /// `K = 1 - exp(-LOOP_BANDWIDTH_PER_SAMPLE)`: `R = q T (1 - K) / K^2` (from the steady
    /// Riccati equation `P^2 = Q P + Q R`, `K = P / (P + R)`, `Q = q T`). The Kalman method's
    /// force is seen through a momentum difference, `R_f = (F sigma)^2 + 2 var_p / T^2` per leg
    /// (F the leg's force per ampere, `var_p` its momentum variance), so its current noise is
    /// raised until `R_f` meets the floor on every leg. The momentum observer's bandwidth is a
    /// setting of its own (its default is at most the same `0.15 / period`). The reported
    /// uncertainty is then that of the slower filter: an upper bound, never an underestimate.
    /// The adaptation's look-back, unless off, is at least
    /// [`super::adaptation::LOOKBACK_PERIODS`] periods: three time constants of that filter
    /// ([`AdaptationParams::at_period`]; offline, `recording` applies that floor too). Offline
    /// over a recording there is no loop, and the filter settings are used as given.
    pub fn in_loop(mut self, period_s: f64, model: &Model) -> Self {
        let k = 1.0 - libm::exp(-LOOP_BANDWIDTH_PER_SAMPLE);
        let floor = |q_per_s: f64| q_per_s * period_s * (1.0 - k) / (k * k);
        let std = match self.method {
            Method::Paper {
                current_process_noise_a2_per_s: q,
            } => libm::sqrt(floor(q)),
            Method::Kalman {
                force_noise_n2_per_s: q,
            } => {
                let momentum =
                    2.0 * super::wrench_kalman::MOMENTUM_VARIANCE / (period_s * period_s);
                let needed_n = libm::sqrt((floor(q) - momentum).max(0.0));
                model.leg_drives.iter().fold(0.0_f64, |std, leg| {
                    std.max(needed_n / leg.force_per_amp_n_a.abs())
                })
            }
            Method::Momentum { .. } => 0.0,
        };
        if std.is_finite() && std > self.current_noise_std_a {
            self.current_noise_std_a = std;
        }
        self.adaptation = self.adaptation.at_period(period_s);
        self
    }
}

/// The fastest estimator filter a loop closed through the estimate is given, in radians per
/// sample (bandwidth times period): [`ObserverParams::in_loop`]. The momentum observer's default
/// bandwidth has the same bound.
pub const LOOP_BANDWIDTH_PER_SAMPLE: f64 = 0.15;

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
    /// Estimated external force along each leg, adapted, N.
    pub leg_forces_n: PerLeg,
    /// The paper method's Kalman-filtered motor currents, A (NaN for the others).
    pub currents_filtered_a: PerLeg,
    /// The paper method's model motor currents, A (NaN for the others).
    pub currents_model_a: PerLeg,
    /// An adapted correction sits at its bound.
    pub adaptation_runaway: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Paper(PaperEstimator),
    Momentum(MomentumObserver),
    Kalman(WrenchKalman),
}

/// A wrench estimator with tare, contact hysteresis, uncertainty and validity.
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// The report before `prev_currents`, A (for the current window that matches the central
    /// differences' one).
    prev2_currents: PerLeg,
    prev_dt_s: f64,
    samples: u32,
    adaptation: Adaptation,
    /// The leg forces' map to the wrench through the estimate's filter.
    map: WrenchMap,
    /// When the adaptation may learn ([`Freeze`]), and which legs reverse for it.
    freeze: Freeze,
    reversals: Reversals,
    /// Whether the residual held frozen is the model's friction error (for the freeze's lift).
    evidence: FrictionEvidence,
    /// The start tare's time accumulated, s; done when it reached `start_tare_s` and half of
    /// it was averaged once the estimate had risen ([`WrenchObserver::taring`]).
    tare_elapsed_s: f64,
    /// How far the estimate has risen to a static load since the start tare began.
    tare_rise: TareRise,
    /// The samples of the tare under way (the start tare's, or a caller's:
    /// [`WrenchObserver::add_to_tare`]).
    tare_window: TareWindow,
    /// What the legs did over the last tare's window, for the share of the model's friction
    /// error the tare took if they moved ([`WrenchObserver::offset_at`]): the means of the leg
    /// Jacobian, of the Coulomb direction `tanh(v / v_s)` and of the leg rates (m/s). Zero for
    /// a tare at rest or set by hand.
    tare_legs: TareLegs,
    /// The weight in a window's tare, its moment turned with the platform.
    tare_weight: TareWeight,
    /// The tared weight's inertia through the estimate's filter (with `params.tare_inertia`).
    load_inertia: LoadInertia,
    /// Gravity, m/s^2, base frame (the model's), and the height of a tared load along the
    /// platform's z axis, m (the platform's centre of mass): for [`TareWeight`].
    gravity_base: nalgebra::Vector3<f64>,
    load_height_m: f64,
    /// After a [`WrenchObserver::resync`], until the estimate is ready again: the last ready
    /// sample's wrench and sigma (N and N m) are reported meanwhile, marked invalid.
    holding: bool,
    held_wrench: Wrench,
    held_sigma: Wrench,
    /// Whether a ready sample was seen since the start or the last reset.
    seen_ready: bool,
    /// The drives' velocity lag, measured and corrected (with `use_drive_velocities`).
    velocity_lag: VelocityLag,
    /// The drives' current lag, known and corrected.
    current_lag: CurrentLag,
}

/// Sums over a tare's window: raw estimates (N and N m) and what the legs did, and the count.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TareWindow {
    raw: Wrench,
    legs: TareLegs,
    /// The platform's rotation at the window's last sample.
    rotation: nalgebra::Matrix3<f64>,
    count: u32,
}

impl TareWindow {
    fn empty() -> Self {
        Self {
            raw: Wrench::zeros(),
            legs: TareLegs::zeros(),
            rotation: nalgebra::Matrix3::identity(),
            count: 0,
        }
    }
}

/// What the legs did over a tare's window (sums, or means).
#[derive(Debug, Clone, Copy, PartialEq)]
struct TareLegs {
    jacobian: nalgebra::Matrix6<f64>,
    /// The adaptation's filtered regressors, per leg ([`Adaptation::set_tare`]).
    terms: [nalgebra::Vector4<f64>; 6],
}

impl TareLegs {
    fn zeros() -> Self {
        Self {
            jacobian: nalgebra::Matrix6::zeros(),
            terms: [nalgebra::Vector4::zeros(); 6],
        }
    }
}

/// The adaptation's freeze levels are at least this many standard deviations of the estimate
/// (the force's and the moment's rms magnitude of their noise).
pub const FREEZE_NOISE_SIGMAS: f64 = 2.0;

/// What [`WrenchObserver::copy_changing`] copied besides the parts every update may change,
/// to copy the same back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Changing {
    /// The tare's window (a tare under way).
    tare: bool,
    /// The adaptation's tare terms and static split ([`Adaptation::copy_changing`]).
    tare_or_split: bool,
    /// The tared load's inertia (followed and fitted while a window's tare holds a weight;
    /// otherwise it is as new, and stays so).
    load: bool,
}

/// A level raised to `sigmas` times the estimate's noise `noise` where that is more (an
/// unknown noise, not finite, leaves it as it is): the contact flag's and the freeze's.
fn raised(level: f64, sigmas: f64, noise: f64) -> f64 {
    if noise.is_finite() {
        level.max(sigmas * noise)
    } else {
        level
    }
}

impl WrenchObserver {
    /// A validated observer on `model` (the adaptation's friction law); `nominal_period_s`
    /// seeds the paper estimator's first interval.
    pub fn new(params: ObserverParams, nominal_period_s: f64, model: &Model) -> Result<Self> {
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
            } => {
                let p = PaperEstimator::new(q, r, nominal_period_s, source);
                State::Paper(if params.detect_changes {
                    p.with_change_detection()
                } else {
                    p
                })
            }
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
            prev2_currents: PerLeg::zeros(),
            prev_dt_s: nominal_period_s,
            samples: 0,
            adaptation: Adaptation::new(params.adaptation, model)?,
            map: WrenchMap::new(),
            freeze: Freeze::new(),
            reversals: Reversals::new(),
            evidence: FrictionEvidence::new(),
            tare_elapsed_s: 0.0,
            tare_rise: TareRise::new(),
            tare_window: TareWindow::empty(),
            tare_legs: TareLegs::zeros(),
            tare_weight: TareWeight::zero(),
            load_inertia: LoadInertia::new(),
            gravity_base: model.gravity_base,
            load_height_m: model.params.platform.com[2],
            holding: false,
            held_wrench: Wrench::zeros(),
            held_sigma: Wrench::repeat(f64::INFINITY),
            seen_ready: false,
            velocity_lag: VelocityLag::new(params.velocity_lag_s)?,
            current_lag: CurrentLag::new(params.current_lag_s, nominal_period_s)?,
        })
    }

    /// What the next [`WrenchObserver::update`] (or [`WrenchObserver::resync`]) may change,
    /// to pass to [`WrenchObserver::copy_changing`]: the tare's parts while a tare is under
    /// way, the static split's while it is learnt, the load's inertia while a tare holds a
    /// weight.
    pub(crate) fn changing(&self) -> Changing {
        let tare = self.taring();
        Changing {
            tare,
            tare_or_split: self.adaptation.changes_tare_or_split(tare),
            load: tare || (self.params.tare_inertia && self.tare_weight.holds_weight()),
        }
    }

    /// Copies from `from` into `to` what one update may change (`changing`, from
    /// [`WrenchObserver::changing`] before it): the controller's commit-on-success saves with
    /// it, and puts back with it if the update fails. Not the settings, and the tare's window
    /// and the static split's sums only while in use: about half of the observer's 9 kB.
    pub(crate) fn copy_changing(from: &Self, to: &mut Self, changing: Changing) {
        to.state = from.state;
        to.offset = from.offset;
        to.last_raw = from.last_raw;
        to.contact = from.contact;
        to.contact_force_n = from.contact_force_n;
        to.positions = from.positions;
        to.prev_pose = from.prev_pose;
        to.prev_currents = from.prev_currents;
        to.prev2_currents = from.prev2_currents;
        to.prev_dt_s = from.prev_dt_s;
        to.samples = from.samples;
        Adaptation::copy_changing(&from.adaptation, &mut to.adaptation, changing.tare_or_split);
        to.map = from.map;
        to.freeze = from.freeze;
        to.reversals = from.reversals;
        if from.adaptation.params().lifts() {
            // Gathered only for the lift.
            to.evidence = from.evidence;
        }
        to.tare_elapsed_s = from.tare_elapsed_s;
        if changing.load {
            to.load_inertia = from.load_inertia;
        }
        if changing.tare {
            to.tare_rise = from.tare_rise;
            to.tare_window = from.tare_window;
            to.tare_legs = from.tare_legs;
            to.tare_weight = from.tare_weight;
        }
        to.holding = from.holding;
        to.held_wrench = from.held_wrench;
        to.held_sigma = from.held_sigma;
        to.seen_ready = from.seen_ready;
        to.velocity_lag = from.velocity_lag;
        to.current_lag = from.current_lag;
    }

    /// The settings.
    pub fn params(&self) -> &ObserverParams {
        &self.params
    }

    /// The drives' velocity lag, as measured and as corrected.
    pub fn velocity_lag(&self) -> &VelocityLag {
        &self.velocity_lag
    }

    /// The adaptation's learnt corrections per leg.
    pub fn corrections(&self) -> [LegCorrection; 6] {
        self.adaptation.corrections()
    }

    /// The static load's leg-space share the adaptation has told from the rest of the tare, N
    /// per leg (`adaptation::StaticSplit`: in the corrections' sign; zeros without a tare taken
    /// by the observer).
    pub fn static_split(&self) -> PerLeg {
        self.adaptation.static_split()
    }

    /// The inertia of the load the start tare found by its weight, fitted along the base axes
    /// (kg; `load_inertia::LoadInertia`): what the estimate adds for it is these masses times
    /// the load point's acceleration along each axis. Zeros without such a tare or with
    /// `tare_inertia` off.
    pub fn load_inertia_kg(&self) -> nalgebra::Vector3<f64> {
        *self.load_inertia.mass_kg()
    }

    /// Starts the adaptation from known corrections (e.g. the previous run's), with
    /// `confidence_s` seconds of excitation behind them.
    pub fn start_adaptation_from(&mut self, corrections: &[LegCorrection; 6], confidence_s: f64) {
        self.adaptation.start_from(corrections, confidence_s);
    }

    /// Assume the external force starts near zero, within `force_std_n` (N) per leg: for a
    /// control loop enabled without contact. Only the Kalman method keeps a prior (by default
    /// 1000 N, for recordings that may start under load); the others start from zero anyway.
    pub fn start_unloaded(&mut self, force_std_n: f64) {
        if let State::Kalman(k) = &mut self.state {
            k.set_force_prior(force_std_n * force_std_n);
        }
    }

    /// Forget the history (after a gap in the data); the tare and what the adaptation learnt
    /// are kept.
    pub fn reset(&mut self) {
        match &mut self.state {
            State::Paper(p) => p.reset(),
            State::Momentum(m) => m.reset(),
            State::Kalman(k) => k.reset(),
        }
        self.adaptation.restart_response();
        self.map.restart();
        self.load_inertia.restart();
        self.samples = 0;
        self.contact = false;
        self.contact_force_n = nalgebra::Vector3::repeat(f64::NAN);
        self.holding = false;
        self.seen_ready = false;
    }

    /// Drop the sample history, keep everything else (filters, contact, tare, adaptation): the
    /// differences start again at the next sample, and until the estimate is ready again the
    /// last one is reported (marked invalid). For a sample whose interval the drives'
    /// period-averaged currents no longer cover: after the supervisor held one back (a NaN,
    /// an encoder glitch), the interval is two periods and the currents only the last, so the
    /// windows of motion and current would not match; during a fast acceleration that reads
    /// as a force (on the reference platform at start-up, above the 100 N m moment limit).
    pub fn resync(&mut self) {
        match &mut self.state {
            State::Paper(p) => p.resync(),
            State::Momentum(m) => m.resync(),
            State::Kalman(k) => {
                k.resync();
                self.adaptation.resync_response();
                self.map.resync_response();
            }
        }
        // The load's velocity differences start again with the method's.
        self.load_inertia.restart();
        self.samples = 0;
        self.holding = self.seen_ready;
    }

    /// Tare again at the next samples, for `start_tare_s` (on enabling a machine: its payload
    /// may have changed meanwhile).
    pub fn restart_tare(&mut self) {
        self.tare_elapsed_s = 0.0;
        self.tare_rise = TareRise::new();
        self.tare_window = TareWindow::empty();
        self.set_tare_legs(TareLegs::zeros());
        // A new load, if any, is fitted afresh.
        self.load_inertia = LoadInertia::new();
    }

    /// What the legs did over the tare's window, for [`WrenchObserver::offset_at`] and the
    /// adaptation ([`Adaptation::set_tare`]).
    fn set_tare_legs(&mut self, legs: TareLegs) {
        self.tare_legs = legs;
        self.adaptation.set_tare(&legs.terms);
        self.adaptation.set_tare_jacobian(&legs.jacobian);
    }

    /// Adds the last sample to the tare window: its raw estimate, and the leg Jacobian in
    /// `data` (the pose of that sample: [`WrenchObserver::update`] leaves it there) and leg
    /// rates. [`WrenchObserver::finish_tare`] makes their mean the offset. The start tare uses
    /// it; so do offline tares (`recording`).
    pub fn add_to_tare(&mut self, data: &Data) {
        let w = &mut self.tare_window;
        w.raw += self.last_raw;
        w.legs.jacobian += data.jacobian;
        w.rotation = *data.pose.rotation.matrix();
        // The friction law's terms as the estimate saw them (through its filter).
        for (i, t) in w.legs.terms.iter_mut().enumerate() {
            *t += self.adaptation.filtered_regressor(i);
        }
        w.count += 1;
    }

    /// Ends the tare window: the mean raw estimate over it becomes the offset, with what the
    /// legs did ([`WrenchObserver::offset_at`]). Returns false (and changes nothing) if the
    /// window is empty.
    pub fn finish_tare(&mut self) -> bool {
        let w = self.tare_window;
        self.tare_window = TareWindow::empty();
        if w.count == 0 {
            return false;
        }
        let n = w.count as f64;
        self.offset = w.raw / n;
        self.tare_weight = TareWeight::from_tare(
            &self.offset,
            &w.rotation,
            &self.gravity_base,
            self.load_height_m,
        );
        self.load_inertia = LoadInertia::new();
        self.set_tare_legs(TareLegs {
            jacobian: w.legs.jacobian / n,
            terms: w.legs.terms.map(|t| t / n),
        });
        true
    }

    /// Whether the adaptation's warm-up is under way (the controller holds compliance off).
    pub fn warming_up(&self) -> bool {
        self.adaptation.warming_up()
    }

    /// Whether the start tare is under way: until `start_tare_s` has passed and half of it
    /// was averaged after the estimate had risen (`super::tare_rise`), or
    /// [`RISE_WAIT_LIMIT_S`] beyond `start_tare_s` at most.
    pub fn taring(&self) -> bool {
        let length = self.params.start_tare_s;
        length > 0.0
            && (self.tare_elapsed_s < length || self.tare_rise.averaged_s() < 0.5 * length)
            && self.tare_elapsed_s < length + RISE_WAIT_LIMIT_S
    }

    /// Zero the estimate here: the current raw estimate becomes the offset (at rest, no load).
    pub fn tare(&mut self) {
        self.offset = self.last_raw;
        self.tare_weight = TareWeight::zero();
        self.load_inertia = LoadInertia::new();
        self.set_tare_legs(TareLegs::zeros());
    }

    /// Sets the tare offset (N and N m; base frame), e.g. the mean raw estimate over a window at
    /// rest.
    pub fn set_offset(&mut self, offset: Wrench) {
        self.offset = offset;
        self.tare_weight = TareWeight::zero();
        self.load_inertia = LoadInertia::new();
        self.set_tare_legs(TareLegs::zeros());
    }

    /// The raw estimate of the last sample, before the tare, N and N m.
    pub fn last_raw(&self) -> &Wrench {
        &self.last_raw
    }

    /// The tare offset, N and N m: the mean raw estimate over the tare's window.
    pub fn offset(&self) -> &Wrench {
        &self.offset
    }

    /// The tare offset at the pose whose leg Jacobian `data` holds (N and N m, base frame).
    ///
    /// A tare taken while the legs move holds, besides the static load (payload, offsets), the
    /// model's friction error at those rates, `e_i = -(dc_i s_i + db_i v_i)` per leg: a force
    /// along each leg, not a wrench fixed in the base frame. Once the adaptation has learnt
    /// `dc` and `db`, that share is carried with the legs: `W_0 + (J - J_0)^T e`, with `W_0`
    /// the tare and `J_0` the mean Jacobian over its window. At the tare's pose it is the tare;
    /// at rest (`s = v = 0`) it is the tare everywhere. Without this, away from the tare's
    /// pose the friction share mapped as a fixed wrench is wrong by `(J^-T J_0^T - I) e`
    /// (at friction 1.5 times the file's, 24 N per leg while the paper's platform moves at
    /// 0.14 m/s: tens of newtons once a push has moved it 0.15 m). The same for the static
    /// load's leg-space share the adaptation has told from the platform-fixed rest (current
    /// offsets against a payload: `- (J - J0)^T a`, `adaptation::StaticSplit`).
    ///
    /// A window's tare (the start tare's, [`WrenchObserver::finish_tare`]) also carries its
    /// weight's moment with the platform's rotation (`tare_weight`): the share of the tared
    /// force along gravity acts at a platform point, so its moment about the origin turns with
    /// the platform (a payload above the origin held as a fixed wrench is a negative rotational
    /// stiffness `m g h`).
    pub fn offset_at(&self, data: &Data) -> Wrench {
        let m = self.tare_weight.moment_change(data.pose.rotation.matrix());
        let weight = Wrench::new(0.0, 0.0, 0.0, m.x, m.y, m.z);
        let Some(error) = self.tare_friction_error() else {
            return self.offset + weight;
        };
        self.offset
            + weight
            + (data.jacobian - self.tare_legs.jacobian).transpose() * error
            + self.adaptation.split_offset(&data.jacobian)
    }

    /// The model's friction error along each leg at what the legs did over the tare's window,
    /// as far as the adaptation has learnt it (N, `e = -(dc s + db v + dst st)`): the share of the tare
    /// that moves with the legs. None for a tare at rest, set by hand, or none.
    fn tare_friction_error(&self) -> Option<PerLeg> {
        let t = &self.tare_legs;
        if t.jacobian.as_slice().iter().all(|&v| v == 0.0) {
            return None;
        }
        Some(-self.adaptation.friction_correction(&t.terms))
    }

    /// The mass of the load a window's tare found by its weight, kg: the tare's force along
    /// gravity over `g`, without the share of the model's friction error it took while the
    /// legs moved as far as the adaptation has learnt it (`J0^T e`, [`WrenchObserver::offset_at`]:
    /// a tare on a moving z axis holds tens of newtons of it along gravity, which are no
    /// weight). Negative where the machine is lighter than its model, down to `-lightest_kg`;
    /// zero without such a tare.
    fn tared_mass_kg(&self, lightest_kg: f64) -> f64 {
        let g2 = self.gravity_base.norm_squared();
        if !(self.tare_weight.holds_weight() && g2 > 0.0) {
            return 0.0;
        }
        let friction = self
            .tare_friction_error()
            .map_or(Wrench::zeros(), |e| self.tare_legs.jacobian.transpose() * e);
        (linear(&(self.offset - friction)).dot(&self.gravity_base) / g2).max(-lightest_kg)
    }

    /// One sample (`input.dt_s` after the previous one, ignored on the first). `data` is
    /// workspace.
    pub fn update(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &EstimatorInput,
    ) -> Result<ObserverOutput> {
        self.update_staged(model, data, None, input)
    }

    /// [`WrenchObserver::update`] on the controller's workspaces: with `work`, `data` holds the
    /// position stage at `input.pose` (forward kinematics left it) and is used as it is, and
    /// the method evaluates in `work`, whose position stage is used if it is at the method's
    /// instant (the last sample's pose: `work` is the last sample's `data`). Without, as
    /// `update`. The same results either way (`update_position_reusing`).
    pub(crate) fn update_staged(
        &mut self,
        model: &Model,
        data: &mut Data,
        work: Option<&mut Data>,
        input: &EstimatorInput,
    ) -> Result<ObserverOutput> {
        let reuse = work.is_some();
        // The currents without the lag of the drives' current filter (`current_lag`).
        let led;
        let input = if self.current_lag.tau_s() > 0.0 {
            let previous = self.samples > 0;
            led = EstimatorInput {
                currents_a: self
                    .current_lag
                    .currents(&input.currents_a, input.dt_s, previous),
                ..*input
            };
            &led
        } else {
            input
        };
        // The currents delayed as the drives' velocities lag (`velocity_lag`).
        let lagged;
        let input = match (input.leg_rates_m_s, self.params.use_drive_velocities) {
            (Some(r), true) => {
                let previous = self.samples > 0;
                let lag = &mut self.velocity_lag;
                lag.measure(&input.leg_lengths_m, &r, input.dt_s, previous);
                lagged = EstimatorInput {
                    currents_a: lag.currents(&input.currents_a, input.dt_s, previous),
                    ..*input
                };
                &lagged
            }
            _ => input,
        };
        let method_data: &mut Data = match work {
            Some(w) => w,
            None => &mut *data,
        };
        let (pose, leg_lengths_m, currents_a, dt_s) = (
            &input.pose,
            &input.leg_lengths_m,
            &input.currents_a,
            input.dt_s,
        );
        let drive_rates = match (input.leg_rates_m_s, self.params.use_drive_velocities) {
            (Some(r), true) => Some(r),
            _ => None,
        };
        // The instant the momentum-type observers evaluate, with its velocity and the current
        // averaged over the interval that ends there. With the drives' velocities: now, over the
        // last interval. From positions: the previous sample, with the central difference
        // around it and the previous report (the interval before it), so that the momentum's
        // change and the averaged current cover the same interval.
        let instant = match drive_rates {
            Some(r) => Some(EstimatorInput {
                leg_rates_m_s: Some(r),
                ..*input
            }),
            None if self.samples >= 2 => Some(EstimatorInput {
                pose: self.prev_pose,
                leg_lengths_m: self.positions[0],
                leg_rates_m_s: Some((leg_lengths_m - self.positions[1]) / (dt_s + self.prev_dt_s)),
                // The current over the window the central differences see: their change of
                // momentum weighs the acceleration with a trapezoid over three intervals
                // (second moment 5 T^2 / 12), one report is a box over one (T^2 / 12); the
                // reports around it weighted 1/6, 2/3, 1/6 match it to second order. With the
                // one report a ramp's corner at 1 kHz read 77 / 136 N (momentum / kalman),
                // now 24 / 46 N (docs/estimation.md, "A ramp's corner").
                currents_a: if self.samples >= 3 {
                    (self.prev2_currents + self.prev_currents * 4.0 + currents_a) / 6.0
                } else {
                    self.prev_currents
                },
                dt_s: self.prev_dt_s,
                reference_twist_base: input.reference_twist_base,
            }),
            None => None,
        };
        let noise = self.params.current_noise_std_a;
        let nan = PerLeg::repeat(f64::NAN);
        let unready = (
            PerLeg::zeros(),
            PerLeg::repeat(f64::INFINITY),
            false,
            nan,
            nan,
        );
        // The momentum-type observers' Coulomb directions over the interval, for the
        // adaptation's interval regressor.
        let mut direction = nan;
        let (leg_forces, variance, ready, filtered, modelled) = match &mut self.state {
            State::Paper(p) => {
                let at = EstimatorInput {
                    leg_rates_m_s: drive_rates,
                    ..*input
                };
                let e = p.update_reusing(model, method_data, &at, reuse)?;
                let ready = e.leg_force_variance_n2[0].is_finite();
                let v = e.leg_force_variance_n2;
                (
                    e.leg_forces_n,
                    v,
                    ready,
                    e.currents_filtered_a,
                    e.currents_model_a,
                )
            }
            State::Momentum(m) => match instant {
                Some(at) => {
                    let e = m.update_reusing(model, method_data, &at, noise, reuse)?;
                    let ready = e.variance_n2[0].is_finite();
                    direction = e.coulomb_direction;
                    (e.leg_forces_n, e.variance_n2, ready, nan, nan)
                }
                None => unready,
            },
            State::Kalman(kf) => match instant {
                Some(at) => {
                    let e = kf.update_reusing(model, method_data, &at, noise, reuse)?;
                    let ready = e.variance_n2[0].is_finite();
                    direction = e.coulomb_direction;
                    (e.leg_forces_n, e.variance_n2, ready, nan, nan)
                }
                None => unready,
            },
        };
        // How a leg-force error reached this estimate: the adaptation runs its regressors
        // through the same filter (super::adaptation, the estimate's lag).
        let response = match (&self.state, instant) {
            _ if !ready => None,
            (State::Paper(p), _) => Some(Response::FirstOrder {
                gain: p.residual_gain(),
                midpoint: false,
            }),
            (State::Momentum(_), Some(at)) => match self.params.method {
                Method::Momentum { bandwidth_rad_s } => Some(Response::FirstOrder {
                    gain: PerLeg::repeat(1.0 - libm::exp(-bandwidth_rad_s * at.dt_s)),
                    midpoint: true,
                }),
                _ => None,
            },
            (State::Kalman(k), Some(at)) => {
                let (momentum_gain, force_gain) = k.gains();
                Some(Response::Momentum {
                    momentum_gain,
                    force_gain,
                    dt_s: at.dt_s,
                })
            }
            _ => None,
        };
        // The tared load's inertia, which the model does not know, at the method's instant
        // (its twist is in `method_data`) through the same filter.
        let inertia = self.params.tare_inertia && self.tare_weight.holds_weight();
        let load = if ready && inertia {
            self.load_inertia.follow(
                self.tare_weight.lever_platform_m(),
                method_data,
                instant.map_or(dt_s, |at| at.dt_s),
                response.as_ref(),
            )
        } else {
            PerLeg::zeros()
        };
        // The leg rates the estimate belongs to, for the adaptation's friction law.
        let rates = match (&instant, drive_rates) {
            (_, Some(r)) => r,
            (Some(at), None) => at.leg_rates_m_s.unwrap_or_else(PerLeg::zeros),
            (None, None) if self.samples >= 1 && dt_s > 0.0 => {
                (leg_lengths_m - self.positions[0]) / dt_s
            }
            _ => PerLeg::zeros(),
        };
        // The legs' mean rates over the interval the momentum-type observers took (their
        // friction's, `momentum::interval_friction`): now's with the drives' rates, the
        // previous one's from positions.
        let travel = match (&instant, drive_rates) {
            // The paper method's response takes the sample's own regressor.
            _ if matches!(self.state, State::Paper(_)) => None,
            (Some(_), Some(_)) if dt_s > 0.0 => Some((leg_lengths_m - self.positions[0]) / dt_s),
            (Some(at), None) if at.dt_s > 0.0 => {
                Some((self.positions[0] - self.positions[1]) / at.dt_s)
            }
            _ => None,
        };
        self.positions[1] = self.positions[0];
        self.prev_pose = *pose;
        self.prev2_currents = self.prev_currents;
        self.prev_currents = *currents_a;
        self.prev_dt_s = dt_s;
        self.positions[0] = *leg_lengths_m;
        self.samples = self.samples.saturating_add(1);
        self.adaptation.follow_interval(
            &rates,
            travel.as_ref().map(|t| (t, &direction)),
            response.as_ref(),
        );
        // What the adaptation has learnt, through the estimate's filter (zero until the
        // estimate is ready).
        let correction = if ready {
            self.adaptation.filtered_correction()
        } else {
            PerLeg::zeros()
        };
        let raw_legs = leg_forces + load;
        let leg_forces = raw_legs + correction;
        crate::kinematics::update_position_reusing(model, data, pose, reuse);
        // Through the estimate's filter (super::wrench_map): a constant push on a moving
        // platform reads as it is.
        self.map.follow(data, response.as_ref());
        let raw = self.map.wrench(data, &leg_forces);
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
        let taring = ready && self.taring();
        if taring {
            // The mean over the window's second half, once the estimate has risen from zero
            // to a static load the model does not know (super::tare_rise); on a slow filter
            // the window starts later and the tare ends later.
            self.tare_rise.step(response.as_ref());
            let length = self.params.start_tare_s;
            let waited_long = self.tare_elapsed_s + dt_s >= length + RISE_WAIT_LIMIT_S;
            if self.tare_elapsed_s >= 0.5 * length && (self.tare_rise.risen() || waited_long) {
                self.add_to_tare(data);
                self.tare_rise.averaged(dt_s);
            }
            self.tare_elapsed_s += dt_s;
            if !self.taring() && !self.finish_tare() {
                self.offset = raw;
                self.set_tare_legs(TareLegs::zeros());
            }
        }
        // With the tare, the pushes the push test took for a static load (held too long).
        let offset = if taring {
            Wrench::zeros()
        } else {
            self.offset_at(data) + self.freeze.accepted()
        };
        // Until ready: nothing known (zero), or after a resync the last estimate, held.
        let hold = !ready && self.holding;
        let live = ready || hold;
        let wrench = if hold {
            self.held_wrench
        } else if taring || !ready {
            Wrench::zeros()
        } else {
            raw - offset
        };
        let sigma = if hold { self.held_sigma } else { sigma };
        if ready {
            self.holding = false;
            self.seen_ready = true;
            self.held_wrench = wrench;
            self.held_sigma = sigma;
        }
        let tau = self.params.contact_time_constant_s;
        let f = linear(&wrench);
        self.contact_force_n = if self.contact_force_n[0].is_finite() && tau > 0.0 && dt_s > 0.0 {
            self.contact_force_n + (f - self.contact_force_n) * (dt_s / (tau + dt_s))
        } else {
            f
        };
        if !live {
            // Not yet an estimate: the filter starts on the first real one.
            self.contact_force_n = nalgebra::Vector3::repeat(f64::NAN);
        }
        let force = if live {
            self.contact_force_n.norm()
        } else {
            0.0
        };
        let noise = libm::sqrt(sigma[0] * sigma[0] + sigma[1] * sigma[1] + sigma[2] * sigma[2]);
        let noise_m = libm::sqrt(sigma[3] * sigma[3] + sigma[4] * sigma[4] + sigma[5] * sigma[5]);
        let on = raised(
            self.params.contact_on_n,
            self.params.contact_noise_sigmas,
            noise,
        );
        let off = if self.params.contact_on_n > 0.0 {
            on * (self.params.contact_off_n / self.params.contact_on_n)
        } else {
            self.params.contact_off_n
        };
        if force > on {
            self.contact = true;
        } else if force < off {
            self.contact = false;
        }
        // The tare's share of each leg force at this pose: what the adaptation must not learn
        // again.
        let tare_legs = if offset == Wrench::zeros() {
            Ok(PerLeg::zeros())
        } else {
            crate::kinematics::wrench_to_leg_forces(data, &offset)
        };
        if let (true, false, Ok(tare_legs)) = (ready, taring, tare_legs) {
            // Learn only while free: the adapted force below the freeze level.
            let raw_legs = raw_legs - tare_legs;
            // On the wrench low-passed (its own filters, whatever the contact flag's: noise
            // peaks are no contact; a moment is one), against the fixed levels and a push
            // level that follows the residual (`freeze`).
            let p = self.adaptation.params();
            // The fixed levels at least [`FREEZE_NOISE_SIGMAS`] of the estimate's own noise: a
            // noise peak is no contact (offline at 50 Hz the estimate's noise alone crossed a
            // fixed 30 N every few samples and paused the learning). Fewer sigmas than the
            // contact flag's: a freeze on noise only pauses the learning, a push not frozen is
            // learnt. The push test's floor is the contact level (the moment's in the same
            // proportion to its fixed level), raised to one of the estimate's deviations.
            let fixed = [
                raised(p.freeze_force_n, FREEZE_NOISE_SIGMAS, noise),
                raised(p.freeze_moment_n_m, FREEZE_NOISE_SIGMAS, noise_m),
            ];
            let share = if p.freeze_force_n > 0.0 {
                self.params.contact_on_n / p.freeze_force_n
            } else {
                1.0
            };
            let limits = FreezeLimits {
                fixed,
                floor: [
                    raised(self.params.contact_on_n, PUSH_NOISE_SIGMAS, noise),
                    raised(share * p.freeze_moment_n_m, PUSH_NOISE_SIGMAS, noise_m),
                ],
                push_level: p.push_level,
                window_s: p.time_constant_s,
                lookback_s: p.lookback_s,
                lift: p.freeze_lift,
                friction_like: p.lifts() && self.evidence.shows_friction(),
            };
            // The legs' rates the reference commands, at the measured pose (its Jacobian is in
            // `data` now); without a reference, the measured ones.
            let commanded = input.reference_twist_base.map(|t| data.jacobian * t);
            // The residual changes for a reason the push test knows: a leg reverses (the
            // model's Coulomb error flips), or the warm-up learns at its fastest.
            let reversal_m_s = REVERSAL_SMOOTHINGS * self.adaptation.smoothing_m_s();
            let reversing = self
                .reversals
                .update(&commanded.unwrap_or(rates), reversal_m_s)
                || self.adaptation.warming_up();
            let free = self
                .freeze
                .update(&wrench, dt_s, self.samples <= 1, reversing, &limits);
            if !p.lifts() {
                // No lift: no evidence to gather.
            } else if limits.friction_like {
                // Taken by the freeze (a lift): the next needs evidence of its own.
                self.evidence.clear();
            } else if free {
                self.evidence.free(dt_s);
            } else {
                let direction = core::array::from_fn(|i| self.adaptation.filtered_regressor(i)[0]);
                self.evidence.add(
                    &raw_legs,
                    &direction,
                    &commanded.unwrap_or(rates),
                    p.min_speed_m_s,
                    dt_s,
                );
            }
            // With the static split learnt jointly (adaptation::StaticSplit): the residual after
            // the tare without the split's share, and the split's regressor here.
            let split = if self.adaptation.learns_split() {
                crate::kinematics::factor_jacobian(data)
                    .ok()
                    .and_then(|lu| self.adaptation.split_regressor(&lu))
            } else {
                None
            };
            let raw_legs = match &split {
                Some(b) => raw_legs - b * self.adaptation.static_split(),
                None => raw_legs,
            };
            self.adaptation.update_with_split(
                &raw_legs,
                &rates,
                free,
                dt_s,
                split.as_ref(),
                commanded.as_ref(),
            );
            if inertia {
                // What is left without the load's inertia: the fit's residual.
                let left = raw_legs - load + self.adaptation.filtered_correction();
                let p = self.adaptation.params();
                let timing = FitTiming {
                    window_s: p.time_constant_s,
                    lookback_s: p.lookback_s,
                    settle_s: p.settle_s,
                };
                let free = free && !self.adaptation.warming_up();
                let prior = self.tared_mass_kg(0.5 * model.platform_mass_kg);
                self.load_inertia.learn(&left, free, dt_s, &timing, prior);
            }
        }
        Ok(ObserverOutput {
            wrench_base: wrench,
            sigma_base: sigma,
            contact: self.contact && live && !taring,
            valid: ready && !taring && condition <= self.params.condition_limit,
            leg_forces_n: leg_forces,
            currents_filtered_a: filtered,
            currents_model_a: modelled,
            adaptation_runaway: self.adaptation.runaway(),
        })
    }
}
