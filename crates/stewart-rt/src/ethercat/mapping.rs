//! The PDO mapping of one drive, written by SDO (CoE) in PRE-OP, as a list of writes in the
//! order they must go: the core's process images (`cia402::pdo`) mapped whole, one RxPDO
//! (0x1600) and one TxPDO (0x1A00), assigned to the sync managers 2 (outputs, 0x1C12) and 3
//! (inputs, 0x1C13), then cyclic synchronous position mode 0x6060 = 8.
//!
//! The order follows ETG.1020 and CiA 402 on EtherCAT: first both assignments are cleared
//! (subindex 0 = 0: a mapping object cannot change while assigned), then each mapping object
//! is cleared, its entries written, and its count set; then each assignment gets its one
//! object and its count. A drive that refuses an entry answers the write with an SDO abort,
//! which names the object.
//!
//! The entries are the core's `RX_MAPPING` (controlword 0x6040, target position 0x607A,
//! velocity offset 0x60B1, modes of operation 0x6060: 11 bytes) and `TX_MAPPING` (statusword
//! 0x6041, modes display 0x6061, position actual 0x6064, velocity actual 0x606C, current actual
//! 0x6078, torque actual 0x6077, following error 0x60F4, error code 0x603F: 21 bytes), so the
//! image's bytes are exactly `RxPdo::encode` / `TxPdo::decode`'s.

use stewart_core::cia402::od::{self, Entry};
use stewart_core::cia402::pdo::{RX_MAPPING, TX_MAPPING};

/// The RxPDO mapping object (outputs, master to drive).
pub const RX_PDO: u16 = 0x1600;
/// The TxPDO mapping object (inputs, drive to master).
pub const TX_PDO: u16 = 0x1A00;
/// Sync manager 2 PDO assignment (outputs).
pub const SM2_ASSIGN: u16 = 0x1C12;
/// Sync manager 3 PDO assignment (inputs).
pub const SM3_ASSIGN: u16 = 0x1C13;

/// A value written by SDO, with its CoE data type's size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SdoValue {
    /// UNSIGNED8 (the counts at subindex 0).
    U8(u8),
    /// UNSIGNED16 (an assigned PDO's index).
    U16(u16),
    /// UNSIGNED32 (a mapping entry: `index << 16 | subindex << 8 | bits`).
    U32(u32),
    /// INTEGER8 (modes of operation).
    I8(i8),
}

/// One SDO write: object, subindex, value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SdoWrite {
    /// Object index.
    pub index: u16,
    /// Subindex.
    pub subindex: u8,
    /// The value.
    pub value: SdoValue,
}

const fn write(index: u16, subindex: u8, value: SdoValue) -> SdoWrite {
    SdoWrite {
        index,
        subindex,
        value,
    }
}

/// Writes into `out` from `*at` on: the mapping object `pdo` cleared, its `entries`, its count.
fn map_into(out: &mut [SdoWrite], at: &mut usize, pdo: u16, entries: &[Entry]) {
    out[*at] = write(pdo, 0, SdoValue::U8(0));
    *at += 1;
    for (k, e) in entries.iter().enumerate() {
        out[*at] = write(pdo, k as u8 + 1, SdoValue::U32(e.mapping()));
        *at += 1;
    }
    out[*at] = write(pdo, 0, SdoValue::U8(entries.len() as u8));
    *at += 1;
}

/// Number of writes in [`configuration_writes`].
pub const WRITES: usize = 2 + (RX_MAPPING.len() + 2) + (TX_MAPPING.len() + 2) + 4 + 1;

/// Every SDO write of one drive's configuration, in order (the same for all six drives).
pub fn configuration_writes() -> [SdoWrite; WRITES] {
    let mut out = [write(0, 0, SdoValue::U8(0)); WRITES];
    let at = &mut 0;
    for assign in [SM2_ASSIGN, SM3_ASSIGN] {
        out[*at] = write(assign, 0, SdoValue::U8(0));
        *at += 1;
    }
    map_into(&mut out, at, RX_PDO, &RX_MAPPING);
    map_into(&mut out, at, TX_PDO, &TX_MAPPING);
    for (assign, pdo) in [(SM2_ASSIGN, RX_PDO), (SM3_ASSIGN, TX_PDO)] {
        out[*at] = write(assign, 1, SdoValue::U16(pdo));
        out[*at + 1] = write(assign, 0, SdoValue::U8(1));
        *at += 2;
    }
    out[*at] = write(
        od::MODES_OF_OPERATION.index,
        od::MODES_OF_OPERATION.subindex,
        SdoValue::I8(od::MODE_CSP),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use stewart_core::cia402::pdo::{RX_BYTES, TX_BYTES};
    use SdoValue::{I8, U16, U32, U8};

    #[test]
    fn the_writes_are_the_profiles_mapping_in_the_order_the_objects_allow() {
        let w = configuration_writes();
        let got: Vec<(u16, u8, SdoValue)> =
            w.iter().map(|w| (w.index, w.subindex, w.value)).collect();
        // Written out by hand from ETG.1020 and the core's images (not from RX/TX_MAPPING).
        let expected = vec![
            (0x1C12, 0, U8(0)),
            (0x1C13, 0, U8(0)),
            (0x1600, 0, U8(0)),
            (0x1600, 1, U32(0x6040_0010)),
            (0x1600, 2, U32(0x607A_0020)),
            (0x1600, 3, U32(0x60B1_0020)),
            (0x1600, 4, U32(0x6060_0008)),
            (0x1600, 0, U8(4)),
            (0x1A00, 0, U8(0)),
            (0x1A00, 1, U32(0x6041_0010)),
            (0x1A00, 2, U32(0x6061_0008)),
            (0x1A00, 3, U32(0x6064_0020)),
            (0x1A00, 4, U32(0x606C_0020)),
            (0x1A00, 5, U32(0x6078_0010)),
            (0x1A00, 6, U32(0x6077_0010)),
            (0x1A00, 7, U32(0x60F4_0020)),
            (0x1A00, 8, U32(0x603F_0010)),
            (0x1A00, 0, U8(8)),
            (0x1C12, 1, U16(0x1600)),
            (0x1C12, 0, U8(1)),
            (0x1C13, 1, U16(0x1A00)),
            (0x1C13, 0, U8(1)),
            (0x6060, 0, I8(8)),
        ];
        assert_eq!(got, expected);
    }

    #[test]
    fn the_mapped_bits_fill_the_cores_images_and_no_object_is_written_while_assigned() {
        let w = configuration_writes();
        let bits = |pdo: u16| -> usize {
            w.iter()
                .filter(|w| w.index == pdo && w.subindex > 0)
                .map(|w| match w.value {
                    U32(v) => (v & 0xFF) as usize,
                    _ => panic!("a mapping entry is UNSIGNED32"),
                })
                .sum()
        };
        assert_eq!(bits(RX_PDO), 8 * RX_BYTES);
        assert_eq!(bits(TX_PDO), 8 * TX_BYTES);
        // A mapping object is changed only while its assignment's count is 0.
        for (assign, pdo) in [(SM2_ASSIGN, RX_PDO), (SM3_ASSIGN, TX_PDO)] {
            let mut assigned = true; // unknown at the start: treat as assigned
            for x in &w {
                if x.index == assign && x.subindex == 0 {
                    assigned = x.value != U8(0);
                }
                if x.index == pdo {
                    assert!(!assigned, "{pdo:#06x} written while assigned: {x:?}");
                }
            }
            assert!(assigned, "{assign:#06x} left unassigned");
        }
        // The mode is the last write, after the mapping.
        assert_eq!(w[WRITES - 1].value, I8(8));
    }
}
