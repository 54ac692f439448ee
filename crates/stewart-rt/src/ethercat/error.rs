//! The EtherCAT backend's one error type: what went wrong on the bus or with a drive's
//! configuration, naming the drive (leg, 1-based) and the object where there is one.

use std::fmt;

/// An error of the EtherCAT backend. Faults during the cycle are not errors: they reach the
/// core's master as missing process images and from it the supervisor as drive faults.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum EthercatError {
    /// A setting out of range (the period, a flag's value), with the rule it breaks.
    InvalidSetting {
        /// The setting's name.
        what: &'static str,
        /// What was given.
        value: String,
        /// The rule.
        rule: &'static str,
    },
    /// The bus has another number of SubDevices than the six drives.
    SubDeviceCount {
        /// SubDevices found.
        found: usize,
    },
    /// A drive is not a CiA 402 drive in cyclic synchronous position mode, or its values
    /// disagree with the others' (the rated current).
    NotACspDrive {
        /// Leg, 1-based.
        leg: usize,
        /// Why.
        why: String,
    },
    /// An SDO read or write was refused (an abort, a timeout).
    Sdo {
        /// Leg, 1-based.
        leg: usize,
        /// Object index.
        index: u16,
        /// Subindex.
        subindex: u8,
        /// What ethercrab reported.
        cause: String,
    },
    /// A drive's process image after mapping does not have the core's image sizes.
    ImageSize {
        /// Leg, 1-based.
        leg: usize,
        /// Output (RxPDO) bytes found and expected.
        outputs: (usize, usize),
        /// Input (TxPDO) bytes found and expected.
        inputs: (usize, usize),
    },
    /// The bus itself: the network interface, a state transition, distributed clocks.
    Bus {
        /// The step that failed.
        step: &'static str,
        /// What ethercrab (or the system) reported.
        cause: String,
    },
    /// The core refused a value (units, master or controller settings).
    Core(String),
}

impl fmt::Display for EthercatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidSetting { what, value, rule } => write!(f, "{what}: {value} {rule}"),
            Self::SubDeviceCount { found } => write!(
                f,
                "the bus has {found} SubDevices: expected the six drives (leg 1 first, in ring order)"
            ),
            Self::NotACspDrive { leg, why } => write!(f, "leg {leg}: {why}"),
            Self::Sdo {
                leg,
                index,
                subindex,
                cause,
            } => write!(f, "leg {leg}: SDO {index:#06x}:{subindex} refused: {cause}"),
            Self::ImageSize {
                leg,
                outputs,
                inputs,
            } => write!(
                f,
                "leg {leg}: process image of {} output and {} input bytes after mapping, expected {} and {}",
                outputs.0, inputs.0, outputs.1, inputs.1
            ),
            Self::Bus { step, cause } => write!(f, "{step}: {cause}"),
            Self::Core(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for EthercatError {}

impl From<stewart_core::Error> for EthercatError {
    fn from(e: stewart_core::Error) -> Self {
        Self::Core(e.to_string())
    }
}

/// The backend's results.
pub type Result<T> = std::result::Result<T, EthercatError>;
