//! The distributed clocks' timing from the controller's period: SYNC0 every period, the
//! process data frame sent half a period before each SYNC0 (its shift), SYNC0 started a while
//! after configuration so that every drive has it armed.

use std::time::Duration;

use super::error::{EthercatError, Result};

/// Shortest period accepted, s (EtherCAT drives' CSP cycles are 125 µs and up).
pub const MIN_PERIOD_S: f64 = 125e-6;
/// Longest period accepted, s (a drive's SYNC0 cycle time register holds up to 4.29 s, but CSP
/// drives interpolate over at most a few tens of ms).
pub const MAX_PERIOD_S: f64 = 0.1;

/// The DC configuration of the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DcTiming {
    /// SYNC0 period: the controller's period, whole nanoseconds.
    pub sync0_period: Duration,
    /// SYNC0's shift from the cycle's start: half a period.
    pub sync0_shift: Duration,
    /// Delay from configuration to the first SYNC0: 100 ms, or ten periods if longer.
    pub start_delay: Duration,
}

/// The timing for a controller period `period_s` (s): refused outside
/// [`MIN_PERIOD_S`]..=[`MAX_PERIOD_S`] or off a whole microsecond (DC registers count ns; a
/// period off the µs grid is a period mistyped).
pub fn dc_timing(period_s: f64) -> Result<DcTiming> {
    let bad = |rule| EthercatError::InvalidSetting {
        what: "period",
        value: format!("{period_s} s"),
        rule,
    };
    if !(period_s.is_finite() && (MIN_PERIOD_S..=MAX_PERIOD_S).contains(&period_s)) {
        return Err(bad("must be within 125 µs and 100 ms"));
    }
    let us = (period_s * 1e6).round();
    if (us - period_s * 1e6).abs() > 1e-6 {
        return Err(bad("must be a whole number of microseconds"));
    }
    let period = Duration::from_micros(us as u64);
    Ok(DcTiming {
        sync0_period: period,
        sync0_shift: period / 2,
        start_delay: (period * 10).max(Duration::from_millis(100)),
    })
}

/// A drive's deviation from the reference clock, ns, from its system time difference register
/// 0x092C: sign and magnitude (bit 31 set: the local copy of the system time is smaller), not
/// two's complement.
pub fn system_time_difference_ns(raw: u32) -> i32 {
    let magnitude = (raw & 0x7FFF_FFFF) as i32;
    if raw & 0x8000_0000 != 0 {
        -magnitude
    } else {
        magnitude
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sync0_runs_at_the_controllers_period_and_clock_deviations_read_signed() {
        let t = dc_timing(1e-3).unwrap();
        assert_eq!(t.sync0_period, Duration::from_micros(1000));
        assert_eq!(t.sync0_shift, Duration::from_micros(500));
        assert_eq!(t.start_delay, Duration::from_millis(100));
        let t = dc_timing(0.025).unwrap();
        assert_eq!(t.sync0_period.as_nanos(), 25_000_000);
        assert_eq!(t.start_delay, Duration::from_millis(250));
        assert_eq!(dc_timing(250e-6).unwrap().sync0_period.as_nanos(), 250_000);
        assert_eq!(system_time_difference_ns(250), 250);
        assert_eq!(system_time_difference_ns(0x8000_00FA), -250);
        assert_eq!(system_time_difference_ns(0xFFFF_FFFF), -0x7FFF_FFFF);
        for bad in [0.0, 100e-6, 0.2, f64::NAN, 1.0005e-3] {
            let e = dc_timing(bad).unwrap_err().to_string();
            assert!(e.starts_with("period"), "{bad}: {e}");
        }
    }
}
