//! The cyclic process images of one drive in cyclic synchronous position mode, as fixed-size
//! plain structs with their little-endian byte layout on the wire (CANopen and EtherCAT both
//! carry the objects little-endian, packed in mapping order).
//!
//! - RxPDO (master to drive, 11 bytes): controlword 0x6040, target position 0x607A, velocity
//!   offset 0x60B1 (the leg velocity command as feedforward), modes of operation 0x6060.
//! - TxPDO (drive to master, 21 bytes): statusword 0x6041, modes of operation display 0x6061,
//!   position actual 0x6064, velocity actual 0x606C, current actual 0x6078, torque actual
//!   0x6077, following error actual 0x60F4, error code 0x603F.
//!
//! A CANopen bus splits these over PDOs of at most 8 bytes each (RPDO1: controlword + target
//! position; the mode may be written once by SDO); an EtherCAT drive maps them in one image.
//! [`RX_MAPPING`] and [`TX_MAPPING`] list the entries in the order of the bytes here.

use super::od::{self, Entry};

/// Master to drive, one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RxPdo {
    /// 0x6040 controlword.
    pub controlword: u16,
    /// 0x607A target position, counts.
    pub target_position: i32,
    /// 0x60B1 velocity offset, counts/s.
    pub velocity_offset: i32,
    /// 0x6060 modes of operation (8: cyclic synchronous position).
    pub modes_of_operation: i8,
}

/// Drive to master, one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TxPdo {
    /// 0x6041 statusword.
    pub statusword: u16,
    /// 0x6061 modes of operation display.
    pub modes_display: i8,
    /// 0x6064 position actual value, counts.
    pub position_actual: i32,
    /// 0x606C velocity actual value, counts/s.
    pub velocity_actual: i32,
    /// 0x6078 current actual value, per mille of the rated current.
    pub current_actual: i16,
    /// 0x6077 torque actual value, per mille of the rated torque.
    pub torque_actual: i16,
    /// 0x60F4 following error actual value, counts.
    pub following_error: i32,
    /// 0x603F error code (0 when none).
    pub error_code: u16,
}

/// The RxPDO's entries in byte order.
pub const RX_MAPPING: [Entry; 4] = [
    od::CONTROLWORD,
    od::TARGET_POSITION,
    od::VELOCITY_OFFSET,
    od::MODES_OF_OPERATION,
];

/// The TxPDO's entries in byte order.
pub const TX_MAPPING: [Entry; 8] = [
    od::STATUSWORD,
    od::MODES_OF_OPERATION_DISPLAY,
    od::POSITION_ACTUAL,
    od::VELOCITY_ACTUAL,
    od::CURRENT_ACTUAL,
    od::TORQUE_ACTUAL,
    od::FOLLOWING_ERROR_ACTUAL,
    od::ERROR_CODE,
];

/// Bytes of an RxPDO on the wire.
pub const RX_BYTES: usize = 11;
/// Bytes of a TxPDO on the wire.
pub const TX_BYTES: usize = 21;

/// Copies `N` bytes from `bytes` at `*at` and moves `*at` on.
fn take<const N: usize>(bytes: &[u8], at: &mut usize) -> [u8; N] {
    let mut out = [0u8; N];
    out.copy_from_slice(&bytes[*at..*at + N]);
    *at += N;
    out
}

/// Writes `src` into `bytes` at `*at` and moves `*at` on.
fn put(bytes: &mut [u8], at: &mut usize, src: &[u8]) {
    bytes[*at..*at + src.len()].copy_from_slice(src);
    *at += src.len();
}

impl RxPdo {
    /// The image on the wire.
    pub fn encode(&self) -> [u8; RX_BYTES] {
        let mut b = [0u8; RX_BYTES];
        let at = &mut 0;
        put(&mut b, at, &self.controlword.to_le_bytes());
        put(&mut b, at, &self.target_position.to_le_bytes());
        put(&mut b, at, &self.velocity_offset.to_le_bytes());
        put(&mut b, at, &self.modes_of_operation.to_le_bytes());
        b
    }

    /// The image read from the wire.
    pub fn decode(b: &[u8; RX_BYTES]) -> Self {
        let at = &mut 0;
        Self {
            controlword: u16::from_le_bytes(take(b, at)),
            target_position: i32::from_le_bytes(take(b, at)),
            velocity_offset: i32::from_le_bytes(take(b, at)),
            modes_of_operation: i8::from_le_bytes(take(b, at)),
        }
    }
}

impl TxPdo {
    /// The image on the wire.
    pub fn encode(&self) -> [u8; TX_BYTES] {
        let mut b = [0u8; TX_BYTES];
        let at = &mut 0;
        put(&mut b, at, &self.statusword.to_le_bytes());
        put(&mut b, at, &self.modes_display.to_le_bytes());
        put(&mut b, at, &self.position_actual.to_le_bytes());
        put(&mut b, at, &self.velocity_actual.to_le_bytes());
        put(&mut b, at, &self.current_actual.to_le_bytes());
        put(&mut b, at, &self.torque_actual.to_le_bytes());
        put(&mut b, at, &self.following_error.to_le_bytes());
        put(&mut b, at, &self.error_code.to_le_bytes());
        b
    }

    /// The image read from the wire.
    pub fn decode(b: &[u8; TX_BYTES]) -> Self {
        let at = &mut 0;
        Self {
            statusword: u16::from_le_bytes(take(b, at)),
            modes_display: i8::from_le_bytes(take(b, at)),
            position_actual: i32::from_le_bytes(take(b, at)),
            velocity_actual: i32::from_le_bytes(take(b, at)),
            current_actual: i16::from_le_bytes(take(b, at)),
            torque_actual: i16::from_le_bytes(take(b, at)),
            following_error: i32::from_le_bytes(take(b, at)),
            error_code: u16::from_le_bytes(take(b, at)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mappings_fill_the_images_exactly() {
        let bits = |m: &[Entry]| m.iter().map(|e| e.bits as usize).sum::<usize>();
        assert_eq!(bits(&RX_MAPPING), 8 * RX_BYTES);
        assert_eq!(bits(&TX_MAPPING), 8 * TX_BYTES);
        assert_eq!(od::TARGET_POSITION.mapping(), 0x607A_0020);
    }
}
