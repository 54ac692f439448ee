//! The CiA 402 device control state machine (IEC 61800-7-201, "power drive system" FSA): the
//! statusword 0x6041 decoded into the profile's states, the controlword 0x6040 commands, and the
//! state diagram's transitions 2-16 as a pure function (what a drive does on a command; the
//! simulated drive applies it, the master predicts it).

/// The profile's states, as the statusword reports them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveState {
    /// Not ready to switch on: the drive is initialising (`xxxx xxxx x0xx 0000`).
    NotReadyToSwitchOn,
    /// Switch on disabled: power stage off, may be commanded (`xxxx xxxx x1xx 0000`).
    SwitchOnDisabled,
    /// Ready to switch on (`xxxx xxxx x01x 0001`).
    ReadyToSwitchOn,
    /// Switched on: power stage ready, not enabled (`xxxx xxxx x01x 0011`).
    SwitchedOn,
    /// Operation enabled: the drive follows its commands (`xxxx xxxx x01x 0111`).
    OperationEnabled,
    /// Quick stop active: the drive decelerates on its quick-stop ramp (`xxxx xxxx x00x 0111`).
    QuickStopActive,
    /// Fault reaction active: the drive reacts to a fault (`xxxx xxxx x0xx 1111`).
    FaultReactionActive,
    /// Fault: power stage off, latched until a fault reset (`xxxx xxxx x0xx 1000`).
    Fault,
}

/// Statusword bit 0: ready to switch on.
pub const SW_READY_TO_SWITCH_ON: u16 = 1 << 0;
/// Statusword bit 1: switched on.
pub const SW_SWITCHED_ON: u16 = 1 << 1;
/// Statusword bit 2: operation enabled.
pub const SW_OPERATION_ENABLED: u16 = 1 << 2;
/// Statusword bit 3: fault.
pub const SW_FAULT: u16 = 1 << 3;
/// Statusword bit 4: voltage enabled (not part of the state).
pub const SW_VOLTAGE_ENABLED: u16 = 1 << 4;
/// Statusword bit 5: quick stop (0 = quick stop active).
pub const SW_QUICK_STOP: u16 = 1 << 5;
/// Statusword bit 6: switch on disabled.
pub const SW_SWITCH_ON_DISABLED: u16 = 1 << 6;
/// Statusword bit 7: warning.
pub const SW_WARNING: u16 = 1 << 7;
/// Statusword bit 9: remote (the controlword is obeyed).
pub const SW_REMOTE: u16 = 1 << 9;
/// Statusword bit 10: target reached.
pub const SW_TARGET_REACHED: u16 = 1 << 10;
/// Statusword bit 11: internal limit active.
pub const SW_INTERNAL_LIMIT: u16 = 1 << 11;
/// Statusword bit 12 in cyclic synchronous position mode: the drive follows the target.
pub const SW_CSP_FOLLOWS_TARGET: u16 = 1 << 12;
/// Statusword bit 13 in cyclic synchronous position mode: following error (the drive's own
/// window 0x6065 and timeout 0x6066).
pub const SW_CSP_FOLLOWING_ERROR: u16 = 1 << 13;

/// The bits that tell states apart when the quick-stop bit does not matter.
const MASK_4F: u16 = 0x004F;
/// The bits that tell states apart with the quick-stop bit.
const MASK_6F: u16 = 0x006F;

impl DriveState {
    /// The profile's table: each state's mask and value. The first match is the state.
    pub const TABLE: [(u16, u16, DriveState); 8] = [
        (MASK_4F, 0x0000, DriveState::NotReadyToSwitchOn),
        (MASK_4F, 0x0040, DriveState::SwitchOnDisabled),
        (MASK_6F, 0x0021, DriveState::ReadyToSwitchOn),
        (MASK_6F, 0x0023, DriveState::SwitchedOn),
        (MASK_6F, 0x0027, DriveState::OperationEnabled),
        (MASK_6F, 0x0007, DriveState::QuickStopActive),
        (MASK_4F, 0x000F, DriveState::FaultReactionActive),
        (MASK_4F, 0x0008, DriveState::Fault),
    ];

    /// Decodes a statusword (0x6041). `None` for a bit pattern the profile does not define (a
    /// drive reporting one is not trusted: the master treats it as having left its state).
    pub fn from_statusword(statusword: u16) -> Option<Self> {
        Self::TABLE
            .iter()
            .find(|(mask, value, _)| statusword & mask == *value)
            .map(|&(_, _, s)| s)
    }

    /// The statusword bits 0-6 of this state as a drive reports it (the don't-care bits 0; bit 4,
    /// voltage enabled, set where the power stage is on).
    pub fn statusword_bits(self) -> u16 {
        let (_, value, _) = Self::TABLE[self as usize];
        let voltage = matches!(
            self,
            DriveState::SwitchedOn | DriveState::OperationEnabled | DriveState::QuickStopActive
        );
        // Quick stop bit 5 is 1 outside quick stop where the table leaves it free.
        let qs = match self {
            DriveState::SwitchOnDisabled | DriveState::Fault | DriveState::NotReadyToSwitchOn => {
                SW_QUICK_STOP
            }
            _ => 0,
        };
        value | qs | if voltage { SW_VOLTAGE_ENABLED } else { 0 }
    }

    /// Whether the power stage is on (the drive holds torque under its own control).
    pub fn powered(self) -> bool {
        matches!(
            self,
            DriveState::OperationEnabled
                | DriveState::QuickStopActive
                | DriveState::FaultReactionActive
        )
    }
}

/// Controlword bit 0: switch on.
pub const CW_SWITCH_ON: u16 = 1 << 0;
/// Controlword bit 1: enable voltage.
pub const CW_ENABLE_VOLTAGE: u16 = 1 << 1;
/// Controlword bit 2: quick stop (0 = quick stop).
pub const CW_QUICK_STOP: u16 = 1 << 2;
/// Controlword bit 3: enable operation.
pub const CW_ENABLE_OPERATION: u16 = 1 << 3;
/// Controlword bit 7: fault reset (acts on its rising edge).
pub const CW_FAULT_RESET: u16 = 1 << 7;
/// Controlword bit 8: halt.
pub const CW_HALT: u16 = 1 << 8;

/// The controlword's device-control commands (bits 0-3; fault reset is an edge on bit 7, see
/// [`fault_reset_edge`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Shutdown (`0xxx x110`, 0x0006): transitions 2, 6, 8.
    Shutdown,
    /// Switch on, also disable operation (`0xxx 0111`, 0x0007): transitions 3, 5.
    SwitchOn,
    /// Enable operation, also switch on + enable operation (`0xxx 1111`, 0x000F): 3+4, 4, 16.
    EnableOperation,
    /// Disable voltage (`0xxx xx0x`, 0x0000): transitions 7, 9, 10, 12.
    DisableVoltage,
    /// Quick stop (`0xxx x01x`, 0x0002): transitions 7, 10, 11.
    QuickStop,
}

impl Command {
    /// The controlword that sends this command (bit 7 clear).
    pub const fn controlword(self) -> u16 {
        match self {
            Command::Shutdown => CW_ENABLE_VOLTAGE | CW_QUICK_STOP,
            Command::SwitchOn => CW_SWITCH_ON | CW_ENABLE_VOLTAGE | CW_QUICK_STOP,
            Command::EnableOperation => {
                CW_SWITCH_ON | CW_ENABLE_VOLTAGE | CW_QUICK_STOP | CW_ENABLE_OPERATION
            }
            Command::DisableVoltage => 0,
            Command::QuickStop => CW_ENABLE_VOLTAGE,
        }
    }

    /// Decodes the command of a controlword, bits 0-3 as the profile's table reads them (bit 1
    /// clear: disable voltage, whatever else; bit 2 clear: quick stop; then bits 0 and 3).
    pub fn from_controlword(controlword: u16) -> Self {
        if controlword & CW_ENABLE_VOLTAGE == 0 {
            Command::DisableVoltage
        } else if controlword & CW_QUICK_STOP == 0 {
            Command::QuickStop
        } else if controlword & CW_SWITCH_ON == 0 {
            Command::Shutdown
        } else if controlword & CW_ENABLE_OPERATION == 0 {
            Command::SwitchOn
        } else {
            Command::EnableOperation
        }
    }
}

/// Whether bit 7 (fault reset) rises from `previous` to `controlword`: the only thing that
/// resets a fault (a controlword holding bit 7 set resets nothing more).
pub fn fault_reset_edge(previous: u16, controlword: u16) -> bool {
    previous & CW_FAULT_RESET == 0 && controlword & CW_FAULT_RESET != 0
}

/// A transition of the state diagram: its number (2-16 as in the profile) and the state it
/// leads to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    /// The profile's transition number.
    pub number: u8,
    /// The state it leads to.
    pub to: DriveState,
}

/// The commanded transition from `state` (transitions 2-12, 15, 16; 13 and 14 are the drive's
/// own, on a fault). `fault_reset` is a rising edge of bit 7 this cycle; `quick_stop_stays` is
/// the quick stop option code 0x605A being 5-8 (stay in Quick stop active, so that enable
/// operation returns: transition 16), else (0-3) the drive goes to Switch on disabled when
/// stopped (transition 12, automatic: [`quick_stop_done`]). `None`: the command changes nothing.
pub fn commanded(
    state: DriveState,
    command: Command,
    fault_reset: bool,
    quick_stop_stays: bool,
) -> Option<Transition> {
    use Command as C;
    use DriveState as S;
    let t = |number, to| Some(Transition { number, to });
    match (state, command) {
        (S::Fault, _) if fault_reset => t(15, S::SwitchOnDisabled),
        (S::SwitchOnDisabled, C::Shutdown) => t(2, S::ReadyToSwitchOn),
        (S::ReadyToSwitchOn, C::SwitchOn | C::EnableOperation) => t(3, S::SwitchedOn),
        (S::SwitchedOn, C::EnableOperation) => t(4, S::OperationEnabled),
        (S::OperationEnabled, C::SwitchOn) => t(5, S::SwitchedOn),
        (S::SwitchedOn, C::Shutdown) => t(6, S::ReadyToSwitchOn),
        (S::ReadyToSwitchOn, C::DisableVoltage | C::QuickStop) => t(7, S::SwitchOnDisabled),
        (S::OperationEnabled, C::Shutdown) => t(8, S::ReadyToSwitchOn),
        (S::OperationEnabled, C::DisableVoltage) => t(9, S::SwitchOnDisabled),
        (S::SwitchedOn, C::DisableVoltage | C::QuickStop) => t(10, S::SwitchOnDisabled),
        (S::OperationEnabled, C::QuickStop) => t(11, S::QuickStopActive),
        (S::QuickStopActive, C::DisableVoltage) => t(12, S::SwitchOnDisabled),
        (S::QuickStopActive, C::EnableOperation) if quick_stop_stays => t(16, S::OperationEnabled),
        _ => None,
    }
}

/// Transition 12 when the quick stop has brought the drive to rest and the option code is 0-3.
pub const fn quick_stop_done() -> Transition {
    Transition {
        number: 12,
        to: DriveState::SwitchOnDisabled,
    }
}

/// Transition 13: a fault, from any state, to Fault reaction active (14 follows, automatic).
pub const fn fault_occurred() -> Transition {
    Transition {
        number: 13,
        to: DriveState::FaultReactionActive,
    }
}

/// Transition 14: the fault reaction completed.
pub const fn fault_reaction_done() -> Transition {
    Transition {
        number: 14,
        to: DriveState::Fault,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_state_reports_bits_that_decode_to_it() {
        for &(_, _, s) in DriveState::TABLE.iter() {
            assert_eq!(DriveState::from_statusword(s.statusword_bits()), Some(s));
            assert_eq!(DriveState::TABLE[s as usize].2, s);
        }
    }

    #[test]
    fn commands_decode_from_their_own_controlwords() {
        for c in [
            Command::Shutdown,
            Command::SwitchOn,
            Command::EnableOperation,
            Command::DisableVoltage,
            Command::QuickStop,
        ] {
            assert_eq!(Command::from_controlword(c.controlword()), c);
            assert_eq!(
                Command::from_controlword(c.controlword() | CW_FAULT_RESET),
                c
            );
        }
    }
}
