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
//!   near-singular pose, an estimated contact force above `contact_force_limit_n`, a stop
//!   request: a controlled stop (speed ramps to zero within `stop_time_s`, then Stopped);
//! - a drive fault: Fault at once (commands hold the measured positions).
//!
//! Stopped and Fault are left only by an explicit [`SupervisedController::reset`]; the next
//! update starts from the measured positions, so enabling causes no jump.

use super::rate_limit::{RateLimiter, RateLimits};
use super::{Controller, ControllerInputs, ControllerOutputs};
use crate::error::{Error, Result};
use crate::kinematics::{condition_number, update_position};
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
    /// A NaN or infinite input.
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
    /// The estimated contact force exceeds the limit.
    ContactForceLimit,
    /// A drive reported a fault.
    DriveFault,
    /// A control cycle overran its deadline (reported by the real-time loop).
    Overrun,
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
    /// Condition number of the scaled Jacobian above which the pose counts as near-singular.
    pub condition_limit: f64,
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
        if !(self.stop_time_s >= r.velocity_m_s / r.acceleration_m_s2 + r.delay_s(period_s)) {
            return bad(
                "supervisor.stop_time",
                self.stop_time_s,
                "too short to stop from the velocity limit: must be >= velocity / acceleration + jerk-stage delay",
            );
        }
        if !(self.measurement_acceleration_limit_m_s2 > 0.0) {
            return bad(
                "supervisor.measurement_acceleration_limit",
                self.measurement_acceleration_limit_m_s2,
                "must be > 0 (inf: no check)",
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
    /// The state after this sample.
    pub state: SupervisorState,
    /// The controller's outputs, when it ran this sample.
    pub controller: Option<ControllerOutputs>,
}

const EVENTS: usize = 64;

/// A controller inside its supervisor.
#[derive(Debug, Clone)]
pub struct SupervisedController {
    controller: Controller,
    params: SupervisorParams,
    state: SupervisorState,
    limiter: RateLimiter,
    last_time_s: f64,
    faults_in_a_row: u32,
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
        })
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
        self.controller.set_params(params)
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
        });
        self.event_count += 1;
        self.state = state;
    }

    fn begin_stop(&mut self, time_s: f64, cause: Cause) {
        if matches!(
            self.state,
            SupervisorState::Stopping | SupervisorState::Stopped | SupervisorState::Fault
        ) {
            return;
        }
        // The first stage ramps down in what the stop time leaves after the jerk stage's delay.
        let period = self.controller.params().period_s;
        let ramp = (self.params.stop_time_s - self.params.rate.delay_s(period)).max(period);
        self.stop_deceleration = (self.limiter.stage_speed() / ramp).max(1e-9);
        self.record(time_s, cause, SupervisorState::Stopping);
    }

    /// Explicit reset after a stop or a fault: back to Ready; the next sample starts from the
    /// measured positions.
    pub fn reset(&mut self, time_s: f64) {
        self.faults_in_a_row = 0;
        self.last_time_s = f64::NAN;
        self.record(time_s, Cause::Reset, SupervisorState::Ready);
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
            });
            self.event_count += 1;
        }
        if self.overruns_in_a_row >= self.params.max_consecutive_faults {
            self.begin_stop(time_s, Cause::PersistentFault);
        }
    }

    /// Requests a controlled stop (from the operator or a higher layer).
    pub fn request_stop(&mut self, time_s: f64) {
        self.begin_stop(time_s, Cause::StopRequest);
    }

    /// One sample. `drive_fault` is the drives' fault flag. Never panics, never allocates.
    pub fn update(&mut self, inputs: &ControllerInputs, drive_fault: bool) -> SupervisedOutputs {
        let t = inputs.time_s;
        let period = self.controller.params().period_s;
        let finite = t.is_finite()
            && inputs.leg_lengths_m.iter().all(|v| v.is_finite())
            && inputs.motor_currents_a.iter().all(|v| v.is_finite())
            && inputs.leg_rates_m_s.iter().all(|v| v.is_finite())
            && inputs.pose_ref.is_finite()
            && inputs.twist_ref.iter().all(|v| v.is_finite())
            && inputs.twist_rate_ref.iter().all(|v| v.is_finite());
        if drive_fault && self.state != SupervisorState::Fault {
            self.record(
                if t.is_finite() { t } else { self.last_time_s },
                Cause::DriveFault,
                SupervisorState::Fault,
            );
            if finite {
                self.limiter.reset_at(&inputs.leg_lengths_m);
                self.commanding = true;
            }
        }
        let mut ran = None;
        // Enable only on legs inside their stroke: anything else is not a measurement to start
        // from (forward kinematics would refuse it too); stay Ready.
        let model = self.controller.model();
        let startable = finite
            && inputs
                .leg_lengths_m
                .iter()
                .all(|&l| l >= model.min_length_m && l <= model.max_length_m);
        if self.state == SupervisorState::Ready && startable {
            // Enable: start from where the legs are and how they move, then run at once.
            self.limiter
                .reset_moving(&inputs.leg_lengths_m, &inputs.leg_rates_m_s);
            self.commanding = true;
            let home = self.controller.model().home;
            self.controller.reset(&home);
            self.last_time_s = f64::NAN;
            self.accepted_count = 0;
            self.record(t, Cause::Reset, SupervisorState::Running);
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
                } else if !self.plausible(t, &inputs.leg_lengths_m) {
                    self.transient(t, Cause::ImplausibleMeasurement);
                } else {
                    match self.controller.update(inputs) {
                        Ok(out) => {
                            // Forward kinematics computed it at the measured pose already.
                            let condition = if out.condition_measured.is_nan() {
                                let model = self.controller.model();
                                let mut data = model.data();
                                update_position(model, &mut data, &out.pose_measured);
                                condition_number(model, &data)
                            } else {
                                out.condition_measured
                            };
                            let near_singular = !(condition <= self.params.condition_limit);
                            if near_singular {
                                self.begin_stop(t, Cause::NearSingular);
                            } else if linear(&out.wrench_est).norm()
                                > self.params.contact_force_limit_n
                            {
                                self.begin_stop(t, Cause::ContactForceLimit);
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
        let (pos, vel) = match (self.state, ran) {
            (SupervisorState::Running, Some(out)) => {
                self.limiter.step_ahead(
                    &out.leg_position_cmd_m,
                    &out.leg_velocity_cmd_m_s,
                    &out.leg_acceleration_cmd_m_s2,
                );
                // The limiter may brake a few micrometres past a clamped target: never past the
                // controller's leg bounds.
                let (lo, hi) = self.leg_bounds();
                let (p, v) = self.limiter.clamp(lo, hi);
                // Where the limits did not act, pass the controller's own velocity feedforward
                // (the limiter's rate is the last interval's, not the next one's).
                if (p - out.leg_position_cmd_m).amax() < 1e-9 {
                    acc = out.leg_acceleration_cmd_m_s2;
                    (p, out.leg_velocity_cmd_m_s)
                } else {
                    (p, v)
                }
            }
            (SupervisorState::Holding, _) => {
                // Coast on the last motion (at rest: stay), never past the leg bounds.
                self.limiter.coast_step();
                let (lo, hi) = self.leg_bounds();
                self.limiter.clamp(lo, hi)
            }
            (SupervisorState::Stopping, _) => {
                let (p, v) = self.limiter.stop_step(self.stop_deceleration);
                if self.limiter.at_rest() {
                    self.record(t, Cause::StopComplete, SupervisorState::Stopped);
                }
                (p, v)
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
        if !self.commanding {
            // Never enabled: nothing is known of where the legs are. NaN rather than a number
            // a careless caller could send (the limiter's zeros would be 0 m legs).
            return SupervisedOutputs {
                commanding: false,
                leg_position_cmd_m: PerLeg::repeat(f64::NAN),
                leg_velocity_cmd_m_s: PerLeg::repeat(f64::NAN),
                leg_acceleration_cmd_m_s2: PerLeg::repeat(f64::NAN),
                state: self.state,
                controller: None,
            };
        }
        SupervisedOutputs {
            commanding: true,
            leg_position_cmd_m: pos,
            leg_velocity_cmd_m_s: vel,
            leg_acceleration_cmd_m_s2: acc,
            state: self.state,
            controller: ran,
        }
    }

    /// The controller's leg bounds: the stroke less the margin, m.
    fn leg_bounds(&self) -> (f64, f64) {
        let model = self.controller.model();
        let margin = self.controller.params().leg_margin_m;
        (model.min_length_m + margin, model.max_length_m - margin)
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
