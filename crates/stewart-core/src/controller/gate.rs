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
//! The deadband is the larger of the configured one and `noise_sigmas` standard deviations of
//! the estimate on that axis (the estimator's own uncertainty, which grows with the current
//! noise per sample and so at low rates): an estimate that cannot be told from its noise moves
//! nothing, on any machine and at any rate, without tuning the deadband to either.
//!
//! The trade-off: a push below the deadband is not felt at all, and for about a time constant
//! after a push begins the admittance sees up to the deadband less than the estimate.

use crate::error::{Error, Result};
use crate::pose::Wrench;

/// Default of [`GateParams::noise_sigmas`] (and of the contact flag's): an estimate within
/// three of its standard deviations of zero is noise (docs/estimation.md, measured: the
/// estimators' own deviations bound 99.7-100 % of their errors outside contact).
pub const DEFAULT_NOISE_SIGMAS: f64 = 3.0;

/// Default of [`GateParams::join`].
pub const DEFAULT_JOIN: f64 = 2.0;

/// Settings of the gate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateParams {
    /// Deadband per axis `[fx, fy, fz, mx, my, mz]`, N and N m (0: that axis passes as it is).
    pub deadband: [f64; 6],
    /// An open axis closes when `|w|` falls below this fraction of its deadband (0 .. 1).
    pub close_fraction: f64,
    /// Time constant of the deadband easing to zero on opening and back on closing, s.
    pub time_constant_s: f64,
    /// The deadband on each axis is at least this many standard deviations of the estimate
    /// there (0: the configured deadband only).
    pub noise_sigmas: f64,
    /// A clear contact opens every axis: once any axis is above this many times its deadband
    /// (six standard deviations of the estimate at the defaults), every axis opens, so that a
    /// push is felt along all of its direction, also where its share on a noisier axis is below
    /// that axis' deadband; they close together once every axis is below its closing level.
    /// Below it each axis opens on its own (a noise peak on one axis opens only that one).
    /// `inf`: never together.
    pub join: f64,
}

impl Default for GateParams {
    /// 3 N and 0.5 N m as a floor, raised to three of the estimate's standard deviations (on
    /// the reference platform fz 20 N at 1 kHz, 40 N at 50 Hz: docs/estimation.md); closing at
    /// half of it; easing over 50 ms.
    fn default() -> Self {
        Self {
            deadband: [3.0, 3.0, 3.0, 0.5, 0.5, 0.5],
            close_fraction: 0.5,
            time_constant_s: 0.05,
            noise_sigmas: DEFAULT_NOISE_SIGMAS,
            join: DEFAULT_JOIN,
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
        if !(self.noise_sigmas.is_finite() && self.noise_sigmas >= 0.0) {
            return Err(Error::InvalidParameter {
                field: "estimator.noise_sigmas",
                value: self.noise_sigmas,
                rule: "must be finite and >= 0",
            });
        }
        if !(self.join >= 1.0) {
            return Err(Error::InvalidParameter {
                field: "estimator.gate_join",
                value: self.join,
                rule: "must be >= 1 (inf: each axis on its own)",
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
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactGate {
    params: GateParams,
    open: [bool; 6],
    /// Every axis open together (a clear contact, [`GateParams::join`]).
    joined: bool,
    subtracted: [f64; 6],
    /// Whether an estimate with a known deviation has been seen (the first one sets the
    /// subtracted deadband whole: a new gate starts closed at the noise's level, not below).
    primed: bool,
}

impl ContactGate {
    /// A closed gate (the params validated by the caller).
    pub fn new(params: GateParams) -> Self {
        Self {
            params,
            open: [false; 6],
            joined: false,
            subtracted: params.deadband,
            primed: false,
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
        core::array::from_fn(|k| self.open[k] || self.joined)
    }

    /// The deadband on each axis for an estimate of standard deviation `sigma` (N, N m; a
    /// non-finite one counts as unknown: the configured deadband).
    pub fn deadband(&self, sigma: &Wrench) -> [f64; 6] {
        let p = &self.params;
        core::array::from_fn(|k| {
            let s = sigma[k];
            if s.is_finite() && s > 0.0 {
                p.deadband[k].max(p.noise_sigmas * s)
            } else {
                p.deadband[k]
            }
        })
    }

    /// One sample `dt_s` (s) after the last: the estimate `wrench` (N, N m) with its standard
    /// deviation `sigma` in, what the admittance sees out.
    pub fn update(&mut self, wrench: &Wrench, sigma: &Wrench, dt_s: f64) -> Wrench {
        let deadband = self.deadband(sigma);
        if !self.primed && sigma.as_slice().iter().all(|s| s.is_finite()) {
            self.primed = true;
            self.subtracted = deadband;
        }
        let p = &self.params;
        let tau = p.time_constant_s;
        let ease = if tau > 0.0 && dt_s > 0.0 {
            1.0 - libm::exp(-dt_s / tau)
        } else {
            1.0
        };
        let above = |k: usize, times: f64| wrench[k].abs() > times * deadband[k];
        let below = |k: usize| wrench[k].abs() < p.close_fraction * deadband[k];
        for k in 0..6 {
            self.open[k] = if self.open[k] {
                !below(k)
            } else {
                above(k, 1.0)
            };
        }
        self.joined = if self.joined {
            !(0..6).all(below)
        } else {
            (0..6).any(|k| above(k, p.join))
        };
        let mut out = Wrench::zeros();
        for k in 0..6 {
            let (w, d) = (wrench[k], deadband[k]);
            let target = if self.open[k] || self.joined { 0.0 } else { d };
            // Eased both ways, also when the deadband itself changes (with the noise, or new
            // settings): the output never jumps.
            self.subtracted[k] += (target - self.subtracted[k]) * ease;
            self.subtracted[k] = self.subtracted[k].max(0.0);
            out[k] = if w.is_finite() {
                w.signum() * (w.abs() - self.subtracted[k]).max(0.0)
            } else {
                w
            };
        }
        out
    }
}
