//! What the backend reads from each drive by SDO before mapping it, and the checks on it: a
//! CiA 402 device (0x1000), cyclic synchronous position supported (0x6502 bit 7), and the
//! motors' rated current 0x6075 (mA), the per-mille scale of current actual 0x6078, the same on
//! all six unless the operator gives it.

use super::error::{EthercatError, Result};

/// 0x1000 device type (UNSIGNED32; the low 16 bits are the device profile number).
pub const DEVICE_TYPE: u16 = 0x1000;
/// The CiA 402 profile number in the low 16 bits of 0x1000.
pub const PROFILE_402: u32 = 402;
/// Bit 7 of 0x6502 supported drive modes: cyclic synchronous position.
pub const SUPPORTS_CSP: u32 = 1 << 7;

/// One drive's answers: 0x1000, 0x6502 and 0x6075 (mA).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriveInfo {
    /// 0x1000 device type.
    pub device_type: u32,
    /// 0x6502 supported drive modes.
    pub supported_modes: u32,
    /// 0x6075 motor rated current, mA.
    pub rated_current_ma: u32,
}

/// Refuses a drive that is not a CiA 402 drive with cyclic synchronous position mode.
pub fn check_drive(leg: usize, info: &DriveInfo) -> Result<()> {
    if info.device_type & 0xFFFF != PROFILE_402 {
        return Err(EthercatError::NotACspDrive {
            leg,
            why: format!(
                "device type 0x1000 = {:#010x}: its profile (low 16 bits) is not 402",
                info.device_type
            ),
        });
    }
    if info.supported_modes & SUPPORTS_CSP == 0 {
        return Err(EthercatError::NotACspDrive {
            leg,
            why: format!(
                "supported drive modes 0x6502 = {:#010x}: no cyclic synchronous position (bit 7)",
                info.supported_modes
            ),
        });
    }
    Ok(())
}

/// The rated current the units take, A: `given` (the operator's, A) when there is one, else
/// the drives' 0x6075, which must then be the same on all six and nonzero.
pub fn rated_current_a(infos: &[DriveInfo; 6], given: Option<f64>) -> Result<f64> {
    if let Some(a) = given {
        return if a.is_finite() && a > 0.0 {
            Ok(a)
        } else {
            Err(EthercatError::InvalidSetting {
                what: "--rated-current",
                value: a.to_string(),
                rule: "must be finite and > 0 (A)",
            })
        };
    }
    let first = infos[0].rated_current_ma;
    if let Some(leg) = infos.iter().position(|d| d.rated_current_ma != first) {
        return Err(EthercatError::NotACspDrive {
            leg: leg + 1,
            why: format!(
                "rated current 0x6075 = {} mA, leg 1's is {first} mA: give --rated-current",
                infos[leg].rated_current_ma
            ),
        });
    }
    if first == 0 {
        return Err(EthercatError::NotACspDrive {
            leg: 1,
            why: "rated current 0x6075 = 0 mA: give --rated-current".into(),
        });
    }
    Ok(first as f64 / 1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: DriveInfo = DriveInfo {
        device_type: 0x0002_0192, // servo drive, profile 402
        supported_modes: 0x0000_03ED,
        rated_current_ma: 10_000,
    };

    #[test]
    fn a_csp_drive_passes_and_others_are_refused_by_name() {
        check_drive(1, &GOOD).unwrap();
        let io = DriveInfo {
            device_type: 0x0000_0191, // 401: an I/O module
            ..GOOD
        };
        let e = check_drive(3, &io).unwrap_err().to_string();
        assert!(e.contains("leg 3") && e.contains("0x1000"), "{e}");
        let no_csp = DriveInfo {
            supported_modes: 0x0000_036D, // bit 7 clear
            ..GOOD
        };
        let e = check_drive(2, &no_csp).unwrap_err().to_string();
        assert!(e.contains("0x6502") && e.contains("bit 7"), "{e}");
    }

    #[test]
    fn the_rated_current_is_the_drives_when_they_agree_or_the_operators() {
        let mut six = [GOOD; 6];
        assert_eq!(rated_current_a(&six, None).unwrap(), 10.0);
        six[4].rated_current_ma = 8_000;
        let e = rated_current_a(&six, None).unwrap_err().to_string();
        assert!(e.contains("leg 5") && e.contains("8000 mA"), "{e}");
        assert_eq!(rated_current_a(&six, Some(9.5)).unwrap(), 9.5);
        for bad in [0.0, -1.0, f64::NAN] {
            assert!(rated_current_a(&six, Some(bad)).is_err());
        }
        let zero = [DriveInfo {
            rated_current_ma: 0,
            ..GOOD
        }; 6];
        assert!(rated_current_a(&zero, None).is_err());
    }
}
