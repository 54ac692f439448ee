//! Six simulated CiA 402 drives (feature `sim`): the plant's drives ([`crate::sim::drive`], the
//! cascaded servo loops of [`Plant`]) behind the object dictionary entries and process images
//! of [`super::pdo`], with the profile's state machine as a drive runs it:
//!
//! - it boots through Not ready to switch on (transition 1) in `boot_cycles`;
//! - each commanded transition takes `transition_cycles`; enabling (4, 16) `enable_cycles`;
//! - a fault (injected, or its own following-error window 0x6065 exceeded for 0x6066) goes
//!   through Fault reaction active (13, `fault_reaction_cycles`) to Fault (14) and latches
//!   until a rising edge of controlword bit 7 in Fault (15), refused while an injected fault is
//!   still present (its own faults, the watchdog's and the window's, are reset by the edge and
//!   latch again if their condition persists);
//! - quick stop (11) decelerates the demand at `quick_stop_deceleration_m_s2` to rest, then
//!   goes to Switch on disabled (12; quick stop option code 2), or stays in Quick stop active
//!   (option codes 5-8, `quick_stop_stays`) until enable operation (16) or disable voltage (12);
//! - in Operation enabled with mode 8 it follows target position 0x607A with velocity offset
//!   0x60B1 as its feedforward, interpolating over the cycle with the acceleration the velocity
//!   offset's change from the last cycle gives (quadratic: no velocity step at each SYNC); in
//!   any other mode it holds.
//!
//! The plant has no brake: with the power stage off (every state but Operation enabled, Quick
//! stop active, Fault reaction active) the simulated drive holds the position where the power
//! went off, as a holding brake (or a self-locking screw) would. Torque actual 0x6077 is given
//! on a rated torque of `K_t` times the rated current, so it reads as current actual 0x6078.

use super::od::{ERROR_FOLLOWING, MODE_CSP};
use super::pdo::{RxPdo, TxPdo};
use super::state::{
    commanded, fault_reset_edge, Command, DriveState, Transition, SW_CSP_FOLLOWING_ERROR,
    SW_CSP_FOLLOWS_TARGET, SW_INTERNAL_LIMIT, SW_REMOTE,
};
use super::units::Units;
use crate::error::{Error, Result};
use crate::pose::{PerLeg, Wrench};
use crate::sim::plant::Plant;

/// The simulated drives' timing and reactions (the same for all six).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimDriveParams {
    /// Cycles from power-up to Switch on disabled.
    pub boot_cycles: u32,
    /// Cycles each commanded transition takes.
    pub transition_cycles: u32,
    /// Cycles enabling operation takes (transitions 4 and 16: power stage and brake).
    pub enable_cycles: u32,
    /// Cycles the fault reaction takes.
    pub fault_reaction_cycles: u32,
    /// Quick stop deceleration 0x6085, m/s^2 of leg travel.
    pub quick_stop_deceleration_m_s2: f64,
    /// Quick stop option code 5-8 (stay in Quick stop active) instead of 2.
    pub quick_stop_stays: bool,
    /// Following error window 0x6065, counts (`u32::MAX`: off).
    pub following_error_window_counts: u32,
    /// Following error time out 0x6066, cycles.
    pub following_error_timeout_cycles: u32,
    /// Cycles without an RxPDO after which the drive faults (abort connection option code
    /// 0x6007 = 1, error code 0x8130), as its own communication watchdog.
    pub abort_connection_cycles: u32,
}

impl Default for SimDriveParams {
    /// 5 cycles' boot, 2 per transition, 20 to enable, 3 for the fault reaction, 5 m/s^2 quick
    /// stop to Switch on disabled, no following-error window of its own, a fault after 3
    /// cycles without a frame.
    fn default() -> Self {
        Self {
            boot_cycles: 5,
            transition_cycles: 2,
            enable_cycles: 20,
            fault_reaction_cycles: 3,
            quick_stop_deceleration_m_s2: 5.0,
            quick_stop_stays: false,
            following_error_window_counts: u32::MAX,
            following_error_timeout_cycles: 10,
            abort_connection_cycles: 3,
        }
    }
}

/// A fault injected into one simulated drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InjectedFault {
    /// The drive faults with this 0x603F code; present until cleared.
    Fault {
        /// The error code.
        error_code: u16,
    },
    /// The drive reports this much more following error 0x60F4 (counts) while enabled.
    FollowingError {
        /// Extra following error, counts.
        counts: i32,
    },
    /// The drive stops answering (no TxPDO) and ignores its RxPDOs; it holds where it is.
    Silent,
}

/// One simulated drive's state machine and demand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimDrive {
    leg: usize,
    params: SimDriveParams,
    state: DriveState,
    /// The transition under way and the cycles left.
    pending: Option<(Transition, u32)>,
    counter: u32,
    last_controlword: u16,
    mode_display: i8,
    error_code: u16,
    /// The demand at the cycle's start, m, and its rate over the cycle, m/s.
    demand_m: f64,
    demand_m_s: f64,
    /// The demand's acceleration over the cycle, m/s^2: the change of the velocity offset from
    /// the last cycle's (the drive's interpolation; a CSP RxPDO carries no acceleration).
    demand_m_s2: f64,
    injected: Option<InjectedFault>,
    internal_fault: Option<u16>,
    following_error: i32,
    over_window: u32,
    lost: u32,
    period_s: f64,
}

impl SimDrive {
    fn new(leg: usize, params: SimDriveParams, position_m: f64, period_s: f64) -> Self {
        Self {
            period_s,
            leg,
            params,
            state: DriveState::NotReadyToSwitchOn,
            pending: None,
            counter: params.boot_cycles,
            last_controlword: 0,
            mode_display: 0,
            error_code: 0,
            demand_m: position_m,
            demand_m_s: 0.0,
            demand_m_s2: 0.0,
            injected: None,
            internal_fault: None,
            following_error: 0,
            over_window: 0,
            lost: 0,
        }
    }

    /// The drive's state.
    pub fn state(&self) -> DriveState {
        self.state
    }

    /// The drive's error code 0x603F.
    pub fn error_code(&self) -> u16 {
        self.error_code
    }

    fn silent(&self) -> bool {
        self.injected == Some(InjectedFault::Silent)
    }

    /// The TxPDO at the cycle's start from the plant's measurement of this leg.
    fn report(
        &mut self,
        units: &Units,
        length_m: f64,
        rate_m_s: f64,
        current_a: f64,
        current_limited: bool,
    ) -> Option<TxPdo> {
        let position = units.counts(self.leg, length_m).unwrap_or(i32::MAX);
        // The demand now: the last cycle's, interpolated to its end.
        let following = self.state == DriveState::OperationEnabled && self.mode_display == MODE_CSP;
        self.following_error = if following {
            let demand = units
                .counts(self.leg, self.demand_m_end())
                .unwrap_or(i32::MAX);
            let extra = match self.injected {
                Some(InjectedFault::FollowingError { counts }) => counts,
                _ => 0,
            };
            demand.saturating_sub(position).saturating_add(extra)
        } else {
            0
        };
        if self.following_error.unsigned_abs() > self.params.following_error_window_counts {
            self.over_window += 1;
            if self.over_window > self.params.following_error_timeout_cycles {
                self.internal_fault.get_or_insert(ERROR_FOLLOWING);
            }
        } else {
            self.over_window = 0;
        }
        if self.silent() {
            return None;
        }
        let mut sw = self.state.statusword_bits() | SW_REMOTE;
        if following {
            sw |= SW_CSP_FOLLOWS_TARGET;
        }
        if self.over_window > 0 {
            sw |= SW_CSP_FOLLOWING_ERROR;
        }
        if current_limited {
            // Bit 11, internal limit active: the current loop is at its limit.
            sw |= SW_INTERNAL_LIMIT;
        }
        let per_mille = units.per_mille(current_a);
        Some(TxPdo {
            statusword: sw,
            modes_display: self.mode_display,
            position_actual: position,
            velocity_actual: units.velocity_counts_s(rate_m_s).unwrap_or(0),
            current_actual: per_mille,
            torque_actual: per_mille,
            following_error: self.following_error,
            error_code: self.error_code,
        })
    }

    fn demand_m_end(&self) -> f64 {
        self.demand_at(self.period_s)
    }

    /// The demand `dt` s into the cycle, m.
    fn demand_at(&self, dt: f64) -> f64 {
        self.demand_m + self.demand_m_s * dt + 0.5 * self.demand_m_s2 * dt * dt
    }

    /// The demand's rate `dt` s into the cycle, m/s.
    fn demand_rate_at(&self, dt: f64) -> f64 {
        self.demand_m_s + self.demand_m_s2 * dt
    }

    /// The cycle's RxPDO (`None`: the frame did not arrive) at the measured `length_m`: the
    /// state machine, then the demand for the cycle.
    fn command(&mut self, rx: Option<&RxPdo>, units: &Units, length_m: f64) {
        use DriveState as S;
        let period_s = self.period_s;
        // Continue from where the last cycle's demand ended.
        let (start, rate_end) = (self.demand_at(period_s), self.demand_rate_at(period_s));
        let following = self.state == S::OperationEnabled && self.mode_display == MODE_CSP;
        self.demand_m_s2 = 0.0;
        let injected = match self.injected {
            Some(InjectedFault::Fault { error_code }) => Some(error_code),
            _ => None,
        };
        let cause = injected.or(self.internal_fault);
        let rx = match rx {
            Some(rx) if !self.silent() => {
                self.lost = 0;
                *rx
            }
            _ => {
                // No frame (or deaf): hold on, at rest where the demand is; the drive's own
                // watchdog faults it after a few cycles (it goes on running its state machine,
                // on the last controlword).
                self.lost = self.lost.saturating_add(1);
                if self.lost > self.params.abort_connection_cycles {
                    self.internal_fault
                        .get_or_insert(super::master::ERROR_NO_RESPONSE);
                }
                self.demand_m = start;
                self.demand_m_s = 0.0;
                RxPdo {
                    controlword: self.last_controlword,
                    ..Default::default()
                }
            }
        };
        let cause = cause.or(self.internal_fault);
        let edge = fault_reset_edge(self.last_controlword, rx.controlword);
        self.last_controlword = rx.controlword;
        if self.lost == 0 {
            self.mode_display = rx.modes_of_operation;
        }
        let command = Command::from_controlword(rx.controlword);
        let brake = |d: &mut Self| {
            d.demand_m = length_m;
            d.demand_m_s = 0.0;
        };
        if let Some(code) = cause {
            if !matches!(self.state, S::FaultReactionActive | S::Fault) {
                // Transition 13: power stage off, the brake holds.
                self.state = S::FaultReactionActive;
                self.error_code = code;
                self.pending = None;
                self.counter = self.params.fault_reaction_cycles;
                brake(self);
                return;
            }
        }
        let mut auto: Option<Transition> = None;
        match self.state {
            S::NotReadyToSwitchOn | S::FaultReactionActive => {
                if self.counter == 0 {
                    self.state = if self.state == S::NotReadyToSwitchOn {
                        S::SwitchOnDisabled
                    } else {
                        S::Fault
                    };
                } else {
                    self.counter -= 1;
                }
                brake(self);
                return;
            }
            S::QuickStopActive => {
                // Decelerate the demand to rest on the quick-stop ramp.
                let dv = self.params.quick_stop_deceleration_m_s2 * period_s;
                let v = rate_end;
                self.demand_m = start;
                self.demand_m_s = if v.abs() <= dv {
                    0.0
                } else {
                    v - dv * v.signum()
                };
                if self.demand_m_s == 0.0 && !self.params.quick_stop_stays {
                    auto = Some(super::state::quick_stop_done());
                }
            }
            _ => {}
        }
        // A reset is refused while an injected fault is present; the drive's own faults
        // (its watchdog, its following-error window) are latched events: the reset clears
        // them, and they latch again if their condition persists.
        let reset = edge && injected.is_none();
        let want = commanded(self.state, command, reset, self.params.quick_stop_stays).or(auto);
        let delay = |t: &Transition| match t.number {
            4 | 16 => self.params.enable_cycles,
            _ => self.params.transition_cycles,
        };
        self.pending = match (want, self.pending) {
            (Some(t), Some((p, left))) if p == t => Some((p, left)),
            (Some(t), _) => Some((t, delay(&t))),
            // A fault reset is an edge: it completes once started.
            (None, Some((p, left))) if p.number == 15 => Some((p, left)),
            (None, _) => None,
        };
        if let Some((t, left)) = self.pending {
            if left == 0 {
                self.pending = None;
                let was_powered = self.state.powered();
                self.state = t.to;
                if t.number == 15 {
                    self.error_code = 0;
                    self.internal_fault = None;
                    self.over_window = 0;
                }
                if was_powered && !t.to.powered() {
                    brake(self);
                }
            } else {
                self.pending = Some((t, left - 1));
            }
        }
        match self.state {
            S::OperationEnabled if self.lost > 0 => {}
            S::OperationEnabled if self.mode_display == MODE_CSP => {
                let v = units.velocity_m_s(rx.velocity_offset);
                // Following already: the velocity offset's change since the last cycle is the
                // acceleration it goes on with (quadratic interpolation, no step at each SYNC).
                if following {
                    self.demand_m_s2 = (v - self.demand_m_s) / period_s;
                }
                self.demand_m = units.length_m(self.leg, rx.target_position);
                self.demand_m_s = v;
            }
            S::OperationEnabled => {
                self.demand_m = start;
                self.demand_m_s = 0.0;
            }
            S::QuickStopActive => {}
            _ => {
                if !self.state.powered() {
                    self.demand_m_s = 0.0;
                }
            }
        }
    }
}

/// Six simulated CiA 402 drives on a plant: a cycle is [`SimDrives::read`] (the TxPDOs at the
/// cycle's start), [`SimDrives::write`] (the RxPDOs: the drives' state machines and demands),
/// [`SimDrives::advance`] (the plant over the cycle).
#[derive(Debug, Clone)]
pub struct SimDrives {
    plant: Plant,
    drives: [SimDrive; 6],
    units: Units,
    lengths_m: PerLeg,
    substeps: usize,
    step_s: f64,
}

impl SimDrives {
    /// The drives on `plant` (powered up: Not ready to switch on), reporting positions in
    /// `units` (the drives' own zero: the offsets of `units`), at a cycle of `period_s` with
    /// plant steps of `step_s` (a whole number of them per cycle).
    pub fn new(
        mut plant: Plant,
        params: SimDriveParams,
        units: Units,
        period_s: f64,
        step_s: f64,
    ) -> Result<Self> {
        if !(params.quick_stop_deceleration_m_s2.is_finite()
            && params.quick_stop_deceleration_m_s2 > 0.0)
        {
            return Err(Error::InvalidParameter {
                field: "sim_drive.quick_stop_deceleration",
                value: params.quick_stop_deceleration_m_s2,
                rule: "must be finite and > 0",
            });
        }
        let substeps = libm::round(period_s / step_s);
        if !(step_s > 0.0 && substeps >= 1.0 && (substeps * step_s - period_s).abs() < 1e-9) {
            return Err(Error::InvalidParameter {
                field: "sim_drive.period",
                value: period_s,
                rule: "must be a whole number (>= 1) of plant steps",
            });
        }
        let lengths_m = plant.encoder();
        Ok(Self {
            drives: core::array::from_fn(|i| SimDrive::new(i, params, lengths_m[i], period_s)),
            plant,
            units,
            lengths_m,
            substeps: substeps as usize,
            step_s,
        })
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Drive `leg` (1-based).
    pub fn drive(&self, leg: usize) -> &SimDrive {
        &self.drives[leg - 1]
    }

    /// Injects a fault into drive `leg` (1-based), replacing any other.
    pub fn inject(&mut self, leg: usize, fault: InjectedFault) {
        self.drives[leg - 1].injected = Some(fault);
    }

    /// Removes the injected fault of drive `leg` (1-based): a latched Fault stays until reset.
    pub fn clear(&mut self, leg: usize) {
        self.drives[leg - 1].injected = None;
    }

    /// The TxPDOs at the cycle's start (`None` for a drive that does not answer).
    pub fn read(&mut self) -> [Option<TxPdo>; 6] {
        let m = self.plant.measure();
        self.lengths_m = m.leg_lengths_m;
        let u = self.units;
        core::array::from_fn(|i| {
            let limited = m.current_limited_legs & (1 << i) != 0;
            let d = &mut self.drives[i];
            d.report(
                &u,
                m.leg_lengths_m[i],
                m.leg_rates_m_s[i],
                m.currents_a[i],
                limited,
            )
        })
    }

    /// The cycle's RxPDOs (`None` for a frame lost on the way).
    pub fn write(&mut self, rx: &[Option<RxPdo>; 6]) {
        for (i, d) in self.drives.iter_mut().enumerate() {
            d.command(rx[i].as_ref(), &self.units, self.lengths_m[i]);
        }
    }

    /// The plant over one cycle, each drive following its demand interpolated at its rate;
    /// `wrench(dt, plant)` is the external wrench `dt` seconds into the cycle (N, N m, base
    /// frame, about the platform origin).
    pub fn advance<F: FnMut(f64, &Plant) -> Wrench>(&mut self, mut wrench: F) -> Result<()> {
        for k in 0..self.substeps {
            let dt = k as f64 * self.step_s;
            let pos = PerLeg::from_fn(|i, _| self.drives[i].demand_at(dt));
            let vel = PerLeg::from_fn(|i, _| self.drives[i].demand_rate_at(dt));
            let w = wrench(dt, &self.plant);
            self.plant.step(self.step_s, &pos, &vel, &w)?;
        }
        Ok(())
    }
}
