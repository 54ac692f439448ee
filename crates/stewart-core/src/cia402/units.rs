//! The drives' units and the platform's: position counts (0x607A, 0x6064, 0x60F4), velocity
//! counts per second (0x606C, 0x60B1), per mille of the rated current (0x6078 over 0x6075) or of
//! the rated torque (0x6077 over 0x6076) <-> metres of leg length, m/s and amperes.
//!
//! A leg's length is `offset_m[i] + counts / counts_per_m`, with `counts_per_m` = encoder counts
//! per motor revolution over the screw lead (the platform file's `sensing.encoder_counts_per_rev`
//! and `actuator.lead`; the drives' factor group left at one count per position unit). The
//! offset is the length at count 0: what the machine file gives or a referencing step
//! measures. The rated current and torque are the drive's (read from 0x6075 and 0x6076 by SDO,
//! or given by the machine file), not the platform's: they are parameters here.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::pose::PerLeg;

/// What the drives report as the motor current.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CurrentSource {
    /// Current actual 0x6078, per mille of the motor rated current 0x6075 (given in A).
    Current {
        /// Motor rated current, A (0x6075 holds mA).
        rated_current_a: f64,
    },
    /// Torque actual 0x6077, per mille of the motor rated torque 0x6076 (given in N m), turned
    /// into a current by the platform's torque constant.
    Torque {
        /// Motor rated torque, N m (0x6076 holds mN m).
        rated_torque_nm: f64,
    },
}

/// The conversion's parameters: validated by [`Units::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitsParams {
    /// Encoder counts per motor revolution (the platform file's).
    pub counts_per_rev: u64,
    /// Screw lead, m per motor revolution (the platform file's).
    pub lead_m: f64,
    /// Torque constant, N m/A (the platform file's), for [`CurrentSource::Torque`].
    pub torque_constant_nm_a: f64,
    /// Where the current comes from, and its scale.
    pub current: CurrentSource,
    /// Each leg's length at position count 0, m.
    pub offset_m: [f64; 6],
}

impl UnitsParams {
    /// The platform's encoder and screw, the drives' current actual 0x6078 at `rated_current_a`,
    /// and offsets that put count 0 at the shortest leg (`legs.min_length`), as equation 27 does
    /// with the motor angle: set the machine's own offsets after.
    pub fn from_model(model: &Model, rated_current_a: f64) -> Self {
        Self {
            counts_per_rev: model.params.sensing.encoder_counts_per_rev,
            lead_m: model.params.actuator.lead,
            torque_constant_nm_a: model.params.actuator.torque_constant,
            current: CurrentSource::Current { rated_current_a },
            offset_m: [model.min_length_m; 6],
        }
    }
}

/// Validated conversions between the drives' units and SI. Never allocates or panics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Units {
    params: UnitsParams,
    counts_per_m: f64,
    amps_per_mille: f64,
}

impl Units {
    /// Refuses a zero count, a lead, rated current or torque constant not finite and > 0, or a
    /// non-finite offset, naming the field.
    pub fn new(params: UnitsParams) -> Result<Self> {
        let bad = |field, value, rule| Err(Error::InvalidParameter { field, value, rule });
        if params.counts_per_rev == 0 || params.counts_per_rev > (1 << 32) {
            return bad(
                "sensing.encoder_counts_per_rev",
                params.counts_per_rev as f64,
                "must be in [1, 2^32]",
            );
        }
        if !(params.lead_m.is_finite() && params.lead_m > 0.0) {
            return bad("actuator.lead", params.lead_m, "must be finite and > 0");
        }
        if !(params.torque_constant_nm_a.is_finite() && params.torque_constant_nm_a > 0.0) {
            return bad(
                "actuator.torque_constant",
                params.torque_constant_nm_a,
                "must be finite and > 0",
            );
        }
        let amps_per_mille = match params.current {
            CurrentSource::Current { rated_current_a } => {
                if !(rated_current_a.is_finite() && rated_current_a > 0.0) {
                    return bad(
                        "drives.rated_current",
                        rated_current_a,
                        "must be finite and > 0 (0x6075, A)",
                    );
                }
                rated_current_a / 1000.0
            }
            CurrentSource::Torque { rated_torque_nm } => {
                if !(rated_torque_nm.is_finite() && rated_torque_nm > 0.0) {
                    return bad(
                        "drives.rated_torque",
                        rated_torque_nm,
                        "must be finite and > 0 (0x6076, N m)",
                    );
                }
                rated_torque_nm / 1000.0 / params.torque_constant_nm_a
            }
        };
        for (i, &o) in params.offset_m.iter().enumerate() {
            if !o.is_finite() {
                return Err(Error::InvalidLegParameter {
                    field: "drives.offset",
                    leg: i + 1,
                    rule: "must be finite (m)",
                });
            }
        }
        Ok(Self {
            counts_per_m: params.counts_per_rev as f64 / params.lead_m,
            amps_per_mille,
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &UnitsParams {
        &self.params
    }

    /// Position counts per metre of leg travel.
    pub fn counts_per_m(&self) -> f64 {
        self.counts_per_m
    }

    /// Amperes per per-mille unit of the reported current (or torque).
    pub fn amps_per_mille(&self) -> f64 {
        self.amps_per_mille
    }

    /// Leg `leg` (0-based)'s length at a position count (0x6064), m.
    pub fn length_m(&self, leg: usize, counts: i32) -> f64 {
        self.params.offset_m[leg] + counts as f64 / self.counts_per_m
    }

    /// Leg lengths of six position counts, m.
    pub fn lengths_m(&self, counts: &[i32; 6]) -> PerLeg {
        PerLeg::from_fn(|i, _| self.length_m(i, counts[i]))
    }

    /// The position count nearest leg `leg`'s length `length_m` (0x607A); `None` if not finite
    /// or beyond the 32-bit range.
    pub fn counts(&self, leg: usize, length_m: f64) -> Option<i32> {
        to_i32((length_m - self.params.offset_m[leg]) * self.counts_per_m)
    }

    /// A distance (a following error 0x60F4) in counts, m.
    pub fn distance_m(&self, counts: i32) -> f64 {
        counts as f64 / self.counts_per_m
    }

    /// A leg rate in counts per second (0x606C), m/s.
    pub fn velocity_m_s(&self, counts_s: i32) -> f64 {
        counts_s as f64 / self.counts_per_m
    }

    /// The counts per second nearest a leg rate (0x60B1); `None` if not finite or beyond range.
    pub fn velocity_counts_s(&self, velocity_m_s: f64) -> Option<i32> {
        to_i32(velocity_m_s * self.counts_per_m)
    }

    /// A current (0x6078) or torque (0x6077) actual in per mille, as a motor current, A.
    pub fn current_a(&self, per_mille: i16) -> f64 {
        per_mille as f64 * self.amps_per_mille
    }

    /// The per-mille value nearest a motor current, saturated to the 16-bit range (a drive's
    /// report of a current beyond it; NaN reads 0).
    pub fn per_mille(&self, current_a: f64) -> i16 {
        let v = libm::round(current_a / self.amps_per_mille);
        if v.is_nan() {
            0
        } else {
            v.clamp(i16::MIN as f64, i16::MAX as f64) as i16
        }
    }
}

fn to_i32(v: f64) -> Option<i32> {
    let r = libm::round(v);
    (r >= i32::MIN as f64 && r <= i32::MAX as f64).then_some(r as i32)
}
