//! The object dictionary entries of the drive layer (CiA 402 / IEC 61800-7-201 and CiA 301),
//! with their data types' sizes: what the process images map and what a bus layer reads or
//! writes by SDO.

/// An object dictionary entry: index, subindex and size in bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// Object index.
    pub index: u16,
    /// Subindex.
    pub subindex: u8,
    /// Size, bits.
    pub bits: u8,
}

impl Entry {
    /// The 32-bit value a PDO mapping parameter (0x1600.., 0x1A00..) holds for this entry:
    /// `index << 16 | subindex << 8 | bits`.
    pub const fn mapping(self) -> u32 {
        (self.index as u32) << 16 | (self.subindex as u32) << 8 | self.bits as u32
    }
}

const fn entry(index: u16, bits: u8) -> Entry {
    Entry {
        index,
        subindex: 0,
        bits,
    }
}

/// 0x1018 identity object (CiA 301; subindices 1-4: vendor, product, revision, serial).
pub const IDENTITY: u16 = 0x1018;
/// 0x603F error code, UNSIGNED16 (CiA 402 / CiA 301 emergency error codes).
pub const ERROR_CODE: Entry = entry(0x603F, 16);
/// 0x6040 controlword, UNSIGNED16.
pub const CONTROLWORD: Entry = entry(0x6040, 16);
/// 0x6041 statusword, UNSIGNED16.
pub const STATUSWORD: Entry = entry(0x6041, 16);
/// 0x605A quick stop option code, INTEGER16.
pub const QUICK_STOP_OPTION_CODE: Entry = entry(0x605A, 16);
/// 0x6060 modes of operation, INTEGER8.
pub const MODES_OF_OPERATION: Entry = entry(0x6060, 8);
/// 0x6061 modes of operation display, INTEGER8.
pub const MODES_OF_OPERATION_DISPLAY: Entry = entry(0x6061, 8);
/// 0x6064 position actual value, INTEGER32, position units.
pub const POSITION_ACTUAL: Entry = entry(0x6064, 32);
/// 0x6065 following error window, UNSIGNED32, position units.
pub const FOLLOWING_ERROR_WINDOW: Entry = entry(0x6065, 32);
/// 0x6066 following error time out, UNSIGNED16, ms.
pub const FOLLOWING_ERROR_TIMEOUT: Entry = entry(0x6066, 16);
/// 0x606C velocity actual value, INTEGER32, velocity units.
pub const VELOCITY_ACTUAL: Entry = entry(0x606C, 32);
/// 0x6075 motor rated current, UNSIGNED32, mA.
pub const MOTOR_RATED_CURRENT: Entry = entry(0x6075, 32);
/// 0x6076 motor rated torque, UNSIGNED32, mN m.
pub const MOTOR_RATED_TORQUE: Entry = entry(0x6076, 32);
/// 0x6077 torque actual value, INTEGER16, per mille of the rated torque.
pub const TORQUE_ACTUAL: Entry = entry(0x6077, 16);
/// 0x6078 current actual value, INTEGER16, per mille of the rated current.
pub const CURRENT_ACTUAL: Entry = entry(0x6078, 16);
/// 0x607A target position, INTEGER32, position units.
pub const TARGET_POSITION: Entry = entry(0x607A, 32);
/// 0x6085 quick stop deceleration, UNSIGNED32, acceleration units.
pub const QUICK_STOP_DECELERATION: Entry = entry(0x6085, 32);
/// 0x60B1 velocity offset, INTEGER32, velocity units (the velocity feedforward in CSP).
pub const VELOCITY_OFFSET: Entry = entry(0x60B1, 32);
/// 0x60F4 following error actual value, INTEGER32, position units.
pub const FOLLOWING_ERROR_ACTUAL: Entry = entry(0x60F4, 32);
/// 0x6502 supported drive modes, UNSIGNED32 (bit 7: cyclic synchronous position).
pub const SUPPORTED_DRIVE_MODES: Entry = entry(0x6502, 32);

/// Modes of operation value of cyclic synchronous position mode.
pub const MODE_CSP: i8 = 8;
/// The error code 0x603F of a following error (CiA 402: 0x8611).
pub const ERROR_FOLLOWING: u16 = 0x8611;
