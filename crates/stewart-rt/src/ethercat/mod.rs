//! The EtherCAT backend (cargo feature `ethercat`): six CiA 402 drives in cyclic synchronous
//! position mode on `ethercrab`, driven by the core's drive layer (`stewart_core::cia402`: the
//! master, its state machine handling, units and process images) and the supervised controller.
//! See docs/machine.md, "EtherCAT".
//!
//! - [`mapping`]: the SDO writes of one drive's PDO mapping (0x1600, 0x1A00, 0x1C12, 0x1C13)
//!   and its mode (0x6060 = 8), in order;
//! - [`device`]: what is read from each drive first (0x1000, 0x6502, 0x6075) and its checks;
//! - [`timing`]: distributed clocks from the controller's period (SYNC0, shift, start);
//! - [`image`]: the process image <-> the core's PDO images, and whose inputs count this
//!   cycle (working counter, EtherCAT states);
//! - [`cycle`]: one cycle without the bus: master, supervised controller, master;
//! - [`bus`]: the wire (ethercrab): bring-up, the cycle at the period, shutdown;
//! - [`machine`]: `stewart-rt --ethercat`: the cycle built from the command line, the report;
//! - [`error`]: the backend's error type.
//!
//! Everything but `bus` is pure and unit-tested without hardware.

pub mod bus;
pub mod cycle;
pub mod device;
pub mod error;
pub mod image;
pub mod machine;
pub mod mapping;
pub mod timing;
