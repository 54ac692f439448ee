//! The master side of six CiA 402 drives in cyclic synchronous position mode: walks each drive
//! to Operation enabled at its measured position (never commanding a jump), holds it, passes
//! the supervisor's leg commands as target positions, checks every drive every cycle, and
//! reports the first fault as a typed [`DriveFaultReport`] for the supervisor.
//!
//! A cycle is [`Master::receive`] (the drives' TxPDOs: checks and the measurement), then the
//! supervised controller, then [`Master::send`] (the RxPDOs). The master never re-enables by
//! itself: after a fault it stays in [`MasterState::Fault`] until the operator calls
//! [`Master::fault_reset`] (which resets the drives' faults, a rising edge of controlword bit 7,
//! and leaves them disabled) and then [`Master::enable`] again. After the supervisor's
//! controlled stop, [`Master::follow_supervisor`] sends the drives' quick stop.
//!
//! What the master checks, and the fault it reports:
//! - a drive in Fault or Fault reaction active: [`FaultKind::DriveFault`], with its 0x603F;
//! - while enabled, a drive not in Operation enabled (or an undefined statusword):
//!   [`FaultKind::LeftOperationEnabled`]; a mode other than 8 in 0x6061: [`FaultKind::WrongMode`];
//! - `|0x60F4|` beyond the limit, or the drive's own following-error bit 13:
//!   [`FaultKind::FollowingError`] (code 0x8611 unless the drive gives one);
//! - more than `max_missed_cycles` cycles in a row without a drive's TxPDO (missing or stale, as
//!   the bus layer tells): [`FaultKind::NoResponse`] (code 0x8130, CiA 301 life guard/heartbeat);
//! - a gap between cycles beyond the watchdog: [`FaultKind::MissedCycle`];
//! - Operation enabled not reached within the enable timeout: [`FaultKind::EnableTimeout`];
//! - while enabled, a drive that no longer follows the target (statusword bit 12 clear in
//!   cyclic synchronous position mode): [`FaultKind::NotFollowing`]. Enabling completes only
//!   once every drive reports it (a drive in Operation enabled that does not follow yet, a
//!   brake releasing, is sent its measured position meanwhile: no jump when it begins);
//! - a command further from the last target than `max_step_m`: [`FaultKind::TargetJump`] (the
//!   target is held).
//!
//! A quick stop ends with disable voltage for a drive that stays in Quick stop active (option
//! codes 5-8) once it is at rest, `|0x606C|` within `standstill_velocity_m_s` (an encoder's
//! velocity is never exactly zero), or after `quick_stop_timeout_s` in it whatever its speed.

use super::od::{ERROR_FOLLOWING, MODE_CSP};
use super::pdo::{RxPdo, TxPdo};
use super::state::{
    Command, DriveState, CW_FAULT_RESET, SW_CSP_FOLLOWING_ERROR, SW_CSP_FOLLOWS_TARGET,
    SW_INTERNAL_LIMIT,
};
use super::units::{CurrentSource, Units};
use crate::error::{Error, Result};
use crate::pose::PerLeg;

/// The CiA 301 emergency error code the master records for a drive that stopped answering.
pub const ERROR_NO_RESPONSE: u16 = 0x8130;

/// The longest cycle period the master takes, s.
pub const MAX_PERIOD_S: f64 = 1.0;

/// The master's settings; validated by [`Master::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterParams {
    /// Cycle period, s.
    pub period_s: f64,
    /// Largest `|following error|` (0x60F4) accepted, m.
    pub following_error_limit_m: f64,
    /// Cycles in a row a drive's TxPDO may be missing (its target extrapolated meanwhile, as
    /// the drive does) before it is a fault.
    pub max_missed_cycles: u32,
    /// Time allowed to reach Operation enabled from Switch on disabled, s.
    pub enable_timeout_s: f64,
    /// Largest change of a target position from one cycle to the next, m (above the velocity
    /// limit times the period).
    pub max_step_m: f64,
    /// A gap between cycles above this many periods is a missed cycle.
    pub watchdog_periods: f64,
    /// A drive in Quick stop active is at rest, and sent disable voltage, once `|0x606C|` is
    /// within this, m/s.
    pub standstill_velocity_m_s: f64,
    /// A drive in Quick stop active this long is sent disable voltage whatever its speed, s.
    pub quick_stop_timeout_s: f64,
}

impl Default for MasterParams {
    /// 1 kHz, 5 mm following error, 2 missed cycles, 2 s to enable, 2 mm per cycle (2 m/s),
    /// 3 periods' watchdog, at rest below 1 mm/s, 2 s of quick stop at most.
    fn default() -> Self {
        Self {
            period_s: 1e-3,
            following_error_limit_m: 5e-3,
            max_missed_cycles: 2,
            enable_timeout_s: 2.0,
            max_step_m: 2e-3,
            watchdog_periods: 3.0,
            standstill_velocity_m_s: 1e-3,
            quick_stop_timeout_s: 2.0,
        }
    }
}

impl MasterParams {
    /// Refuses values out of range, naming the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value, rule| Err(Error::InvalidParameter { field, value, rule });
        for (field, v) in [
            ("drives.period", self.period_s),
            ("drives.following_error_limit", self.following_error_limit_m),
            ("drives.enable_timeout", self.enable_timeout_s),
            ("drives.max_step", self.max_step_m),
            ("drives.standstill_velocity", self.standstill_velocity_m_s),
            ("drives.quick_stop_timeout", self.quick_stop_timeout_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "must be finite and > 0");
            }
        }
        if !(self.period_s <= MAX_PERIOD_S) {
            return bad(
                "drives.period",
                self.period_s,
                "must be at most 1 s (a servo cycle)",
            );
        }
        if !(self.watchdog_periods.is_finite() && self.watchdog_periods >= 1.0) {
            return bad(
                "drives.watchdog_periods",
                self.watchdog_periods,
                "must be finite and >= 1",
            );
        }
        Ok(())
    }
}

/// The master's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MasterState {
    /// The drives are sent disable voltage (power stages off, brakes on).
    Disabled,
    /// Walking every drive to Operation enabled in CSP at its measured position.
    Enabling,
    /// All six in Operation enabled in CSP, following the targets.
    Enabled,
    /// The drives' quick stop, until each is in Switch on disabled.
    QuickStopping,
    /// A fault is latched (see [`Master::fault`]); left only by [`Master::fault_reset`].
    Fault,
}

/// What went wrong with a drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The drive is in Fault or Fault reaction active (its 0x603F in the report).
    DriveFault = 1,
    /// The following error exceeds its limit (or the drive flags it).
    FollowingError = 2,
    /// The drive left Operation enabled while enabled (or reported an undefined statusword).
    LeftOperationEnabled = 3,
    /// The mode display 0x6061 is not 8 (cyclic synchronous position) while enabled.
    WrongMode = 4,
    /// The drive's TxPDO is missing or stale for more cycles than allowed.
    NoResponse = 5,
    /// The master's cycle came late (a gap above the watchdog).
    MissedCycle = 6,
    /// Operation enabled was not reached in time.
    EnableTimeout = 7,
    /// A command would have moved the target further than one cycle allows.
    TargetJump = 8,
    /// The drive no longer follows the target (statusword bit 12 clear) while enabled.
    NotFollowing = 9,
}

impl FaultKind {
    fn from_u8(v: u8) -> Option<Self> {
        use FaultKind as K;
        [
            K::DriveFault,
            K::FollowingError,
            K::LeftOperationEnabled,
            K::WrongMode,
            K::NoResponse,
            K::MissedCycle,
            K::EnableTimeout,
            K::TargetJump,
            K::NotFollowing,
        ]
        .into_iter()
        .find(|k| *k as u8 == v)
    }
}

/// A drive fault, for the supervisor and the operator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveFaultReport {
    /// Leg number, 1-based (0: not one drive's, a missed cycle).
    pub leg: u8,
    /// What happened.
    pub kind: FaultKind,
    /// The drive's error code 0x603F, or the profile's code of what the master saw (0x8611
    /// following error, 0x8130 no response) when the drive gave none; 0 if none applies.
    pub error_code: u16,
    /// Time of the cycle that found it, s.
    pub time_s: f64,
}

impl DriveFaultReport {
    /// The fault packed in one number, as the supervisor's event records it
    /// (`Event::detail`): `kind << 24 | leg << 16 | error_code`.
    pub fn detail(&self) -> u32 {
        (self.kind as u32) << 24 | (self.leg as u32) << 16 | self.error_code as u32
    }

    /// The leg, kind and error code of an event's `detail`; `None` for 0 (a drive fault
    /// reported without detail) or an unknown kind.
    pub fn from_detail(detail: u32) -> Option<(u8, FaultKind, u16)> {
        let kind = FaultKind::from_u8((detail >> 24) as u8)?;
        Some(((detail >> 16) as u8, kind, detail as u16))
    }
}

/// The measurement of one cycle in SI units (NaN for a drive that did not answer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Leg lengths, m (0x6064 and the offsets).
    pub leg_lengths_m: PerLeg,
    /// Leg rates, m/s (0x606C).
    pub leg_rates_m_s: PerLeg,
    /// Motor currents, A (0x6078 or 0x6077).
    pub currents_a: PerLeg,
    /// The drives whose statusword reports bit 11, internal limit active, this cycle (bit `i`
    /// for leg `i + 1`; only drives that answered, in Operation enabled). In cyclic
    /// synchronous position mode a drive sets it at its current (torque) limit, and also at
    /// its own software position limits: either way its current no longer tells the leg's
    /// force. Pass it to [`crate::controller::supervisor::SupervisedController::report_current_limit`]
    /// before the update.
    pub current_limited_legs: u8,
}

/// One drive as the master sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Axis {
    /// The last TxPDO received and whether one came this cycle.
    last: TxPdo,
    received: bool,
    ever: bool,
    missed: u32,
    /// The target sent, counts, and its velocity offset, counts/s.
    target: i32,
    velocity: i32,
    /// The last controlword sent.
    controlword: u16,
    /// Cycles in a row the drive has reported Quick stop active.
    quick_stop_cycles: u32,
}

/// The six drives' master. Never allocates, panics or logs.
#[derive(Debug, Clone)]
pub struct Master {
    params: MasterParams,
    units: Units,
    state: MasterState,
    axes: [Axis; 6],
    fault: Option<DriveFaultReport>,
    last_time_s: f64,
    time_s: f64,
    enabling_cycles: u32,
    /// Fault reset: 0 none, 1 bit 7 low sent, 2.. bit 7 high sent (cycles since).
    reset_phase: u32,
}

impl Master {
    /// A master with its drives disabled; refuses invalid params.
    pub fn new(params: MasterParams, units: Units) -> Result<Self> {
        params.validate()?;
        Ok(Self {
            params,
            units,
            state: MasterState::Disabled,
            axes: [Axis::default(); 6],
            fault: None,
            last_time_s: f64::NAN,
            time_s: f64::NAN,
            enabling_cycles: 0,
            reset_phase: 0,
        })
    }

    /// The state.
    pub fn state(&self) -> MasterState {
        self.state
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<&DriveFaultReport> {
        self.fault.as_ref()
    }

    /// The units.
    pub fn units(&self) -> &Units {
        &self.units
    }

    /// The params.
    pub fn params(&self) -> &MasterParams {
        &self.params
    }

    /// Each drive's state as last reported (`None`: never received, or undefined).
    pub fn drive_states(&self) -> [Option<DriveState>; 6] {
        core::array::from_fn(|i| {
            let a = &self.axes[i];
            a.ever
                .then(|| DriveState::from_statusword(a.last.statusword))
                .flatten()
        })
    }

    /// Each drive's last TxPDO (`None`: never received): its statusword and 0x6061, for an
    /// operator's message.
    pub fn last_reports(&self) -> [Option<TxPdo>; 6] {
        core::array::from_fn(|i| self.axes[i].ever.then_some(self.axes[i].last))
    }

    /// Per leg, whether both ends of the stroke `min_length_m .. max_length_m` (m) are
    /// position counts the drive can hold (32 bits, with the offsets): a stroke that leaves
    /// them wraps 0x6064 inside it (a multi-turn encoder's count near 2^31), and every command
    /// past the wrap would be refused as a jump.
    pub fn stroke_in_range(&self, min_length_m: f64, max_length_m: f64) -> [bool; 6] {
        core::array::from_fn(|i| {
            self.units.counts(i, min_length_m).is_some()
                && self.units.counts(i, max_length_m).is_some()
        })
    }

    /// The targets last sent, m.
    pub fn targets_m(&self) -> PerLeg {
        PerLeg::from_fn(|i, _| self.units.length_m(i, self.axes[i].target))
    }

    /// Operator: walk the drives to Operation enabled at their measured positions. Refused in
    /// Fault (reset first) and while quick stopping; nothing changes when already enabling or
    /// enabled.
    pub fn enable(&mut self) -> Result<()> {
        match self.state {
            MasterState::Fault | MasterState::QuickStopping => Err(Error::InvalidInput {
                what: "enable",
                rule: "only from Disabled: reset the fault or let the quick stop complete first",
            }),
            MasterState::Disabled => {
                self.state = MasterState::Enabling;
                self.enabling_cycles = 0;
                // The watchdog covers the cycles from here on: a pause while disabled (the
                // operator's, between two steps of the bring-up) is not a missed cycle.
                self.last_time_s = f64::NAN;
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// Operator or supervisor: the drives' quick stop (each decelerates on its quick-stop ramp
    /// and ends in Switch on disabled), then Disabled. In Fault the drives get it anyway.
    pub fn quick_stop(&mut self) {
        if matches!(self.state, MasterState::Enabling | MasterState::Enabled) {
            self.state = MasterState::QuickStopping;
        }
    }

    /// Operator: disable voltage on every drive at once (power stages off, brakes on). Not in
    /// Fault (the fault stays latched until [`Master::fault_reset`]).
    pub fn disable(&mut self) {
        if self.state != MasterState::Fault {
            self.state = MasterState::Disabled;
        }
    }

    /// Operator: reset the drives' faults (controlword bit 7 low, then a rising edge) and clear
    /// the latched report once every drive answers out of Fault; the drives stay disabled (no
    /// re-enable). Refused outside Fault.
    pub fn fault_reset(&mut self) -> Result<()> {
        if self.state != MasterState::Fault {
            return Err(Error::InvalidInput {
                what: "fault_reset",
                rule: "only in Fault",
            });
        }
        self.reset_phase = 1;
        Ok(())
    }

    /// After the supervisor's sample: when its controlled stop has completed (Stopped), the
    /// drives' quick stop.
    pub fn follow_supervisor(&mut self, state: crate::controller::supervisor::SupervisorState) {
        if state == crate::controller::supervisor::SupervisorState::Stopped {
            self.quick_stop();
        }
    }

    fn latch(&mut self, leg: usize, kind: FaultKind, code: u16) {
        if self.fault.is_none() {
            self.fault = Some(DriveFaultReport {
                leg: leg as u8,
                kind,
                error_code: code,
                time_s: self.time_s,
            });
        }
        self.state = MasterState::Fault;
        self.reset_phase = 0;
    }

    /// The cycle's TxPDOs at `time_s` (`None` for a drive whose TxPDO did not arrive, or
    /// arrived stale): checks every drive and returns the measurement, NaN for a drive whose
    /// TxPDO did not arrive (the supervisor holds on a non-finite sample, and records a drive
    /// fault passed with it). A new fault is latched ([`Master::fault`]).
    pub fn receive(&mut self, time_s: f64, tx: &[Option<TxPdo>; 6]) -> Measured {
        self.time_s = time_s;
        let active = matches!(
            self.state,
            MasterState::Enabling | MasterState::Enabled | MasterState::QuickStopping
        );
        if active
            && self.last_time_s.is_finite()
            && !(time_s > self.last_time_s
                && time_s - self.last_time_s <= self.params.watchdog_periods * self.params.period_s)
        {
            self.latch(0, FaultKind::MissedCycle, 0);
        }
        if time_s.is_finite() {
            self.last_time_s = time_s;
        }
        let mut current_limited_legs = 0u8;
        for (i, pdo) in tx.iter().enumerate() {
            let a = &mut self.axes[i];
            match *pdo {
                Some(p) => {
                    a.last = p;
                    a.received = true;
                    a.ever = true;
                    a.missed = 0;
                }
                None => {
                    a.received = false;
                    a.missed = a.missed.saturating_add(1);
                }
            }
            let (missed, last) = (a.missed, a.last);
            if missed > self.params.max_missed_cycles && self.state != MasterState::Fault {
                self.latch(i + 1, FaultKind::NoResponse, ERROR_NO_RESPONSE);
                continue;
            }
            if missed > 0 {
                continue;
            }
            let state = DriveState::from_statusword(last.statusword);
            let a = &mut self.axes[i];
            a.quick_stop_cycles = if state == Some(DriveState::QuickStopActive) {
                a.quick_stop_cycles.saturating_add(1)
            } else {
                0
            };
            if state == Some(DriveState::OperationEnabled)
                && last.statusword & SW_INTERNAL_LIMIT != 0
            {
                current_limited_legs |= 1 << i;
            }
            if matches!(
                state,
                Some(DriveState::Fault | DriveState::FaultReactionActive)
            ) {
                if self.state != MasterState::Fault {
                    self.latch(i + 1, FaultKind::DriveFault, last.error_code);
                }
                continue;
            }
            if self.state == MasterState::Enabling
                && state == Some(DriveState::OperationEnabled)
                && last.modes_display != MODE_CSP
                && last.modes_display != 0
            {
                self.latch(i + 1, FaultKind::WrongMode, last.error_code);
                continue;
            }
            if self.state == MasterState::Enabled {
                let code = |c: u16| if c != 0 { c } else { ERROR_FOLLOWING };
                if state != Some(DriveState::OperationEnabled) {
                    self.latch(i + 1, FaultKind::LeftOperationEnabled, last.error_code);
                } else if last.modes_display != MODE_CSP {
                    self.latch(i + 1, FaultKind::WrongMode, last.error_code);
                } else if last.statusword & SW_CSP_FOLLOWS_TARGET == 0 {
                    self.latch(i + 1, FaultKind::NotFollowing, last.error_code);
                } else if !(self.units.distance_m(last.following_error).abs()
                    <= self.params.following_error_limit_m)
                    || last.statusword & SW_CSP_FOLLOWING_ERROR != 0
                {
                    self.latch(i + 1, FaultKind::FollowingError, code(last.error_code));
                }
            }
        }
        self.advance_modes();
        let u = &self.units;
        let ax = &self.axes;
        let or_nan = |i: usize, v: f64| if ax[i].received { v } else { f64::NAN };
        let torque = matches!(u.params().current, CurrentSource::Torque { .. });
        Measured {
            leg_lengths_m: PerLeg::from_fn(|i, _| {
                or_nan(i, u.length_m(i, ax[i].last.position_actual))
            }),
            leg_rates_m_s: PerLeg::from_fn(|i, _| {
                or_nan(i, u.velocity_m_s(ax[i].last.velocity_actual))
            }),
            currents_a: PerLeg::from_fn(|i, _| {
                let a = &ax[i].last;
                or_nan(
                    i,
                    u.current_a(if torque {
                        a.torque_actual
                    } else {
                        a.current_actual
                    }),
                )
            }),
            current_limited_legs,
        }
    }

    /// Whether drive `i` (in `state`) follows the targets: Operation enabled in cyclic
    /// synchronous position mode, sent enable operation, and reporting statusword bit 12.
    fn follows(&self, i: usize, state: Option<DriveState>) -> bool {
        let a = &self.axes[i];
        state == Some(DriveState::OperationEnabled)
            && a.last.modes_display == MODE_CSP
            && a.last.statusword & SW_CSP_FOLLOWS_TARGET != 0
            && a.controlword == Command::EnableOperation.controlword()
    }

    /// State changes that follow from what the drives report: enabling completes or times
    /// out, a quick stop completes, a fault reset completes.
    fn advance_modes(&mut self) {
        let states = self.drive_states();
        match self.state {
            MasterState::Enabling => {
                self.enabling_cycles = self.enabling_cycles.saturating_add(1);
                let ready = (0..6).all(|i| self.follows(i, states[i]));
                if ready {
                    self.state = MasterState::Enabled;
                } else if self.enabling_cycles as f64 * self.params.period_s
                    > self.params.enable_timeout_s
                {
                    let leg = (0..6)
                        .find(|&i| states[i] != Some(DriveState::OperationEnabled))
                        .unwrap_or(0);
                    self.latch(leg + 1, FaultKind::EnableTimeout, 0);
                }
            }
            MasterState::QuickStopping
                if states
                    .iter()
                    .all(|s| *s == Some(DriveState::SwitchOnDisabled)) =>
            {
                self.state = MasterState::Disabled;
            }
            MasterState::Fault if self.reset_phase > 0 => {
                let clear = (0..6).all(|i| {
                    self.axes[i].received
                        && !matches!(
                            states[i],
                            None | Some(DriveState::Fault | DriveState::FaultReactionActive)
                        )
                });
                // The edge has been sent and seen (a few cycles for the drives' transition 15).
                if clear && self.reset_phase >= 3 {
                    self.state = MasterState::Disabled;
                    self.fault = None;
                    self.reset_phase = 0;
                    for a in &mut self.axes {
                        a.missed = 0;
                    }
                }
            }
            _ => {}
        }
    }

    /// The cycle's RxPDOs. `commands` are the supervised controller's leg positions (m) and
    /// velocities (m/s) when it commands this cycle; `None` (not commanding, or it did not run
    /// this cycle) holds each target, extrapolated at its velocity for up to
    /// `max_missed_cycles` cycles as the drives do, then still.
    pub fn send(&mut self, commands: Option<(&PerLeg, &PerLeg)>) -> [RxPdo; 6] {
        let states = self.drive_states();
        let mut jump = None;
        for i in 0..6 {
            let follows = self.follows(i, states[i]);
            let a = &mut self.axes[i];
            let powered_or_unknown = |s: Option<DriveState>| {
                matches!(
                    s,
                    Some(DriveState::OperationEnabled | DriveState::QuickStopActive)
                )
            };
            // Until the drive follows, its target is where it is: enabling takes that on (also
            // in Operation enabled before the drive reports it follows, statusword bit 12).
            let following = self.state == MasterState::Enabled
                || (self.state == MasterState::Enabling && follows);
            let waiting = self.state == MasterState::Enabling
                && states[i] == Some(DriveState::OperationEnabled);
            if !following && (waiting || !powered_or_unknown(states[i])) {
                if a.ever {
                    a.target = a.last.position_actual;
                }
                a.velocity = 0;
            }
            if self.state == MasterState::Enabled {
                match commands {
                    Some((pos, vel)) if pos[i].is_finite() && vel[i].is_finite() => {
                        let t = self.units.counts(i, pos[i]);
                        let v = self.units.velocity_counts_s(vel[i]);
                        match (t, v) {
                            (Some(t), Some(v))
                                if self.units.distance_m(t.wrapping_sub(a.target)).abs()
                                    <= self.params.max_step_m =>
                            {
                                a.target = t;
                                a.velocity = v;
                            }
                            _ => {
                                jump.get_or_insert(i);
                                a.velocity = 0;
                            }
                        }
                    }
                    _ => {
                        if a.missed <= self.params.max_missed_cycles && a.velocity != 0 {
                            let step = a.velocity as f64 * self.params.period_s;
                            a.target = a.target.saturating_add(libm::round(step) as i32);
                        } else {
                            a.velocity = 0;
                        }
                    }
                }
            }
        }
        if let Some(i) = jump {
            self.latch(i + 1, FaultKind::TargetJump, 0);
        }
        let reset_high = self.reset_phase >= 2;
        if self.state == MasterState::Fault && self.reset_phase > 0 {
            self.reset_phase = self.reset_phase.saturating_add(1);
        }
        core::array::from_fn(|i| {
            let a = &mut self.axes[i];
            let s = states[i];
            let command = match self.state {
                MasterState::Disabled => Command::DisableVoltage,
                MasterState::Enabled => Command::EnableOperation,
                MasterState::Enabling => match s {
                    Some(DriveState::SwitchOnDisabled) => Command::Shutdown,
                    Some(DriveState::ReadyToSwitchOn) => Command::SwitchOn,
                    // In CSP, or no mode shown yet (a drive may apply 0x6060 on the enable
                    // transition); another mode is refused once in Operation enabled.
                    Some(DriveState::SwitchedOn)
                        if a.last.modes_display == MODE_CSP || a.last.modes_display == 0 =>
                    {
                        Command::EnableOperation
                    }
                    Some(DriveState::SwitchedOn) => Command::SwitchOn,
                    Some(DriveState::OperationEnabled) => Command::EnableOperation,
                    _ => Command::DisableVoltage,
                },
                MasterState::QuickStopping | MasterState::Fault => match s {
                    // Stopped on the quick-stop ramp (option codes 5-8 stay there), or in it
                    // longer than the ramp can take: off.
                    Some(DriveState::QuickStopActive)
                        if self.units.velocity_m_s(a.last.velocity_actual).abs()
                            <= self.params.standstill_velocity_m_s
                            || a.quick_stop_cycles as f64 * self.params.period_s
                                >= self.params.quick_stop_timeout_s =>
                    {
                        Command::DisableVoltage
                    }
                    Some(
                        DriveState::OperationEnabled
                        | DriveState::QuickStopActive
                        | DriveState::SwitchedOn
                        | DriveState::ReadyToSwitchOn,
                    ) => Command::QuickStop,
                    _ => Command::DisableVoltage,
                },
            };
            let mut cw = command.controlword();
            if reset_high && matches!(s, Some(DriveState::Fault)) {
                cw |= CW_FAULT_RESET;
            }
            a.controlword = cw;
            RxPdo {
                controlword: cw,
                target_position: a.target,
                velocity_offset: a.velocity,
                modes_of_operation: MODE_CSP,
            }
        })
    }
}
