//! The drive layer: six servo drives with the CiA 402 profile (CiA 402 / IEC 61800-7-201) in
//! cyclic synchronous position mode, between the supervised controller and a bus (CANopen,
//! EtherCAT: not here). `no_std`, allocation-free per cycle, except the simulated drive.
//!
//! - [`state`]: statusword 0x6041 decoding, controlword 0x6040 commands, the state diagram;
//! - [`od`]: the object dictionary entries used;
//! - [`units`]: counts and per mille <-> m, m/s, A (platform file and drive ratings, offsets);
//! - [`pdo`]: the cyclic process images and their byte layout on the wire;
//! - [`master`]: bring-up to Operation enabled, holding, checks, fault reports, quick stop;
//! - `sim_drive` (feature `sim`): a simulated CiA 402 drive on the plant's drive.
//!
//! See `docs/machine.md`.

pub mod master;
pub mod od;
pub mod pdo;
#[cfg(feature = "sim")]
pub mod sim_drive;
pub mod state;
pub mod units;

pub use master::{DriveFaultReport, FaultKind, Master, MasterParams, MasterState, Measured};
pub use pdo::{RxPdo, TxPdo};
pub use state::{Command, DriveState};
pub use units::{CurrentSource, Units, UnitsParams};
