//! The supervisor: explicit states, defined reactions to untrustworthy measurements and
//! dangerous situations, rate-limited commands, a controlled stop, and a record of events.
//! A protective layer beside, not instead of, a hardwired emergency stop.
//!
//! `SupervisedController::update` wraps [`Controller::update`]: it checks the inputs first,
//! runs the controller only while Running, limits the leg commands' velocity and acceleration
//! always (and their jerk when a limit is set), and reacts (see `docs/safety.md` for the table):
//! - non-finite input, an implausible encoder jump, forward kinematics failing, a controller
//!   error: hold, i.e. the command coasts on the last valid motion (at rest it stays put), as
//!   cyclic-synchronous drives extrapolate over a lost frame; after `max_consecutive_faults`
//!   samples in a row, a controlled stop;
//! - a stale measurement (time since the last sample above `watchdog_periods` periods), a
//!   near-singular pose, an estimated contact force above `contact_force_limit_n` (or a
//!   wrench component above its limit), a stop request: a controlled stop (speed ramps to zero
//!   within `stop_time_s`, then Stopped). The estimate's limits wait for the end of the
//!   adaptation's warm-up, if one is set: during it the machine runs in position mode, free of
//!   contact by the user's declaration, and the estimate is still being learnt;
//! - a drive fault: Fault at once (commands hold the measured positions).
//!
//! Stopped and Fault are left only by an explicit [`SupervisedController::reset`]; the next
//! update starts from the measured positions, so enabling causes no jump.

use super::command_guard::{guard, CommandBounds, Limited};
use super::rate_limit::{braking_speed, RateLimiter, RateLimits};
use super::{Controller, ControllerInputs, ControllerOutputs};
use crate::error::{Error, Result};
use crate::kinematics::{condition_bound, update_position};
use crate::pose::{linear, PerLeg};

/// The supervisor's states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SupervisorState {
    /// Waiting for the first sample after construction or a reset.
    Ready,
    /// The controller runs.
    Running,
    /// A transient fault: the controller's sample is skipped and the command coasts on the
    /// last valid motion.
    Holding,
    /// A controlled stop is under way.
    Stopping,
    /// Stopped; needs a reset.
    Stopped,
    /// A fault; needs a reset.
    Fault,
}

/// Why the supervisor acted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// A NaN or infinite input (or a current beyond [`MAX_PLAUSIBLE_CURRENT_A`]).
    NonFiniteInput,
    /// Leg lengths that jump further than any real motion could (an encoder glitch): their
    /// second difference exceeds `measurement_acceleration_limit_m_s2`.
    ImplausibleMeasurement,
    /// The measurement is older than the watchdog allows (or time went backwards).
    StaleMeasurement,
    /// The controller refused the sample (forward kinematics, a singular Jacobian).
    ControllerError,
    /// Transient faults persisted for `max_consecutive_faults` samples.
    PersistentFault,
    /// The measured pose is near a singularity.
    NearSingular,
    /// The estimated contact force (its magnitude) exceeds the limit.
    ContactForceLimit,
    /// The estimated force along the base x axis exceeds its limit.
    ForceXLimit,
    /// The estimated force along the base y axis exceeds its limit.
    ForceYLimit,
    /// The estimated force along the base z axis exceeds its limit.
    ForceZLimit,
    /// The estimated moment about the base x axis (through the platform origin) exceeds its
    /// limit.
    MomentXLimit,
    /// The estimated moment about the base y axis exceeds its limit.
    MomentYLimit,
    /// The estimated moment about the base z axis exceeds its limit.
    MomentZLimit,
    /// Not enabled: a measured leg is outside the stroke less the margin (the commands could not
    /// start where the leg is). Recorded once while Ready. While running or holding: a leg
    /// measured outside the stroke itself (the commands never are): a controlled stop.
    OutsideStroke,
    /// Not enabled: a measured leg moves faster than the velocity limit (the commands could not
    /// take the motion on). Recorded once while Ready.
    MovingTooFast,
    /// The reference puts a leg outside the stroke less the margin: the command is held on the
    /// bound (state unchanged; the first sample of each such run is recorded).
    ReferenceUnreachable,
    /// The last stage before the drives had to change a command that the stages before it
    /// should have kept inside the bounds (state unchanged; first of each run recorded).
    CommandLimited,
    /// The estimator's online adaptation has a correction at its bound: it is explaining
    /// something friction and offsets cannot (a slow contact, a failing drive).
    AdaptationRunaway,
    /// The rate limiter braked harder than the acceleration limit, up to the emergency
    /// deceleration, to stay inside the leg bounds (a controlled stop follows while running).
    EmergencyBrake,
    /// A drive reported its current at its limit at the sample
    /// ([`SupervisedController::report_current_limit`]; CiA 402's "internal limit active"): its
    /// current no longer tells the force the motion needed. Recorded at the first of a run of
    /// such samples (the state stays as it is, the sample runs: held back like a transient
    /// fault, the command coasted and resumed with a step whose velocity-loop kick took a drive
    /// to its limit again, on a 1.2 t simulator at 50 Hz at every push); `max_consecutive_faults`
    /// in a row stop the platform (`PersistentFault`), counted leakily: a sample without a
    /// limit takes [`LIMIT_LEAK`] off the count, so a drive at its limit in more than a fifth of
    /// the samples stops it in time too (the fifth hostile review: limited on every other
    /// sample, or on four of five, it ran for good). The event's `detail` has the legs, bit `i`
    /// for leg `i + 1`; a run ends when the count is back at zero.
    CurrentLimit,
    /// A drive reported a fault.
    DriveFault,
    /// A control cycle overran its deadline (reported by the real-time loop).
    Overrun,
    /// The adaptation's warm-up ended (`estimator.adaptation.warmup`): compliance and the
    /// estimate's limits act from here (state unchanged).
    WarmupOver,
    /// A stop was requested.
    StopRequest,
    /// The controlled stop completed.
    StopComplete,
    /// The supervisor was reset.
    Reset,
}

/// One recorded event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Sample time, s.
    pub time_s: f64,
    /// The cause.
    pub cause: Cause,
    /// The state entered.
    pub state: SupervisorState,
    /// What the cause reported beyond its name, 0 when nothing: for `DriveFault` through
    /// [`SupervisedController::update_with_drive_fault`], the drive layer's
    /// `cia402::DriveFaultReport::detail` (`kind << 24 | leg << 16 | error code 0x603F`).
    pub detail: u32,
}

/// Supervisor settings; validated when set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorParams {
    /// Leg command limits.
    pub rate: RateLimits,
    /// A sample later than this many periods after the last one is stale.
    pub watchdog_periods: f64,
    /// Transient faults in a row before a controlled stop.
    pub max_consecutive_faults: u32,
    /// Estimated contact force that triggers a controlled stop, N (ISO/TS 15066 quasi-static
    /// value for the hand: 140 N).
    pub contact_force_limit_n: f64,
    /// A controlled stop brings the legs to rest within this time, s.
    pub stop_time_s: f64,
    /// Condition number of the scaled Jacobian above which the pose counts as near-singular,
    /// checked on the upper bound [`crate::kinematics::condition_bound`] of its 2-norm value
    /// (`kappa_2 <= kappa_F <= 6 kappa_2`), which forward kinematics computes at the measured
    /// pose: every pose the exact check with this limit stopped at is still stopped at (never
    /// weaker); near a singularity of the reference platform the stop comes at a 2-norm
    /// condition of limit / 1.54 to limit / 1.35 (`tests/condition.rs`).
    pub condition_limit: f64,
    /// Limits of the estimated wrench's components, `[fx, fy, fz]` N and `[mx, my, mz]` N m,
    /// base frame, moments about the platform origin: each `|W_k|` above its limit triggers a
    /// controlled stop with its own cause (`ForceXLimit` .. `MomentZLimit`).
    pub wrench_component_limits: [f64; 6],
    /// The deceleration the rate limiter may use beyond the acceleration limit when that is the
    /// only way to keep a leg inside its bounds (enabled while moving near a bound, a stop near
    /// the end of the stroke), m/s^2; at least the acceleration limit. Reported as
    /// `EmergencyBrake`.
    pub emergency_deceleration_m_s2: f64,
    /// A measured leg acceleration (second difference of the encoders over the accepted samples)
    /// above this, m/s^2, marks the sample implausible: held back as a transient fault. Set it
    /// above what the drives can do (peak force over reflected inertia) and above encoder
    /// quantization over `T^2`; infinite to switch the check off.
    pub measurement_acceleration_limit_m_s2: f64,
}

impl Default for SupervisorParams {
    fn default() -> Self {
        Self {
            rate: RateLimits::default(),
            watchdog_periods: 3.0,
            max_consecutive_faults: 5,
            contact_force_limit_n: 140.0,
            stop_time_s: 0.2,
            condition_limit: 1e3,
            measurement_acceleration_limit_m_s2: 50.0,
            // Forces: none per axis by default, the magnitude limit bounds every component
            // (set one to be stricter along an axis). Moments: the magnitude's 140 N at 0.7 m
            // (the reference platform's joint radius), about 100 N m about each axis.
            wrench_component_limits: [
                f64::INFINITY,
                f64::INFINITY,
                f64::INFINITY,
                100.0,
                100.0,
                100.0,
            ],
            emergency_deceleration_m_s2: 100.0,
        }
    }
}

impl SupervisorParams {
    /// Refuses out-of-range values, naming the field; `period_s` is the controller's period
    /// (the jerk stage's length and the stop time depend on it).
    pub fn validate(&self, period_s: f64) -> Result<()> {
        self.rate.validate(period_s)?;
        let bad = |field: &'static str, value: f64, rule: &'static str| {
            Err(Error::InvalidParameter { field, value, rule })
        };
        for (field, v) in [
            ("supervisor.contact_force_limit", self.contact_force_limit_n),
            ("supervisor.stop_time", self.stop_time_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "must be finite and > 0");
            }
        }
        if !(self.watchdog_periods.is_finite() && self.watchdog_periods >= 1.0) {
            return bad(
                "supervisor.watchdog_periods",
                self.watchdog_periods,
                "must be finite and >= 1",
            );
        }
        if self.max_consecutive_faults == 0 {
            return bad("supervisor.max_consecutive_faults", 0.0, "must be >= 1");
        }
        let r = &self.rate;
        // The jerk stage's average settles (N - 1) periods after its first stage stops: twice
        // its delay.
        if !(self.stop_time_s >= r.velocity_m_s / r.acceleration_m_s2 + 2.0 * r.delay_s(period_s)) {
            return bad(
                "supervisor.stop_time",
                self.stop_time_s,
                "too short to stop from the velocity limit: must be >= velocity / acceleration + the jerk stage's length",
            );
        }
        if !(self.measurement_acceleration_limit_m_s2 > 0.0) {
            return bad(
                "supervisor.measurement_acceleration_limit",
                self.measurement_acceleration_limit_m_s2,
                "must be > 0 (inf: no check)",
            );
        }
        const AXES: [&str; 6] = [
            "supervisor.wrench_limit (fx)",
            "supervisor.wrench_limit (fy)",
            "supervisor.wrench_limit (fz)",
            "supervisor.wrench_limit (mx)",
            "supervisor.wrench_limit (my)",
            "supervisor.wrench_limit (mz)",
        ];
        for (k, &v) in self.wrench_component_limits.iter().enumerate() {
            if !(v > 0.0) {
                return bad(AXES[k], v, "must be > 0 (inf: no limit)");
            }
        }
        if !(self.emergency_deceleration_m_s2.is_finite()
            && self.emergency_deceleration_m_s2 >= r.acceleration_m_s2)
        {
            return bad(
                "supervisor.emergency_deceleration",
                self.emergency_deceleration_m_s2,
                "must be finite and >= the acceleration limit",
            );
        }
        if !(self.condition_limit > 1.0) {
            return bad(
                "supervisor.condition_limit",
                self.condition_limit,
                "must be > 1",
            );
        }
        Ok(())
    }
}

/// What the supervised controller sends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisedOutputs {
    /// Whether the commands are valid to send. False only before the first valid measurement
    /// (Ready, never enabled): there is no position to command yet, the commands are NaN, and
    /// the drives must stay as they are (disabled, or holding on their own).
    pub commanding: bool,
    /// Leg position commands, m (rate limited; NaN when not `commanding`).
    pub leg_position_cmd_m: PerLeg,
    /// Leg velocity commands, m/s.
    pub leg_velocity_cmd_m_s: PerLeg,
    /// Leg acceleration commands (feedforward for the drives' interpolation), m/s^2: the
    /// controller's where the limits passed its command unchanged, else zero.
    pub leg_acceleration_cmd_m_s2: PerLeg,
    /// What the limits changed this sample (the rate limiter, the last stage, emergency
    /// braking).
    pub limited: Limited,
    /// The state after this sample.
    pub state: SupervisorState,
    /// The controller's outputs, when it ran this sample.
    pub controller: Option<ControllerOutputs>,
    /// The estimated wrench (N, N m; base frame, about the platform origin) that made the
    /// supervisor stop at this sample, when an estimate limit did (`contact_force_limit`, a
    /// force or moment limit): what tripped it, which `controller` (None then) cannot show.
    pub stop_wrench: Option<crate::pose::Wrench>,
}

/// What a sample without a drive at its current limit takes off the count of such samples
/// ([`Cause::CurrentLimit`]): a quarter, so that a drive at its limit in more than a fifth of
/// the samples reaches `max_consecutive_faults` (with the default 5: five in a row at the
/// 5th sample, four of five at the 7th, every other at the 13th, every fourth at the 65th),
/// and a limit every fifth sample or rarer never does.
pub const LIMIT_LEAK: f64 = 0.25;

const EVENTS: usize = 64;

/// The largest motor current taken as a measurement, A: beyond it (no servo drive carries a
/// megaampere) a current is a corrupted word, handled as a non-finite input.
pub const MAX_PLAUSIBLE_CURRENT_A: f64 = 1e6;

/// A controller inside its supervisor.
#[derive(Debug, Clone)]
pub struct SupervisedController {
    controller: Controller,
    params: SupervisorParams,
    state: SupervisorState,
    limiter: RateLimiter,
    last_time_s: f64,
    faults_in_a_row: u32,
    /// Samples with a drive at its current limit, leaky: +1 for such a sample, -[`LIMIT_LEAK`]
    /// for one without (never below 0).
    limited_count: f64,
    stop_deceleration: f64,
    events: [Option<Event>; EVENTS],
    event_count: usize,
    overrun_pending: bool,
    overruns_in_a_row: u32,
    overrun_count: u64,
    /// Whether the limiter holds a real position (the machine was enabled once, or a drive
    /// fault set it to the measured legs).
    commanding: bool,
    /// The last two accepted leg-length samples (newest first) and their times, for the
    /// plausibility check.
    accepted_m: [PerLeg; 2],
    accepted_t: [f64; 2],
    accepted_count: u8,
    /// The cause of the refusal to enable recorded while Ready, if any (recorded once).
    refused: Option<Cause>,
    /// The last leg velocity command sent, m/s (at enable: the measured leg rates): the
    /// controller's velocity feedforward passes only if it continues it within the
    /// acceleration limit.
    last_velocity_cmd_m_s: PerLeg,
    /// Whether the last sample was limited by the last stage / held an unreachable reference /
    /// braked in an emergency (events mark the first of each run).
    guard_acting: bool,
    unreachable: bool,
    emergency: bool,
    counts: LimitCounts,
    /// Updates since the last sample whose time was accepted (they sent commands too, even
    /// with a bad time stamp).
    calls_since_time: u32,
    /// Whether the last controller output was in the adaptation's warm-up.
    warming_up: bool,
    /// The legs reported current-limited for the next sample (bit `i` for leg `i + 1`).
    current_limited_legs: u8,
}

/// How many samples each limit acted on since construction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LimitCounts {
    /// Samples whose command the rate limiter changed (velocity, acceleration or jerk).
    pub rate: u64,
    /// Samples with a position command put on a bound by the last stage.
    pub position: u64,
    /// Samples with a velocity command clamped by the last stage.
    pub velocity: u64,
    /// Samples with an acceleration command clamped by the last stage.
    pub acceleration: u64,
    /// Samples braked beyond the acceleration limit to stay inside the bounds.
    pub emergency_brake: u64,
    /// Samples whose reference put a leg outside the bounds (held on the bound).
    pub reference_unreachable: u64,
}

impl SupervisedController {
    /// Wraps a controller; refuses invalid params.
    pub fn new(controller: Controller, params: SupervisorParams) -> Result<Self> {
        let period = controller.params().period_s;
        params.validate(period)?;
        Ok(Self {
            controller,
            params,
            state: SupervisorState::Ready,
            limiter: RateLimiter::new(params.rate, period)?,
            last_time_s: f64::NAN,
            faults_in_a_row: 0,
            limited_count: 0.0,
            stop_deceleration: 0.0,
            events: [None; EVENTS],
            event_count: 0,
            overrun_pending: false,
            overruns_in_a_row: 0,
            overrun_count: 0,
            commanding: false,
            accepted_m: [PerLeg::zeros(); 2],
            accepted_t: [f64::NAN; 2],
            accepted_count: 0,
            refused: None,
            last_velocity_cmd_m_s: PerLeg::zeros(),
            guard_acting: false,
            unreachable: false,
            emergency: false,
            counts: LimitCounts::default(),
            calls_since_time: 0,
            warming_up: false,
            current_limited_legs: 0,
        }
        .with_bounds())
    }

    /// The limiter's leg bounds set from the controller's (the stroke less the margin).
    fn with_bounds(mut self) -> Self {
        let (lo, hi) = self.leg_bounds();
        self.limiter
            .set_bounds(lo, hi, self.params.emergency_deceleration_m_s2);
        self
    }

    /// The bounds every command sent is kept inside (the last stage, [`guard`]).
    pub fn command_bounds(&self) -> CommandBounds {
        let (lo, hi) = self.leg_bounds();
        CommandBounds {
            min_length_m: lo,
            max_length_m: hi,
            velocity_m_s: self.params.rate.velocity_m_s,
            acceleration_m_s2: self.params.rate.acceleration_m_s2,
        }
    }

    /// How many samples each limit acted on since construction.
    pub fn limit_counts(&self) -> &LimitCounts {
        &self.counts
    }

    /// The current state.
    pub fn state(&self) -> SupervisorState {
        self.state
    }

    /// The wrapped controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Swaps the controller's params between samples (refused, old ones kept, if invalid).
    pub fn set_controller_params(&mut self, params: super::ControllerParams) -> Result<()> {
        self.controller.set_params(params)?;
        let (lo, hi) = self.leg_bounds();
        self.limiter
            .set_bounds(lo, hi, self.params.emergency_deceleration_m_s2);
        Ok(())
    }

    /// The recorded events, oldest first (the last 64).
    pub fn events(&self) -> impl Iterator<Item = &Event> {
        let n = self.event_count.min(EVENTS);
        let start = self.event_count - n;
        (start..self.event_count).filter_map(move |k| self.events[k % EVENTS].as_ref())
    }

    /// Overruns reported in all.
    pub fn overrun_count(&self) -> u64 {
        self.overrun_count
    }

    /// Events recorded in all (also those no longer kept).
    pub fn event_count(&self) -> usize {
        self.event_count
    }

    fn record(&mut self, time_s: f64, cause: Cause, state: SupervisorState) {
        self.events[self.event_count % EVENTS] = Some(Event {
            time_s,
            cause,
            state,
            detail: 0,
        });
        self.event_count += 1;
        self.state = state;
    }

    /// Sets the detail of the event just recorded.
    fn detail_last(&mut self, detail: u32) {
        if let Some(Some(e)) = self.events.get_mut((self.event_count - 1) % EVENTS) {
            e.detail = detail;
        }
    }

    /// Records an event that leaves the state as it is.
    fn note(&mut self, time_s: f64, cause: Cause) {
        let state = self.state;
        self.record(time_s, cause, state);
    }

    fn begin_stop(&mut self, time_s: f64, cause: Cause) {
        if matches!(
            self.state,
            SupervisorState::Stopping | SupervisorState::Stopped | SupervisorState::Fault
        ) {
            return;
        }
        // The first stage ramps down in what the stop time leaves after the jerk stage's
        // length: its average is at rest `N - 1` periods after the first stage (before, with
        // half of that, a stop at 1000 m/s^3 and 1 kHz took 20 ms longer than the stop time).
        let period = self.controller.params().period_s;
        let ramp = (self.params.stop_time_s - 2.0 * self.params.rate.delay_s(period)).max(period);
        self.stop_deceleration = (self.limiter.stage_speed() / ramp).max(1e-9);
        self.record(time_s, cause, SupervisorState::Stopping);
    }

    /// Explicit reset after a stop or a fault: back to Ready; the next sample starts from the
    /// measured positions. Refused while the machine is commanded (Running, Holding, Stopping):
    /// a moving machine re-enabled where it is measured would see its command jump; stop it
    /// first ([`SupervisedController::request_stop`]).
    pub fn reset(&mut self, time_s: f64) -> Result<()> {
        if matches!(
            self.state,
            SupervisorState::Running | SupervisorState::Holding | SupervisorState::Stopping
        ) {
            return Err(Error::InvalidInput {
                what: "reset",
                rule: "only from Stopped, Fault or Ready: request a stop first",
            });
        }
        self.faults_in_a_row = 0;
        self.limited_count = 0.0;
        self.last_time_s = f64::NAN;
        self.refused = None;
        self.record(time_s, Cause::Reset, SupervisorState::Ready);
        Ok(())
    }

    /// Reports that the last control cycle overran its deadline (the real-time loop calls this
    /// before the next `update`). Counted ([`SupervisedController::overrun_count`]); the first
    /// of a run of overruns while Running or Holding is recorded as an event (so that a machine
    /// overrunning often does not push the causes of stops out of the record);
    /// `max_consecutive_faults` overruns in a row stop the platform.
    pub fn report_overrun(&mut self, time_s: f64) {
        self.overrun_pending = true;
        self.overruns_in_a_row += 1;
        self.overrun_count += 1;
        let running = matches!(
            self.state,
            SupervisorState::Running | SupervisorState::Holding
        );
        if self.overruns_in_a_row == 1 && running {
            let state = self.state;
            self.events[self.event_count % EVENTS] = Some(Event {
                time_s,
                cause: Cause::Overrun,
                state,
                detail: 0,
            });
            self.event_count += 1;
        }
        if self.overruns_in_a_row >= self.params.max_consecutive_faults {
            self.begin_stop(time_s, Cause::PersistentFault);
        }
    }

    /// Reports that the drives of `legs` (bit `i` for leg `i + 1`) were at their current limit
    /// during the period the next sample's currents cover (a drive's "internal limit active",
    /// CiA 402 statusword bit 11; the simulated drives report it). The loop calls this before
    /// the next `update`; it applies to that sample only. A saturated drive's current is the
    /// limit, not the force its motion needed: at 50 Hz on the reference platform at psi =
    /// 1.2 rad the estimate read 99 N m about z from it and the platform stopped on the moment
    /// limit, with the cause misnamed. Now the first of a run of such samples is recorded
    /// (cause `CurrentLimit`), the samples run, and `max_consecutive_faults` of them in a row
    /// stop the platform (`PersistentFault`); counted leakily ([`LIMIT_LEAK`]), so that a drive
    /// chattering at its limit stops it too.
    pub fn report_current_limit(&mut self, legs: u8) {
        self.current_limited_legs |= legs & 0x3f;
    }

    /// Requests a controlled stop (from the operator or a higher layer).
    pub fn request_stop(&mut self, time_s: f64) {
        self.begin_stop(time_s, Cause::StopRequest);
    }

    /// One sample. `drive_fault` is the drives' fault flag. Never panics, never allocates.
    pub fn update(&mut self, inputs: &ControllerInputs, drive_fault: bool) -> SupervisedOutputs {
        self.update_with_drive_fault(inputs, drive_fault.then_some(0))
    }

    /// One sample, as [`SupervisedController::update`], with the drive fault's detail (a
    /// nonzero number the event records: the drive layer's `DriveFaultReport::detail`, leg and
    /// error code) instead of a flag; `None`: no drive fault.
    pub fn update_with_drive_fault(
        &mut self,
        inputs: &ControllerInputs,
        drive_fault: Option<u32>,
    ) -> SupervisedOutputs {
        let time_before = self.last_time_s;
        let out = self.update_inner(inputs, drive_fault);
        self.calls_since_time = if self.last_time_s != time_before && self.last_time_s.is_finite() {
            0
        } else {
            self.calls_since_time.saturating_add(1)
        };
        out
    }

    fn update_inner(
        &mut self,
        inputs: &ControllerInputs,
        drive_fault: Option<u32>,
    ) -> SupervisedOutputs {
        let t = inputs.time_s;
        let period = self.controller.params().period_s;
        // Over the arrays, without a branch per entry (nalgebra's iterators cost some 10
        // instructions an entry).
        let all_finite = |v: &[f64]| v.iter().fold(true, |ok, x| ok & x.is_finite());
        // A current beyond any drive's (a corrupted word) is no measurement either: taken as a
        // non-finite one. (1e308 A overflowed inside the estimator: every other sample then
        // ran with a zero estimate.)
        let currents_ok = inputs
            .motor_currents_a
            .iter()
            .fold(true, |ok, i| ok & (i.abs() <= MAX_PLAUSIBLE_CURRENT_A));
        let finite = t.is_finite()
            & all_finite(inputs.leg_lengths_m.as_slice())
            & currents_ok
            & all_finite(inputs.leg_rates_m_s.as_slice())
            & all_finite(inputs.pose_ref.position_base.as_slice())
            & all_finite(inputs.pose_ref.rotation.matrix().as_slice())
            & all_finite(inputs.twist_ref.as_slice())
            & all_finite(inputs.twist_rate_ref.as_slice());
        if let (Some(detail), true) = (drive_fault, self.state != SupervisorState::Fault) {
            self.record(
                if t.is_finite() { t } else { self.last_time_s },
                Cause::DriveFault,
                SupervisorState::Fault,
            );
            self.detail_last(detail);
            if finite {
                self.limiter.reset_at(&inputs.leg_lengths_m);
                self.commanding = true;
            }
        }
        let mut ran = None;
        let mut stop_wrench = None;
        // Enable only on legs inside their stroke: anything else is not a measurement to start
        // from (forward kinematics would refuse it too); stay Ready.
        // Enable only on legs inside the stroke less the margin (where every command must stay)
        // and moving no faster than the velocity limit (a motion the commands can take on):
        // anything else stays Ready, with the reason recorded once.
        let (lo, hi) = self.leg_bounds();
        let startable = if self.state != SupervisorState::Ready {
            false
        } else if !finite {
            // A measurement to start from is finite throughout: say so once, as for the
            // other refusals (a drive reporting NaN current kept the machine Ready silently).
            if t.is_finite() {
                self.refuse(t, Cause::NonFiniteInput);
            }
            false
        } else if !inputs
            .leg_lengths_m
            .as_slice()
            .iter()
            .all(|&l| l >= lo && l <= hi)
        {
            self.refuse(t, Cause::OutsideStroke);
            false
        } else if !self.can_take_on(&inputs.leg_lengths_m, &inputs.leg_rates_m_s) {
            self.refuse(t, Cause::MovingTooFast);
            false
        } else {
            true
        };
        if startable {
            // Enable: start from where the legs are and how they move, then run at once.
            self.limiter
                .reset_moving(&inputs.leg_lengths_m, &inputs.leg_rates_m_s);
            self.last_velocity_cmd_m_s = inputs.leg_rates_m_s;
            self.commanding = true;
            let home = self.controller.model().home;
            self.controller.reset(&home);
            self.last_time_s = f64::NAN;
            self.accepted_count = 0;
            self.refused = None;
            self.record(t, Cause::Reset, SupervisorState::Running);
        }
        // Cycles that sent nothing (an overrun, samples that did not arrive): the drives
        // extrapolated the last command meanwhile, as cyclic-synchronous drives do over a lost
        // frame; so does the limiter, one period for each missed one (at most the watchdog's
        // worth), so that the next command continues where the drives are instead of jumping
        // back.
        if matches!(
            self.state,
            SupervisorState::Running | SupervisorState::Holding | SupervisorState::Stopping
        ) && self.commanding
            && t.is_finite()
            && self.last_time_s.is_finite()
        {
            let gap = (t - self.last_time_s) / period;
            let missed = libm::round(gap) - 1.0 - self.calls_since_time as f64;
            if missed >= 1.0 && gap <= self.params.watchdog_periods + 1.0 + 1e-6 {
                for _ in 0..missed as u32 {
                    if self.state == SupervisorState::Stopping {
                        self.limiter.stop_step(self.stop_deceleration);
                    } else {
                        self.limiter.coast_step();
                    }
                }
                // Accounted for: a sample whose time is not accepted (stale: the stop begins)
                // must not make the next one count them again.
                self.calls_since_time += missed as u32;
            } else if missed >= 1.0
                // (The legs are what it needs: a NaN current does not stop it.)
                && inputs.leg_rates_m_s.iter().all(|v| v.is_finite())
                && inputs.leg_lengths_m.iter().all(|&l| {
                    l >= self.controller.model().min_length_m
                        && l <= self.controller.model().max_length_m
                })
                && (inputs.leg_lengths_m - self.limiter.position()).amax()
                    <= self.params.rate.velocity_m_s * (t - self.last_time_s)
            {
                // Longer than the watchdog: the drives have stopped extrapolating (their own
                // communication watchdog); start again from where they are measured, if that is
                // a measurement to start from and one the drives could have reached meanwhile
                // (else the command stays where it was).
                // The next command one period on from where they are, along their motion.
                // (A leg held on its bound may be measured a hair past it: the command stays
                // inside.)
                let ahead =
                    (inputs.leg_lengths_m + inputs.leg_rates_m_s * period).map(|l| l.clamp(lo, hi));
                self.limiter.reset_moving(&ahead, &inputs.leg_rates_m_s);
                self.last_velocity_cmd_m_s = inputs.leg_rates_m_s;
                self.calls_since_time += missed as u32;
            } else if missed >= 1.0 {
                // Not a measurement to start from: the command goes on from where it was, and
                // these cycles are not counted again by the next sample.
                self.calls_since_time += missed as u32;
            }
            if self.state == SupervisorState::Stopping && t > self.last_time_s {
                self.last_time_s = t;
            }
        }
        match self.state {
            SupervisorState::Running | SupervisorState::Holding => {
                // The watchdog is about samples arriving (a finite, increasing time), whatever
                // their contents; bad contents are transient faults, counted below.
                let arrived = t.is_finite();
                let stale = arrived
                    && self.last_time_s.is_finite()
                    && !(t - self.last_time_s <= self.params.watchdog_periods * period
                        && t > self.last_time_s);

                if arrived && !stale {
                    self.last_time_s = t;
                }
                if stale {
                    self.begin_stop(t, Cause::StaleMeasurement);
                } else if !finite {
                    self.transient(t, Cause::NonFiniteInput);
                } else if !self.inside_stroke(&inputs.leg_lengths_m) {
                    // Every command is inside the stroke less the margin: a leg measured
                    // beyond the stroke itself does not follow (or its encoder is wrong).
                    self.begin_stop(t, Cause::OutsideStroke);
                } else if !self.plausible(t, &inputs.leg_lengths_m) {
                    self.transient(t, Cause::ImplausibleMeasurement);
                } else if self.current_limited_legs != 0
                    && self.limited_count + 1.0 >= self.params.max_consecutive_faults as f64
                {
                    self.begin_stop(t, Cause::PersistentFault);
                } else {
                    if self.current_limited_legs != 0 {
                        // Recorded and counted, but the sample runs: held back, the command
                        // coasted and resumed with a step, whose velocity-loop kick took a
                        // drive to its limit again (a 1.2 t simulator at 50 Hz, every push).
                        if self.limited_count == 0.0 {
                            self.note(t, Cause::CurrentLimit);
                            self.detail_last(self.current_limited_legs as u32);
                        }
                        self.limited_count += 1.0;
                    } else {
                        self.limited_count = (self.limited_count - LIMIT_LEAK).max(0.0);
                    }
                    match self.controller.update(inputs) {
                        Ok(out) => {
                            // Forward kinematics computed it at the measured pose already.
                            let condition = if out.condition_measured.is_nan() {
                                let model = self.controller.model();
                                let mut data = model.data();
                                update_position(model, &mut data, &out.pose_measured);
                                condition_bound(model, &data)
                            } else {
                                out.condition_measured
                            };
                            let near_singular = !(condition <= self.params.condition_limit);
                            if self.warming_up && !out.warming_up {
                                self.note(t, Cause::WarmupOver);
                            }
                            self.warming_up = out.warming_up;
                            if near_singular {
                                self.begin_stop(t, Cause::NearSingular);
                            } else if !out.warming_up
                                && linear(&out.wrench_est).norm()
                                    > self.params.contact_force_limit_n
                            {
                                self.begin_stop(t, Cause::ContactForceLimit);
                                stop_wrench = Some(out.wrench_est);
                            } else if let Some(cause) = self
                                .wrench_over_limit(&out.wrench_est)
                                .filter(|_| !out.warming_up)
                            {
                                self.begin_stop(t, cause);
                                stop_wrench = Some(out.wrench_est);
                            } else if out.adaptation_runaway {
                                self.begin_stop(t, Cause::AdaptationRunaway);
                            } else {
                                if self.state == SupervisorState::Holding {
                                    self.record(t, Cause::Reset, SupervisorState::Running);
                                }
                                self.faults_in_a_row = 0;
                                self.accept(t, &inputs.leg_lengths_m);
                                ran = Some(out);
                            }
                        }
                        Err(_) => self.transient(t, Cause::ControllerError),
                    }
                }
            }
            _ => {}
        }
        // The acceleration feedforward goes with the controller's command only where the limits
        // did not act; everywhere else it is zero.
        let mut acc = PerLeg::zeros();
        let mut limited = Limited::default();
        let (pos, vel) = match (self.state, ran) {
            (SupervisorState::Running, Some(out)) => {
                let (p, _) = self.limiter.step_ahead(
                    &out.leg_position_cmd_m,
                    &out.leg_velocity_cmd_m_s,
                    &out.leg_acceleration_cmd_m_s2,
                );
                // Where the limits did not act, pass the controller's own feedforward (the
                // limiter's rate is the last interval's, not the next one's), if it is within
                // the limits itself (a reference that steps has an impossible rate at the step)
                // and continues the last velocity sent within the acceleration limit (enabled
                // on legs at rest under a moving reference, the reference's velocity would be
                // a step the drives' velocity loops take at once: 7 A on an outside plant).
                let (vmax, amax) = (
                    self.params.rate.velocity_m_s,
                    self.params.rate.acceleration_m_s2,
                );
                let passed = (p - out.leg_position_cmd_m).amax() < 1e-9;
                let feedforward_ok = out.leg_velocity_cmd_m_s.amax() <= vmax
                    && out.leg_acceleration_cmd_m_s2.amax() <= amax
                    && (out.leg_velocity_cmd_m_s - self.last_velocity_cmd_m_s).amax()
                        <= amax * period * (1.0 + 1e-9);
                // Counted where the limits acted, not the jerk stage's average (which changes
                // every command by micrometres).
                limited.rate = self.limiter.acted() || !feedforward_ok;
                if passed && feedforward_ok {
                    acc = out.leg_acceleration_cmd_m_s2;
                    (p, out.leg_velocity_cmd_m_s)
                } else if self.limiter.taps() > 1 {
                    // With the jerk stage the command is its average, never the controller's
                    // own: the feedforward that goes with the average (its rate alone is half
                    // a period late and steps by `a T` at every sample; measured at 50 Hz and
                    // 1000 m/s^3, the momentum method's free z went from 0.0 to 5.6 mm and its
                    // push z from +5.2 to +17.7 % without it).
                    let (v, a) = self.limiter.feedforward();
                    acc = a;
                    (p, v)
                } else {
                    // Without it the limiter acts on transients only; there the drives' answer
                    // to its rate alone was measured the gentler for the estimators (a ramp's
                    // corner at 1 kHz: 20 / 24 N against 32 / 29 N, paper / momentum).
                    (p, *self.limiter.velocity())
                }
            }
            (SupervisorState::Holding, _) => {
                // Coast on the last motion (at rest: stay), never past the leg bounds.
                self.limiter.coast_step();
                let (lo, hi) = self.leg_bounds();
                self.limiter.clamp(lo, hi)
            }
            (SupervisorState::Stopping, _) => {
                let (p, rate) = self.limiter.stop_step(self.stop_deceleration);
                let (v, a) = if self.limiter.taps() > 1 {
                    self.limiter.feedforward()
                } else {
                    (rate, PerLeg::zeros())
                };
                acc = a;
                if self.limiter.at_rest() {
                    self.record(t, Cause::StopComplete, SupervisorState::Stopped);
                    acc = PerLeg::zeros();
                    (p, PerLeg::zeros())
                } else {
                    (p, v)
                }
            }
            _ => (*self.limiter.position(), PerLeg::zeros()),
        };
        if !matches!(
            self.state,
            SupervisorState::Running | SupervisorState::Stopping | SupervisorState::Holding
        ) {
            // Stopped, Fault, Ready: the position command stays, the rate is zero.
            self.limiter.reset_at(&pos);
        }
        if !self.overrun_pending {
            self.overruns_in_a_row = 0;
        }
        self.overrun_pending = false;
        self.current_limited_legs = 0;
        if !self.commanding {
            // Never enabled: nothing is known of where the legs are. NaN rather than a number
            // a careless caller could send (the limiter's zeros would be 0 m legs).
            return SupervisedOutputs {
                commanding: false,
                leg_position_cmd_m: PerLeg::repeat(f64::NAN),
                leg_velocity_cmd_m_s: PerLeg::repeat(f64::NAN),
                leg_acceleration_cmd_m_s2: PerLeg::repeat(f64::NAN),
                limited,
                state: self.state,
                controller: None,
                stop_wrench,
            };
        }
        let (pos, vel, acc) = self.finish(t, pos, vel, acc, &mut limited, ran.as_ref());
        self.last_velocity_cmd_m_s = vel;
        SupervisedOutputs {
            commanding: true,
            leg_position_cmd_m: pos,
            leg_velocity_cmd_m_s: vel,
            leg_acceleration_cmd_m_s2: acc,
            limited,
            state: self.state,
            controller: ran,
            stop_wrench,
        }
    }

    /// The last stage before the drives, in every state: the commands through [`guard`], the
    /// limiter's state kept on what was sent, and the limits' counters and events.
    fn finish(
        &mut self,
        t: f64,
        pos: PerLeg,
        vel: PerLeg,
        acc: PerLeg,
        limited: &mut Limited,
        ran: Option<&ControllerOutputs>,
    ) -> (PerLeg, PerLeg, PerLeg) {
        let bounds = self.command_bounds();
        let last = *self.limiter.position();
        let (p, v, a, g) = guard(&bounds, &last, &pos, &vel, &acc);
        if g.position {
            // Keep the limiter's state on what is sent, at rest on the bound.
            self.limiter.clamp(bounds.min_length_m, bounds.max_length_m);
        }
        limited.position = g.position;
        limited.velocity = g.velocity;
        limited.acceleration = g.acceleration;
        limited.emergency_brake = self.limiter.emergency_braked();
        let time = if t.is_finite() { t } else { self.last_time_s };
        let acting = g.guarded();
        if acting && !self.guard_acting {
            self.note(time, Cause::CommandLimited);
        }
        self.guard_acting = acting;
        let unreachable = ran.is_some_and(|o| o.reference_clamped);
        if unreachable && !self.unreachable {
            self.note(time, Cause::ReferenceUnreachable);
        }
        self.unreachable = unreachable;
        if limited.emergency_brake && !self.emergency {
            if matches!(
                self.state,
                SupervisorState::Running | SupervisorState::Holding
            ) {
                self.begin_stop(time, Cause::EmergencyBrake);
            } else {
                self.note(time, Cause::EmergencyBrake);
            }
        }
        self.emergency = limited.emergency_brake;
        let c = &mut self.counts;
        c.rate += limited.rate as u64;
        c.position += limited.position as u64;
        c.velocity += limited.velocity as u64;
        c.acceleration += limited.acceleration as u64;
        c.emergency_brake += limited.emergency_brake as u64;
        c.reference_unreachable += unreachable as u64;
        (p, v, a)
    }

    /// Whether legs at `lengths_m` moving at `rates_m_s` are a motion the commands can take on:
    /// no faster than the velocity limit, and able to stop before the bounds at the
    /// acceleration limit, after the jerk stage's delay (the distance covered meanwhile is not
    /// available for braking).
    fn can_take_on(&self, lengths_m: &PerLeg, rates_m_s: &PerLeg) -> bool {
        let (lo, hi) = self.leg_bounds();
        let (a, t) = (
            self.params.rate.acceleration_m_s2,
            self.controller.params().period_s,
        );
        let delay = self.params.rate.delay_s(t);
        rates_m_s.amax() <= self.params.rate.velocity_m_s
            && (0..6).all(|i| {
                let (l, v) = (lengths_m[i], rates_m_s[i]);
                let ahead = v.abs() * (delay + t);
                v <= braking_speed(hi - l - ahead, a, t)
                    && -v <= braking_speed(l - lo - ahead, a, t)
            })
    }

    /// Records why the machine is not enabled, once while Ready.
    fn refuse(&mut self, t: f64, cause: Cause) {
        if self.refused != Some(cause) {
            self.refused = Some(cause);
            self.note(t, cause);
        }
    }

    /// The first component of `wrench` (N, N m) beyond its limit, as the cause to stop with.
    fn wrench_over_limit(&self, wrench: &crate::pose::Wrench) -> Option<Cause> {
        const CAUSES: [Cause; 6] = [
            Cause::ForceXLimit,
            Cause::ForceYLimit,
            Cause::ForceZLimit,
            Cause::MomentXLimit,
            Cause::MomentYLimit,
            Cause::MomentZLimit,
        ];
        (0..6)
            .find(|&k| !(wrench[k].abs() <= self.params.wrench_component_limits[k]))
            .map(|k| CAUSES[k])
    }

    /// The controller's leg bounds: the stroke less the margin, m.
    fn leg_bounds(&self) -> (f64, f64) {
        let model = self.controller.model();
        let margin = self.controller.params().leg_margin_m;
        (model.min_length_m + margin, model.max_length_m - margin)
    }

    /// Whether every measured leg is inside the stroke itself (`[min_length, max_length]`, m).
    fn inside_stroke(&self, lengths_m: &PerLeg) -> bool {
        let model = self.controller.model();
        let (lo, hi) = (model.min_length_m, model.max_length_m);
        lengths_m
            .iter()
            .fold(true, |ok, &l| ok & (l >= lo) & (l <= hi))
    }

    /// Whether `lengths_m` at `t` continue the last two accepted samples within the
    /// acceleration limit: `|l - l_pred| <= a_max dt (dt + dt_prev) / 2`, with `l_pred` the
    /// linear extrapolation (the second difference for non-uniform steps).
    fn plausible(&self, t: f64, lengths_m: &PerLeg) -> bool {
        let a_max = self.params.measurement_acceleration_limit_m_s2;
        if self.accepted_count < 2 || !a_max.is_finite() {
            return true;
        }
        let [l1, l2] = &self.accepted_m;
        let (dt, dt_prev) = (
            t - self.accepted_t[0],
            self.accepted_t[0] - self.accepted_t[1],
        );
        if !(dt > 0.0 && dt_prev > 0.0) {
            return true;
        }
        let predicted = l1 + (l1 - l2) * (dt / dt_prev);
        (lengths_m - predicted).amax() <= a_max * dt * (dt + dt_prev) * 0.5
    }

    fn accept(&mut self, t: f64, lengths_m: &PerLeg) {
        self.accepted_m[1] = self.accepted_m[0];
        self.accepted_t[1] = self.accepted_t[0];
        self.accepted_m[0] = *lengths_m;
        self.accepted_t[0] = t;
        self.accepted_count = self.accepted_count.saturating_add(1).min(2);
    }

    fn transient(&mut self, t: f64, cause: Cause) {
        self.faults_in_a_row += 1;
        if self.faults_in_a_row >= self.params.max_consecutive_faults {
            self.begin_stop(t, Cause::PersistentFault);
        } else if self.state != SupervisorState::Holding {
            self.record(t, cause, SupervisorState::Holding);
        }
    }
}
