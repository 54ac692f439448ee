//! The process image of the six drives, mapped to the core's drive layer: each drive's output
//! bytes are the core's `RxPdo::encode`, its input bytes the core's `TxPdo::decode` (the
//! mapping of `mapping.rs` puts the objects in the images' order), and which drives' inputs
//! count this cycle follows from the working counter and the drives' EtherCAT states.
//!
//! A drive whose inputs do not count is passed to `Master::receive` as `None`, as the CANopen
//! backend passes a drive whose TPDOs did not come: the master extrapolates its target for
//! `max_missed_cycles` cycles, then reports `NoResponse` (0x8130), which reaches the supervisor
//! as a drive fault.

use stewart_core::cia402::pdo::{RX_BYTES, TX_BYTES};
use stewart_core::cia402::{RxPdo, TxPdo};

use super::error::{EthercatError, Result};

/// Working counter one drive adds to the group's logical read-write (LRW) when it exchanges
/// both images: 1 for its inputs read, 2 for its outputs written.
pub const WKC_PER_DRIVE: u16 = 3;
/// Working counter of a cycle in which all six drives exchanged their images.
pub const EXPECTED_WKC: u16 = 6 * WKC_PER_DRIVE;

/// Refuses a drive whose process image, as the SubDevice reports it after mapping, is not the
/// core's images' size (a mapping the drive changed or refused in part).
pub fn check_sizes(leg: usize, outputs: usize, inputs: usize) -> Result<()> {
    if outputs == RX_BYTES && inputs == TX_BYTES {
        Ok(())
    } else {
        Err(EthercatError::ImageSize {
            leg,
            outputs: (outputs, RX_BYTES),
            inputs: (inputs, TX_BYTES),
        })
    }
}

/// Which drives' inputs are this cycle's. `working_counter` is the cycle's (`None`: the frame
/// was lost or timed out), `in_op[i]` whether drive `i` reported OP in the same exchange.
///
/// - A lost frame: none.
/// - The full count ([`EXPECTED_WKC`]): every drive in OP.
/// - Less: the drives in OP, if the shortfall is no more than the drives out of OP could have
///   cost ([`WKC_PER_DRIVE`] each); else none (a drive in OP failed to exchange, and which one
///   cannot be told).
/// - More: none (a device that should not be there answered).
pub fn valid_inputs(working_counter: Option<u16>, in_op: &[bool; 6]) -> [bool; 6] {
    let Some(wkc) = working_counter else {
        return [false; 6];
    };
    let out_of_op = in_op.iter().filter(|op| !**op).count() as u16;
    let explained = wkc <= EXPECTED_WKC && EXPECTED_WKC - wkc <= out_of_op * WKC_PER_DRIVE;
    core::array::from_fn(|i| explained && in_op[i])
}

/// A drive's TxPDO from its input bytes, if they count this cycle and have the image's size.
pub fn decode_input(bytes: &[u8], valid: bool) -> Option<TxPdo> {
    let image: &[u8; TX_BYTES] = bytes.try_into().ok()?;
    valid.then(|| TxPdo::decode(image))
}

/// Writes a drive's RxPDO into its output bytes; false (nothing written) if they are not the
/// image's size.
pub fn encode_output(rx: &RxPdo, bytes: &mut [u8]) -> bool {
    match <&mut [u8; RX_BYTES]>::try_from(bytes) {
        Ok(image) => {
            *image = rx.encode();
            true
        }
        Err(_) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_working_counter_and_the_states_say_whose_inputs_count() {
        let all = [true; 6];
        assert_eq!(valid_inputs(Some(18), &all), [true; 6]);
        assert_eq!(valid_inputs(None, &all), [false; 6]);
        // One drive short with every drive in OP: which one cannot be told.
        assert_eq!(valid_inputs(Some(15), &all), [false; 6]);
        assert_eq!(valid_inputs(Some(17), &all), [false; 6]);
        assert_eq!(valid_inputs(Some(19), &all), [false; 6]);
        // Drive 4 left OP (SAFE-OP: its outputs no longer written, or nothing at all).
        let mut four_out = all;
        four_out[3] = false;
        let others = [true, true, true, false, true, true];
        assert_eq!(valid_inputs(Some(15), &four_out), others);
        assert_eq!(valid_inputs(Some(16), &four_out), others);
        assert_eq!(valid_inputs(Some(18), &four_out), others);
        // More missing than drive 4 explains.
        assert_eq!(valid_inputs(Some(14), &four_out), [false; 6]);
        assert_eq!(valid_inputs(Some(0), &[false; 6]), [false; 6]);
    }

    #[test]
    fn the_images_bytes_are_the_cores_layout() {
        let tx = TxPdo {
            statusword: 0x1237,
            modes_display: 8,
            position_actual: -5_242_880,
            velocity_actual: 104_858,
            current_actual: -250,
            torque_actual: 300,
            following_error: -12,
            error_code: 0x2310,
        };
        // Bytes written out by hand, little-endian, in the mapping's order.
        let mut bytes = vec![0x37, 0x12, 0x08];
        bytes.extend_from_slice(&[0x00, 0x00, 0xB0, 0xFF]); // -5 242 880
        bytes.extend_from_slice(&[0x9A, 0x99, 0x01, 0x00]); // 104 858
        bytes.extend_from_slice(&[0x06, 0xFF, 0x2C, 0x01]); // -250, 300
        bytes.extend_from_slice(&[0xF4, 0xFF, 0xFF, 0xFF, 0x10, 0x23]); // -12, 0x2310
        assert_eq!(decode_input(&bytes, true), Some(tx));
        assert_eq!(decode_input(&bytes, false), None);
        assert_eq!(decode_input(&bytes[..20], true), None);

        let rx = RxPdo {
            controlword: 0x000F,
            target_position: 104_858,
            velocity_offset: -1,
            modes_of_operation: 8,
        };
        let mut out = [0xAAu8; RX_BYTES];
        assert!(encode_output(&rx, &mut out));
        assert_eq!(
            out,
            [0x0F, 0x00, 0x9A, 0x99, 0x01, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0x08]
        );
        let mut short = [0u8; RX_BYTES - 1];
        assert!(!encode_output(&rx, &mut short));
        assert_eq!(short, [0u8; RX_BYTES - 1]);
    }

    #[test]
    fn image_sizes_other_than_the_cores_are_refused_naming_the_leg() {
        check_sizes(1, RX_BYTES, TX_BYTES).unwrap();
        let e = check_sizes(6, 6, TX_BYTES).unwrap_err().to_string();
        assert!(e.contains("leg 6") && e.contains("6 output"), "{e}");
        assert!(check_sizes(2, RX_BYTES, 10).is_err());
    }
}
