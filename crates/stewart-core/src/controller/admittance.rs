//! Position-based impedance (admittance) control, equations (38)-(41), discretized exactly.
//!
//! Per axis, the compliant offset `e = x_c - x_d` obeys `M e_ddot + C e_dot + K e = u` with
//! `u = W_ext + W_d` (equation 38 with the paper's loose signs fixed so that the platform yields
//! along a push: with `W_d = 0`, `e -> W_ext / K`). The three rotational axes act on the rotation
//! vector of the compliant orientation relative to the reference, `R_c = exp(e_rot) R_d`, which
//! has no singularity at home (the paper's ZXZ angles do).
//!
//! The step from sample k to k+1 is the exact solution for an input held over the period
//! (zero-order hold): `[e; e_dot]_{k+1} = Phi [e; e_dot]_k + Gamma u_k`, with `Phi = exp(A T)` and
//! `Gamma = int_0^T exp(A s) ds B`. It is stable for every period and every positive M, C, K,
//! unlike an explicit Euler step, which diverges once `T` exceeds `2 / |pole|` (for the stiffest
//! pole of the axis).

use crate::error::{Error, Result};
use crate::pose::Wrench;
use nalgebra::{Matrix2, Matrix3, Vector2};

/// Diagonal impedance: per axis (x, y, z, rx, ry, rz) a mass, a damping and a stiffness.
///
/// Units: translational axes kg, N s/m, N/m; rotational axes kg m^2, N m s/rad, N m/rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceParams {
    /// Virtual mass M (diagonal).
    pub mass: [f64; 6],
    /// Virtual damping C (diagonal).
    pub damping: [f64; 6],
    /// Virtual stiffness K (diagonal).
    pub stiffness: [f64; 6],
}

/// One axis in the terms of equation (41): natural frequency, damping ratio, static compliance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrder {
    /// Natural frequency `omega_n = sqrt(K / M)`, rad/s.
    pub natural_frequency_rad_s: f64,
    /// Damping ratio `xi = C / (2 M omega_n)`.
    pub damping_ratio: f64,
    /// Static compliance `Z = 1 / K`, m/N (or rad/(N m)).
    pub compliance: f64,
}

impl ImpedanceParams {
    /// The same M, C, K on every axis.
    pub fn uniform(mass: f64, damping: f64, stiffness: f64) -> Self {
        Self {
            mass: [mass; 6],
            damping: [damping; 6],
            stiffness: [stiffness; 6],
        }
    }

    /// Refuses M <= 0, C < 0, K < 0 and non-finite values, naming the axis.
    pub fn validate(&self) -> Result<()> {
        const M: [&str; 6] = MASS_FIELDS;
        const C: [&str; 6] = [
            "impedance.damping[x]",
            "impedance.damping[y]",
            "impedance.damping[z]",
            "impedance.damping[rx]",
            "impedance.damping[ry]",
            "impedance.damping[rz]",
        ];
        const K: [&str; 6] = [
            "impedance.stiffness[x]",
            "impedance.stiffness[y]",
            "impedance.stiffness[z]",
            "impedance.stiffness[rx]",
            "impedance.stiffness[ry]",
            "impedance.stiffness[rz]",
        ];
        for i in 0..6 {
            let (m, c, k) = (self.mass[i], self.damping[i], self.stiffness[i]);
            if !(m.is_finite() && m > 0.0) {
                return Err(Error::InvalidParameter {
                    field: M[i],
                    value: m,
                    rule: "must be finite and > 0",
                });
            }
            if !(c.is_finite() && c >= 0.0) {
                return Err(Error::InvalidParameter {
                    field: C[i],
                    value: c,
                    rule: "must be finite and >= 0",
                });
            }
            if !(k.is_finite() && k >= 0.0) {
                return Err(Error::InvalidParameter {
                    field: K[i],
                    value: k,
                    rule: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }

    /// Axis `i` as natural frequency, damping ratio and compliance (equation 41). For K = 0 the
    /// frequency is 0 and the ratio and compliance infinite.
    pub fn second_order(&self, i: usize) -> SecondOrder {
        let (m, c, k) = (self.mass[i], self.damping[i], self.stiffness[i]);
        let wn = libm::sqrt(k / m);
        SecondOrder {
            natural_frequency_rad_s: wn,
            damping_ratio: c / (2.0 * m * wn),
            compliance: 1.0 / k,
        }
    }

    /// M, C, K of one axis from natural frequency (rad/s, > 0), damping ratio (>= 0) and static
    /// compliance (> 0): `K = 1/Z`, `M = K / omega_n^2`, `C = 2 xi M omega_n` (equation 41).
    pub fn axis_from_second_order(s: &SecondOrder) -> Result<(f64, f64, f64)> {
        let (wn, xi, z) = (s.natural_frequency_rad_s, s.damping_ratio, s.compliance);
        if !(wn.is_finite() && wn > 0.0) {
            return Err(Error::InvalidParameter {
                field: "natural_frequency",
                value: wn,
                rule: "must be finite and > 0",
            });
        }
        if !(xi.is_finite() && xi >= 0.0) {
            return Err(Error::InvalidParameter {
                field: "damping_ratio",
                value: xi,
                rule: "must be finite and >= 0",
            });
        }
        if !(z.is_finite() && z > 0.0) {
            return Err(Error::InvalidParameter {
                field: "compliance",
                value: z,
                rule: "must be finite and > 0",
            });
        }
        let k = 1.0 / z;
        let m = k / (wn * wn);
        Ok((m, 2.0 * xi * m * wn, k))
    }
}

/// The mass's field name per axis, as in the scenario and the controller config.
const MASS_FIELDS: [&str; 6] = [
    "impedance.mass[x]",
    "impedance.mass[y]",
    "impedance.mass[z]",
    "impedance.mass[rx]",
    "impedance.mass[ry]",
    "impedance.mass[rz]",
];

/// Matrix exponential of a 3x3 matrix by scaling and squaring with a Taylor series (used once
/// per parameter change, never per sample). Accurate to rounding for the matrices here.
fn expm3(a: &Matrix3<f64>) -> Matrix3<f64> {
    let norm = a.abs().max() * 3.0;
    let mut s = 0u32;
    let mut scale = 1.0;
    while norm * scale > 0.25 && s < 60 {
        scale *= 0.5;
        s += 1;
    }
    let x = a * scale;
    let mut term = Matrix3::identity();
    let mut sum = Matrix3::identity();
    for k in 1..=16 {
        term = term * x / k as f64;
        sum += term;
    }
    for _ in 0..s {
        sum = sum * sum;
    }
    sum
}

/// The exact zero-order-hold step of one axis: `Phi` (2x2) and `Gamma` (2).
pub fn discretize_axis(
    mass: f64,
    damping: f64,
    stiffness: f64,
    period_s: f64,
) -> (Matrix2<f64>, Vector2<f64>) {
    // Augmented [[A, B], [0, 0]] T: its exponential holds Phi and Gamma.
    let a = Matrix3::new(
        0.0,
        1.0,
        0.0,
        -stiffness / mass,
        -damping / mass,
        1.0 / mass,
        0.0,
        0.0,
        0.0,
    ) * period_s;
    let e = expm3(&a);
    (
        Matrix2::new(e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]),
        Vector2::new(e[(0, 2)], e[(1, 2)]),
    )
}

/// The admittance filter: six axes, each `[e, e_dot]`, advanced exactly per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admittance {
    params: ImpedanceParams,
    phi: [Matrix2<f64>; 6],
    gamma: [Vector2<f64>; 6],
    state: [Vector2<f64>; 6],
}

impl Admittance {
    /// Validates the impedance and discretizes it for the period (s, finite and > 0).
    pub fn new(params: &ImpedanceParams, period_s: f64) -> Result<Self> {
        params.validate()?;
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(Error::InvalidParameter {
                field: "period",
                value: period_s,
                rule: "must be finite and > 0",
            });
        }
        let mut phi = [Matrix2::identity(); 6];
        let mut gamma = [Vector2::zeros(); 6];
        for i in 0..6 {
            let (p, g) = discretize_axis(
                params.mass[i],
                params.damping[i],
                params.stiffness[i],
                period_s,
            );
            // Exact and stable for every positive M, C, K in exact arithmetic; in floating point
            // C/M or K/M can overflow (a mass of 1e-300 kg): refused here, not at the first
            // sample.
            if !(p.iter().all(|x| x.is_finite()) && g.iter().all(|x| x.is_finite())) {
                return Err(Error::InvalidParameter {
                    field: MASS_FIELDS[i],
                    value: params.mass[i],
                    rule: "with this axis's damping and stiffness the admittance at the period is not a finite number (C/M or K/M overflows): give a larger mass",
                });
            }
            phi[i] = p;
            gamma[i] = g;
        }
        Ok(Self {
            params: *params,
            phi,
            gamma,
            state: [Vector2::zeros(); 6],
        })
    }

    /// Replaces the impedance between samples, keeping the offset and its rate (no jump).
    pub fn set_params(&mut self, params: &ImpedanceParams, period_s: f64) -> Result<()> {
        let next = Self::new(params, period_s)?;
        self.params = next.params;
        self.phi = next.phi;
        self.gamma = next.gamma;
        Ok(())
    }

    /// Scales the offset by `scale` (in [0, 1]) and zeroes its rate: holds the admittance at a
    /// limit without winding up.
    pub fn hold_scaled(&mut self, scale: f64) {
        for s in &mut self.state {
            s[0] *= scale;
            s[1] = 0.0;
        }
    }

    /// Zero offset and rate.
    pub fn reset(&mut self) {
        self.state = [Vector2::zeros(); 6];
    }

    /// Advances one period with the input `u` (N, N m; base frame) held over it.
    pub fn step(&mut self, u: &Wrench) {
        for i in 0..6 {
            self.state[i] = self.phi[i] * self.state[i] + self.gamma[i] * u[i];
        }
    }

    /// The offset `e` per axis: m for x, y, z; rotation vector components (rad) for rx, ry, rz.
    pub fn offset(&self) -> [f64; 6] {
        core::array::from_fn(|i| self.state[i][0])
    }

    /// The second rate `e_ddot = (u - C e_dot - K e) / M` per axis for the input `u` (zero when
    /// `active` is false), m/s^2 and rad/s^2.
    pub fn acceleration(&self, u: &Wrench, active: bool) -> [f64; 6] {
        core::array::from_fn(|i| {
            if !active {
                return 0.0;
            }
            let (m, c, k) = (
                self.params.mass[i],
                self.params.damping[i],
                self.params.stiffness[i],
            );
            (u[i] - c * self.state[i][1] - k * self.state[i][0]) / m
        })
    }

    /// The rate `e_dot` per axis, m/s and rad/s.
    pub fn rate(&self) -> [f64; 6] {
        core::array::from_fn(|i| self.state[i][1])
    }
}

/// The slowest decay time constant of `M e_ddot + C e_dot + K e = F`, s: one over the smallest
/// decay rate of its poles, `xi omega_n` underdamped, `omega_n (xi - sqrt(xi^2 - 1))`
/// overdamped; infinite without stiffness or damping (a pole at 0). The time a push's response
/// takes to die out (`sim` summaries: a push is compared with the step from rest only if no
/// other ended within five of these before it).
pub fn slowest_time_constant_s(mass: f64, damping: f64, stiffness: f64) -> f64 {
    let wn = libm::sqrt(stiffness / mass);
    let xi = damping / (2.0 * libm::sqrt(stiffness * mass));
    let rate = if xi < 1.0 {
        xi * wn
    } else {
        // omega_n (xi - sqrt(xi^2 - 1)), written without the cancellation for large xi.
        wn / (xi + libm::sqrt(xi * xi - 1.0))
    };
    if rate > 0.0 {
        1.0 / rate
    } else {
        f64::INFINITY
    }
}

/// Beyond this many slowest time constants a step response is its final value `F / K` to
/// rounding (`51 exp(-50)`, the critically damped envelope, is 1e-20).
pub const SETTLED_TIME_CONSTANTS: f64 = 50.0;

/// Response of `M e_ddot + C e_dot + K e = F` to a step F applied at t = 0 from rest, at time
/// `t` (s): the reference against which simulations are compared (K > 0). Beyond
/// [`SETTLED_TIME_CONSTANTS`] slowest time constants, `F / K` (the matrix exponential of a
/// very long step overflowed: NaN at t = 1e100 s).
pub fn step_response(mass: f64, damping: f64, stiffness: f64, force: f64, t: f64) -> f64 {
    if t <= 0.0 {
        return 0.0;
    }
    if stiffness > 0.0
        && t > SETTLED_TIME_CONSTANTS * slowest_time_constant_s(mass, damping, stiffness)
    {
        return force / stiffness;
    }
    discretize_axis(mass, damping, stiffness, t).1[0] * force
}
