//! The contact gate between the wrench estimate and the admittance.
//!
//! A sensorless estimate is never zero outside contact: current noise alone (0.03 A per motor)
//! moves the platform 1-2 mm rms through the paper's 2 mm/N. Per axis, the gate passes
//! `sign(w) max(|w| - d, 0)`: nothing below the deadband `d`, and above it a force that grows
//! from zero, so opening causes no jump. Once an axis is open (`|w| > deadband`), `d` eases to
//! zero with the time constant, so a push is felt whole; when `|w|` falls below
//! `close_fraction * deadband` the axis closes and `d` eases back up to the deadband (the
//! hysteresis). The output is continuous in the estimate and in time: no jump in the
//! admittance's input, so none in its command, when contact begins or ends.
//!
//! The trade-off: a push below the deadband is not felt at all, and for about a time constant
//! after a push begins the admittance sees up to the deadband less than the estimate.

use crate::error::{Error, Result};
use crate::pose::Wrench;

/// Settings of the gate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateParams {
    /// Deadband per axis `[fx, fy, fz, mx, my, mz]`, N and N m (0: that axis passes as it is).
    pub deadband: [f64; 6],
    /// An open axis closes when `|w|` falls below this fraction of its deadband (0 .. 1).
    pub close_fraction: f64,
    /// Time constant of the deadband easing to zero on opening and back on closing, s.
    pub time_constant_s: f64,
}

impl Default for GateParams {
    /// 3 N and 0.5 N m: above the estimate's noise outside contact with adaptation (about 1 N
    /// rms on the reference platform, docs/estimation.md), well below a deliberate push;
    /// closing at half of it; easing over 50 ms.
    fn default() -> Self {
        Self {
            deadband: [3.0, 3.0, 3.0, 0.5, 0.5, 0.5],
            close_fraction: 0.5,
            time_constant_s: 0.05,
        }
    }
}

impl GateParams {
    /// A gate that passes everything.
    pub fn open() -> Self {
        Self {
            deadband: [0.0; 6],
            ..Self::default()
        }
    }

    /// Refuses out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        if let Some(&v) = self
            .deadband
            .iter()
            .find(|v| !(v.is_finite() && **v >= 0.0))
        {
            return Err(Error::InvalidParameter {
                field: "estimator.wrench_deadband",
                value: v,
                rule: "must be finite and >= 0 on every axis",
            });
        }
        if !(self.close_fraction >= 0.0 && self.close_fraction < 1.0) {
            return Err(Error::InvalidParameter {
                field: "estimator.gate_close_fraction",
                value: self.close_fraction,
                rule: "must be in [0, 1)",
            });
        }
        if !(self.time_constant_s.is_finite() && self.time_constant_s >= 0.0) {
            return Err(Error::InvalidParameter {
                field: "estimator.gate_time_constant",
                value: self.time_constant_s,
                rule: "must be finite and >= 0",
            });
        }
        Ok(())
    }
}

/// The gate's state: per axis, open or closed, and the deadband now subtracted.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactGate {
    params: GateParams,
    open: [bool; 6],
    subtracted: [f64; 6],
}

impl ContactGate {
    /// A closed gate (the params validated by the caller).
    pub fn new(params: GateParams) -> Self {
        Self {
            params,
            open: [false; 6],
            subtracted: params.deadband,
        }
    }

    /// New settings between samples; the state eases to them.
    pub fn set_params(&mut self, params: GateParams) {
        self.params = params;
    }

    /// Closed, full deadband.
    pub fn reset(&mut self) {
        *self = Self::new(self.params);
    }

    /// Whether each axis is open.
    pub fn is_open(&self) -> [bool; 6] {
        self.open
    }

    /// One sample `dt_s` (s) after the last: the estimate `wrench` (N, N m) in, what the
    /// admittance sees out.
    pub fn update(&mut self, wrench: &Wrench, dt_s: f64) -> Wrench {
        let p = &self.params;
        let tau = p.time_constant_s;
        let ease = if tau > 0.0 && dt_s > 0.0 {
            1.0 - libm::exp(-dt_s / tau)
        } else {
            1.0
        };
        let mut out = Wrench::zeros();
        for k in 0..6 {
            let (w, d) = (wrench[k], p.deadband[k]);
            if self.open[k] {
                self.open[k] = !(w.abs() < p.close_fraction * d);
            } else {
                self.open[k] = w.abs() > d;
            }
            let target = if self.open[k] { 0.0 } else { d };
            self.subtracted[k] += (target - self.subtracted[k]) * ease;
            // Never more than the deadband (after a change of settings, say).
            self.subtracted[k] = self.subtracted[k].clamp(0.0, d);
            out[k] = if w.is_finite() {
                w.signum() * (w.abs() - self.subtracted[k]).max(0.0)
            } else {
                w
            };
        }
        out
    }
}
