//! Calibration from free motion: each leg's friction, current offset and torque-constant
//! factor, and the payload's mass and centre of mass, by linear least squares.
//!
//! Per leg i and sample, the drive's balance (equation 28 with the unknowns):
//!
//! ```text
//! F_i i = g_i (f_i + m_r l_ddot_i) + g_i F_c,i tanh(l_dot_i / v_s) + g_i b_i l_dot_i
//!         + F_i o_i + g_i F_st,i exp(-(l_dot_i / v_st)^2) tanh(l_dot_i / v_s)
//!         + [J^-T W_payload]_i
//! ```
//!
//! with `F_i` the nominal force per ampere, `f` the nominal mechanism's drive forces (inverse
//! dynamics) for the measured motion, `g_i = 1 / s_i` the inverse of the leg's torque-constant
//! factor, `o_i` its current offset, and the payload wrench linear in `(dm, dm c)` (its
//! rotational inertia is neglected, and it enters unscaled by `g_i`, an error of second order).
//! That is linear in 34 unknowns: five per leg and four for the payload. The Stribeck friction
//! `F_st,i` (the platform file's breakaway excess, [`Model::leg_friction_force`]) is held at the
//! file's value unless [`IdentifySettings::stribeck_velocity_m_s`] asks for it to be fitted,
//! with that Stribeck velocity `v_st` (the shape's width is not linear; a caller may try several:
//! `stewart identify --stribeck auto`).
//! Motion is taken from the samples as the estimator takes it (centred differences of
//! positions against the mean of two period-averaged currents, or the drives' velocities).
//! Every column and the currents then pass the same low-pass filter
//! ([`IdentifySettings::band_filter_s`]): the relation holds through any linear filter applied
//! to both sides, and the filter removes what the second difference adds to the accelerations
//! from the encoders' quantization (noise in a regressor biases least squares: on a 2^17-count
//! encoder and 5 mm lead, K_t 5-10 % high and the payload 25-50 % heavy, 3-7 sigma, the same on
//! every seed).

use crate::error::{Error, Result};
use crate::forward_kinematics::{forward_kinematics, FkSettings};
use crate::kinematics::{
    leg_accelerations, solve, solve_transpose, update_position, update_velocity,
};
use crate::model::Model;
use crate::params::{CalibrationParams, ModelParams};
use crate::pose::{angular, linear, six, PerLeg, Pose, TwistRate, Wrench};
use nalgebra::{DMatrix, DVector, Vector3};

/// Number of identified parameters: 5 per leg and 4 for the payload.
pub const PARAMETERS: usize = 34;

/// Parameters per leg, `[g, g F_c, g b, F o, g F_st]` in the fit.
const PER_LEG: usize = 5;

/// Index of the payload mass in [`PARAMETER_NAMES`]; its CoM's three coordinates follow.
const PAYLOAD: usize = 6 * PER_LEG;

/// Names of the 34 parameters, in order (for reports and refusals).
pub const PARAMETER_NAMES: [&str; PARAMETERS] = [
    "calibration.torque_constant_scale[1]",
    "calibration.coulomb_friction[1]",
    "calibration.viscous_friction[1]",
    "calibration.current_offset[1]",
    "calibration.stribeck_friction[1]",
    "calibration.torque_constant_scale[2]",
    "calibration.coulomb_friction[2]",
    "calibration.viscous_friction[2]",
    "calibration.current_offset[2]",
    "calibration.stribeck_friction[2]",
    "calibration.torque_constant_scale[3]",
    "calibration.coulomb_friction[3]",
    "calibration.viscous_friction[3]",
    "calibration.current_offset[3]",
    "calibration.stribeck_friction[3]",
    "calibration.torque_constant_scale[4]",
    "calibration.coulomb_friction[4]",
    "calibration.viscous_friction[4]",
    "calibration.current_offset[4]",
    "calibration.stribeck_friction[4]",
    "calibration.torque_constant_scale[5]",
    "calibration.coulomb_friction[5]",
    "calibration.viscous_friction[5]",
    "calibration.current_offset[5]",
    "calibration.stribeck_friction[5]",
    "calibration.torque_constant_scale[6]",
    "calibration.coulomb_friction[6]",
    "calibration.viscous_friction[6]",
    "calibration.current_offset[6]",
    "calibration.stribeck_friction[6]",
    "payload_mass",
    "payload_com_x",
    "payload_com_y",
    "payload_com_z",
];

/// Settings of [`identify`]: contact rejection and the per-parameter excitation checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifySettings {
    /// Window of the centred moving average of each leg's force residual that contact is
    /// detected on, s.
    pub window_s: f64,
    /// A sample shows contact when the windowed residual of any leg lies more than this many
    /// robust standard deviations (1.4826 times the median absolute deviation over the samples
    /// kept) from its median.
    pub reject_sigmas: f64,
    /// Rejected spans are widened by this on both sides (a push ramps in and out), s.
    pub margin_s: f64,
    /// Contact-free spans shorter than this between rejected ones are rejected too, s.
    pub min_span_s: f64,
    /// Refused when fewer than this fraction of the samples are kept.
    pub min_kept_fraction: f64,
    /// A parameter whose variance inflation factor (the diagonal of the inverse of the
    /// normal matrix scaled to unit diagonal: 1 / (1 - R^2) of its column on the others)
    /// exceeds this is held at its nominal value.
    pub max_vif: f64,
    /// Largest standard deviation of a fitted torque-constant factor (1).
    pub max_std_scale: f64,
    /// Largest standard deviation of a fitted friction coefficient, relative to its nominal.
    pub max_std_friction: f64,
    /// Largest standard deviation of a fitted current offset, A.
    pub max_std_offset_a: f64,
    /// Largest standard deviation of the payload mass, relative to the platform's mass.
    pub max_std_payload: f64,
    /// Largest standard deviation of a payload CoM coordinate, m.
    pub max_std_com_m: f64,
    /// Refused when the RMS residual over the samples used exceeds this many times the
    /// platform's `sensing.current_noise_std`: the model does not explain the recording.
    pub max_noise_ratio: f64,
    /// Length of the time blocks of the cluster-robust covariance, s: residuals may be
    /// correlated within a block (model error is), not between blocks.
    pub block_s: f64,
    /// Fit-and-reject rounds before the rejection must have settled.
    pub max_iterations: usize,
    /// Uncertainty of the currents' timing relative to the positions, in sample periods. A
    /// recording resolves it to no better than one period (each current is an average over
    /// one; the drive's current sampling and encoder latch, and a logger's pairing of them,
    /// may differ by as much), so what shifting the currents by this many periods does to the
    /// fitted parameters is added to their uncertainty: a fit that rests on motion too fast
    /// for the recording's timing (jitter, a servo's reaction to noise) is not precise.
    pub timing_uncertainty_samples: f64,
    /// Width of the centred moving average applied, three times over, to every regressor
    /// column and to the currents alike before the fit, s (0: none). The relation is linear in
    /// constant parameters, so the same filter on both sides keeps it exact; what it removes
    /// is the noise of the differenced accelerations above the excitation's band (the
    /// encoders' quantization through a second difference: noise in a regressor biases least
    /// squares toward zero, and here toward a high K_t and a heavy payload). Three passes of
    /// 0.01 s: -3 dB at about 26 Hz, zero at 100 Hz and its multiples, below 1e-3 of the
    /// amplitude from 300 Hz; shorter than two samples (below 200 Hz sampling) it does
    /// nothing, and there a second difference's noise is small (it scales as 1 / period^2).
    pub band_filter_s: f64,
    /// Fit each leg's Stribeck friction `F_st,i` with this Stribeck velocity `v_st`, m/s (1e-5
    /// to 10); `None` (the default): held at the platform file's value (its `stribeck_friction`,
    /// else none) with the file's `v_st`, neither listed as held nor written as fitted.
    pub stribeck_velocity_m_s: Option<f64>,
    /// A lag of the currents behind the positions (or ahead of them) beyond this many sample
    /// periods, as the fit's residuals show it, is corrected: the currents are shifted by it
    /// (linear interpolation between samples, the ends held) and the fit repeated, up to
    /// [`MAX_LAG_REFITS`] times, until what the residuals show is within a tenth of a period
    /// (a drive's or a logger's latency: 3 ms at 1 kHz gave a payload 3 kg heavy, 3 sigma).
    /// Within it the lag is left as the recording's resolution (each current is an average
    /// over a period), and the result is the uncorrected fit to the bit. At least 0;
    /// infinity: never corrected.
    pub lag_correction_samples: f64,
}

/// Refits at most that [`IdentifySettings::lag_correction_samples`] runs.
pub const MAX_LAG_REFITS: usize = 4;

/// A corrected lag has settled when the residuals show less than this many sample periods.
const LAG_SETTLED_SAMPLES: f64 = 0.1;

impl Default for IdentifySettings {
    fn default() -> Self {
        Self {
            window_s: 0.1,
            reject_sigmas: 5.0,
            margin_s: 0.2,
            min_span_s: 0.5,
            min_kept_fraction: 0.5,
            max_vif: 1e4,
            max_std_scale: 0.02,
            max_std_friction: 0.2,
            max_std_offset_a: 0.01,
            max_std_payload: 0.05,
            max_std_com_m: 0.02,
            max_noise_ratio: 1.5,
            block_s: 0.5,
            max_iterations: 20,
            timing_uncertainty_samples: 1.0,
            band_filter_s: 0.01,
            stribeck_velocity_m_s: None,
            lag_correction_samples: 0.5,
        }
    }
}

/// Why a parameter was held at its nominal value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HoldReason {
    /// Its column is (nearly) a combination of the others: variance inflation factor `vif`.
    Collinear {
        /// The variance inflation factor.
        vif: f64,
    },
    /// Fitted, its standard deviation `std` (its unit) exceeds `limit`.
    Uncertain {
        /// One standard deviation.
        std: f64,
        /// The largest accepted.
        limit: f64,
    },
    /// The payload mass is held, so its CoM is too.
    PayloadHeld,
}

/// A parameter held at its nominal value, in [`PARAMETER_NAMES`] order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held {
    /// Index into [`PARAMETER_NAMES`].
    pub parameter: usize,
    /// The nominal value it is held at (its unit).
    pub value: f64,
    /// Why.
    pub reason: HoldReason,
}

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// Per-leg drive parameters.
    pub calibration: CalibrationParams,
    /// The currents' lag behind the positions, s (positive: the currents late): the shift
    /// applied before the fit ([`Identification::current_shift_s`]) and what the fit's
    /// residuals still show. A lag of more than a sample period (a drive's or a logger's
    /// latency) biases the payload and the K_t factors beyond their uncertainty unless it is
    /// corrected ([`IdentifySettings::lag_correction_samples`]).
    pub current_lag_s: f64,
    /// How far the currents were shifted (taken that much later) before the fit, s: the lag
    /// corrected; 0 when it was within [`IdentifySettings::lag_correction_samples`].
    pub current_shift_s: f64,
    /// The recording's median sample interval, s.
    pub sample_interval_s: f64,
    /// Payload mass added to the platform, kg.
    pub payload_mass_kg: f64,
    /// Payload CoM in the platform frame, m (the platform's CoM when held).
    pub payload_com_platform_m: [f64; 3],
    /// One standard deviation of each parameter in its own unit, in [`PARAMETER_NAMES`] order
    /// (0 for a held parameter): the cluster-robust (sandwich) covariance over time blocks of
    /// `block_s`, propagated by the delta method, so residuals correlated in time (model
    /// error) widen it as they should.
    pub std: Vec<f64>,
    /// Variance inflation factor of each parameter (NaN for a held one).
    pub vif: Vec<f64>,
    /// The parameters held at their nominal values, and why.
    pub held: Vec<Held>,
    /// RMS of the current residual over the samples used, A: of the band-filtered residual,
    /// divided by the filter's gain on white noise, so that a residual of sensor noise alone
    /// reads as it would without the filter.
    pub rms_residual_a: f64,
    /// Robust noise level of the current residual (1.4826 MAD, median over legs), A, scaled
    /// as `rms_residual_a`.
    pub noise_a: f64,
    /// Lag-one autocorrelation of the (band-filtered) residual.
    pub residual_autocorrelation: f64,
    /// Fraction of the current's variance explained (samples used).
    pub r_squared: f64,
    /// Samples used.
    pub samples: usize,
    /// Samples in the recording that have a regressor (all but the first two).
    pub samples_total: usize,
    /// Condition number of the column-scaled normal matrix of the fitted parameters.
    pub condition: f64,
    /// Time spans used, `[start, end]` s (sample times).
    pub used_spans: Vec<[f64; 2]>,
    /// Time spans rejected as contact (a residual the friction model cannot explain), s.
    pub rejected_spans: Vec<[f64; 2]>,
    /// Fit-and-reject rounds run.
    pub iterations: usize,
}

/// One sample's regressor: per leg the drive part `[g, g F_c, g b, F o, g F_st]` columns and
/// the payload part `[dm, dm c]` columns (before the K_t factor), and `F_nominal i` (N).
#[derive(Clone, Copy)]
struct Sample {
    t: f64,
    drive: [[f64; PER_LEG]; 6],
    payload: [[f64; 4]; 6],
    y: [f64; 6],
}

/// Nominal values the parameters are held at: the platform file's calibration if it has one,
/// else its actuator section; no payload, at the platform's CoM.
#[derive(Clone)]
struct Nominal {
    scale: [f64; 6],
    coulomb: [f64; 6],
    viscous: [f64; 6],
    offset: [f64; 6],
    stribeck: [f64; 6],
    payload: f64,
    com: [f64; 3],
    fpa: f64,
    platform_mass: f64,
}

impl Nominal {
    fn of(p: &ModelParams) -> Self {
        let a = &p.actuator;
        let (scale, coulomb, viscous, offset) = match &p.calibration {
            Some(c) => (
                c.torque_constant_scale,
                c.coulomb_friction,
                c.viscous_friction,
                c.current_offset,
            ),
            None => (
                [1.0; 6],
                [a.coulomb_friction; 6],
                [a.viscous_friction; 6],
                [0.0; 6],
            ),
        };
        let stribeck = match p.calibration.as_ref().and_then(|c| c.stribeck_friction) {
            Some(st) => st,
            None => [a.stribeck_friction.unwrap_or(0.0); 6],
        };
        Self {
            scale,
            coulomb,
            viscous,
            offset,
            stribeck,
            payload: 0.0,
            com: p.platform.com,
            fpa: crate::actuator::force_per_amp(a),
            platform_mass: p.platform.mass,
        }
    }

    /// The nominal value of parameter `k` in its own unit.
    fn value(&self, k: usize) -> f64 {
        match k {
            PAYLOAD => self.payload,
            _ if k > PAYLOAD => self.com[k - PAYLOAD - 1],
            _ => {
                let i = k / PER_LEG;
                [
                    self.scale[i],
                    self.coulomb[i],
                    self.viscous[i],
                    self.offset[i],
                    self.stribeck[i],
                ][k % PER_LEG]
            }
        }
    }

    /// The same with parameter `k`'s nominal value moved by `d` (its unit).
    fn moved(&self, k: usize, d: f64) -> Self {
        let mut n = self.clone();
        match k {
            PAYLOAD => n.payload += d,
            _ if k > PAYLOAD => n.com[k - PAYLOAD - 1] += d,
            _ => {
                let i = k / PER_LEG;
                match k % PER_LEG {
                    0 => n.scale[i] += d,
                    1 => n.coulomb[i] += d,
                    2 => n.viscous[i] += d,
                    3 => n.offset[i] += d,
                    _ => n.stribeck[i] += d,
                }
            }
        }
        n
    }

    /// The largest standard deviation accepted for parameter `k`.
    fn limit(&self, k: usize, s: &IdentifySettings) -> f64 {
        match k {
            PAYLOAD => s.max_std_payload * self.platform_mass,
            _ if k > PAYLOAD => s.max_std_com_m,
            _ => match k % PER_LEG {
                0 => s.max_std_scale,
                1 => s.max_std_friction * self.coulomb[k / PER_LEG].max(1.0),
                2 => s.max_std_friction * self.viscous[k / PER_LEG].max(1.0),
                3 => s.max_std_offset_a,
                // On the Coulomb level's scale (the breakaway excess may be nominally 0).
                _ => s.max_std_friction * self.coulomb[k / PER_LEG].max(1.0),
            },
        }
    }
}

/// The linear parameters `theta = M phi + h` with the held ones fixed: `phi` the free ones.
/// Per leg `theta = [g, g F_c, g b, F o, g F_st]` (g = 1 / K_t factor), payload `[dm, dm c]`.
fn constraint(
    held: &[bool; PARAMETERS],
    nom: &Nominal,
) -> (DMatrix<f64>, DVector<f64>, Vec<usize>) {
    let free: Vec<usize> = (0..PARAMETERS).filter(|&k| !held[k]).collect();
    let col = |k: usize| free.iter().position(|&f| f == k);
    let mut m = DMatrix::zeros(PARAMETERS, free.len());
    let mut h = DVector::zeros(PARAMETERS);
    for (j, &k) in free.iter().enumerate() {
        m[(k, j)] = 1.0;
    }
    for i in 0..6 {
        let g = PER_LEG * i;
        let nominal_g = 1.0 / nom.scale[i];
        for (k, v) in [
            (g + 1, nom.coulomb[i]),
            (g + 2, nom.viscous[i]),
            (g + 4, nom.stribeck[i]),
        ] {
            if held[k] {
                match col(g) {
                    Some(j) => m[(k, j)] = v,
                    None => h[k] = nominal_g * v,
                }
            }
        }
        if held[g] {
            h[g] = nominal_g;
        }
        if held[g + 3] {
            h[g + 3] = nom.fpa * nom.offset[i];
        }
    }
    match col(PAYLOAD) {
        Some(j) => {
            for c in 0..3 {
                if held[PAYLOAD + 1 + c] {
                    m[(PAYLOAD + 1 + c, j)] = nom.com[c];
                }
            }
        }
        None => {
            h[PAYLOAD] = nom.payload;
            for c in 0..3 {
                h[PAYLOAD + 1 + c] = nom.payload * nom.com[c];
            }
        }
    }
    (m, h, free)
}

/// Sums over the kept samples, the payload columns of leg i scaled by `gains[i]`.
struct Sums {
    ata: DMatrix<f64>,
    aty: DVector<f64>,
    yy: f64,
    ysum: f64,
    rows: usize,
}

fn full_row(s: &Sample, i: usize, gains: &[f64; 6]) -> [f64; PARAMETERS] {
    let mut row = [0.0; PARAMETERS];
    row[PER_LEG * i..PER_LEG * (i + 1)].copy_from_slice(&s.drive[i]);
    for j in 0..4 {
        row[PAYLOAD + j] = s.payload[i][j] * gains[i];
    }
    row
}

/// The normal equations' sums over the kept samples' rows (each leg's row: its five drive
/// columns and the four payload columns scaled by its gain). A leg's drive columns meet only
/// its own rows, so their products are summed in fixed-size blocks per leg, and only the
/// upper triangle; every entry still adds the same terms in the same order as a dense
/// `ata += a a^T` per row, so the sums are those of the dense form to the bit (the regression
/// test pins it).
fn sums(samples: &[Sample], kept: &[bool], gains: &[f64; 6]) -> Sums {
    const W: usize = PER_LEG + 4;
    // Per leg: its drive columns against its drive and payload columns ([W; PER_LEG] rows);
    // the payload block against itself, over every leg's rows in order.
    let mut legs = [[[0.0; W]; PER_LEG]; 6];
    let mut pay = [[0.0; 4]; 4];
    let mut aty_legs = [[0.0; PER_LEG]; 6];
    let mut aty_pay = [0.0; 4];
    let (mut yy, mut ysum, mut rows) = (0.0, 0.0, 0);
    for s in samples.iter().zip(kept).filter(|(_, &k)| k).map(|(s, _)| s) {
        for i in 0..6 {
            let mut row = [0.0; W];
            row[..PER_LEG].copy_from_slice(&s.drive[i]);
            for j in 0..4 {
                row[PER_LEG + j] = s.payload[i][j] * gains[i];
            }
            let y = s.y[i];
            for a in 0..PER_LEG {
                aty_legs[i][a] += row[a] * y;
                for b in a..W {
                    legs[i][a][b] += row[a] * row[b];
                }
            }
            for a in 0..4 {
                aty_pay[a] += row[PER_LEG + a] * y;
                for b in a..4 {
                    pay[a][b] += row[PER_LEG + a] * row[PER_LEG + b];
                }
            }
            yy += y * y;
            ysum += y;
            rows += 1;
        }
    }
    // Column index of a leg's row entry `j`.
    let col = |i: usize, j: usize| {
        if j < PER_LEG {
            PER_LEG * i + j
        } else {
            PAYLOAD + j - PER_LEG
        }
    };
    let mut ata = DMatrix::<f64>::zeros(PARAMETERS, PARAMETERS);
    let mut aty = DVector::<f64>::zeros(PARAMETERS);
    for i in 0..6 {
        for a in 0..PER_LEG {
            aty[col(i, a)] = aty_legs[i][a];
            for b in a..W {
                ata[(col(i, a), col(i, b))] = legs[i][a][b];
                ata[(col(i, b), col(i, a))] = legs[i][a][b];
            }
        }
    }
    for a in 0..4 {
        aty[PAYLOAD + a] = aty_pay[a];
        for b in a..4 {
            ata[(PAYLOAD + a, PAYLOAD + b)] = pay[a][b];
            ata[(PAYLOAD + b, PAYLOAD + a)] = pay[a][b];
        }
    }
    Sums {
        ata,
        aty,
        yy,
        ysum,
        rows,
    }
}

/// Residuals `y - a theta` of every sample (N), the payload columns of leg i scaled by
/// `gains[i]`.
fn residuals(samples: &[Sample], theta: &DVector<f64>, gains: &[f64; 6]) -> Vec<[f64; 6]> {
    samples
        .iter()
        .map(|s| {
            core::array::from_fn(|i| {
                let mut fit = 0.0;
                for j in 0..PER_LEG {
                    fit += s.drive[i][j] * theta[PER_LEG * i + j];
                }
                for j in 0..4 {
                    fit += s.payload[i][j] * gains[i] * theta[PAYLOAD + j];
                }
                s.y[i] - fit
            })
        })
        .collect()
}

/// Block scores `sum a e` over consecutive spans of `block_s` (kept samples only), for the
/// cluster-robust (sandwich) covariance: residuals correlated within a block are allowed.
fn block_scores(
    samples: &[Sample],
    kept: &[bool],
    res: &[[f64; 6]],
    gains: &[f64; 6],
    block_s: f64,
) -> Vec<DVector<f64>> {
    let mut out: Vec<DVector<f64>> = Vec::new();
    let mut current: Option<(f64, DVector<f64>)> = None;
    for (k, s) in samples.iter().enumerate() {
        if !kept[k] {
            continue;
        }
        if current.as_ref().is_none_or(|(t0, _)| s.t - t0 >= block_s) {
            if let Some((_, u)) = current.take() {
                out.push(u);
            }
            current = Some((s.t, DVector::zeros(PARAMETERS)));
        }
        if let Some((_, u)) = current.as_mut() {
            for i in 0..6 {
                let e = res[k][i];
                for j in 0..PER_LEG {
                    u[PER_LEG * i + j] += s.drive[i][j] * e;
                }
                for j in 0..4 {
                    u[PAYLOAD + j] += s.payload[i][j] * gains[i] * e;
                }
            }
        }
    }
    if let Some((_, u)) = current {
        out.push(u);
    }
    out
}

/// `sum a dy` over the kept rows, `dy` the change of the measured current (N) when the
/// currents are shifted by `periods` samples against the motion: half the central difference
/// over neighbouring samples (one-sided at the ends), times `periods`.
fn timing_shift(samples: &[Sample], kept: &[bool], gains: &[f64; 6], periods: f64) -> DVector<f64> {
    let m = samples.len();
    let fitted = |k: usize, i: usize| samples[k].y[i];
    let mut out = DVector::<f64>::zeros(PARAMETERS);
    if m < 2 {
        return out;
    }
    for (k, s) in samples.iter().enumerate().filter(|(k, _)| kept[*k]) {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(m - 1));
        let span = (b - a) as f64;
        for i in 0..6 {
            let dy = periods * (fitted(b, i) - fitted(a, i)) / span;
            let row = full_row(s, i, gains);
            for j in 0..PER_LEG {
                out[PER_LEG * i + j] += row[PER_LEG * i + j] * dy;
            }
            for j in 0..4 {
                out[PAYLOAD + j] += row[PAYLOAD + j] * dy;
            }
        }
    }
    out
}

/// The currents' lag behind the positions that the residuals show, s (positive: the currents
/// late): the least-squares `d` of `res = -d dy/dt` over the kept samples, `y` the fitted
/// current (N) and its rate from central differences. A drive's or logger's latency leaves
/// this signature where the fit cannot absorb it.
#[allow(clippy::needless_range_loop)]
fn current_lag(samples: &[Sample], res: &[[f64; 6]], kept: &[bool]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for k in 1..samples.len().saturating_sub(1) {
        if !(kept[k - 1] && kept[k] && kept[k + 1]) {
            continue;
        }
        let dt = samples[k + 1].t - samples[k - 1].t;
        for i in 0..6 {
            let fitted = |j: usize| samples[j].y[i] - res[j][i];
            let rate = (fitted(k + 1) - fitted(k - 1)) / dt;
            num += res[k][i] * rate;
            den += rate * rate;
        }
    }
    if den > 0.0 {
        -num / den
    } else {
        0.0
    }
}

/// Lag-one autocorrelation of the residuals over consecutive kept samples, clamped to [0, 0.99].
#[allow(clippy::needless_range_loop)]
fn autocorrelation(res: &[[f64; 6]], kept: &[bool]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..res.len() {
        if !kept[k] {
            continue;
        }
        for i in 0..6 {
            den += res[k][i] * res[k][i];
            if k > 0 && kept[k - 1] {
                num += res[k][i] * res[k - 1][i];
            }
        }
    }
    if den > 0.0 {
        (num / den).clamp(0.0, 0.99)
    } else {
        0.0
    }
}

/// A fit with the held parameters fixed.
struct Fit {
    theta: DVector<f64>,
    /// Standard deviations of the physical parameters, held ones' effect included.
    std: Vec<f64>,
    vif: Vec<f64>,
    held: Vec<Held>,
    ss: f64,
    ss_tot: f64,
    rows: usize,
    condition: f64,
    rho: f64,
}

/// Symmetric eigen-decomposition of the unit-diagonal scaling of `n`: (scale, eigen).
fn scaled_eigen(n: &DMatrix<f64>) -> (DVector<f64>, nalgebra::SymmetricEigen<f64, nalgebra::Dyn>) {
    let d = DVector::from_fn(n.nrows(), |k, _| 1.0 / n[(k, k)].max(1e-300).sqrt());
    let c = DMatrix::from_fn(n.nrows(), n.ncols(), |r, q| n[(r, q)] * d[r] * d[q]);
    (d, c.symmetric_eigen())
}

/// Least squares with the held set grown until every free parameter is excited (VIF) and, when
/// `full`, determined (standard deviation within its limit); each hold is the worst parameter.
#[allow(clippy::needless_range_loop)]
fn fit(
    samples: &[Sample],
    kept: &[bool],
    gains: &[f64; 6],
    nom: &Nominal,
    st: &IdentifySettings,
    full: bool,
) -> Result<Fit> {
    let s = sums(samples, kept, gains);
    let mut held = [false; PARAMETERS];
    // Not asked for, the Stribeck friction is held at the file's value without a reason: the
    // file's, as known as the rest of the model.
    if st.stribeck_velocity_m_s.is_none() {
        for i in 0..6 {
            held[PER_LEG * i + 4] = true;
        }
    }
    let mut reasons: Vec<Held> = Vec::new();
    loop {
        let (m, h, free) = constraint(&held, nom);
        if free.is_empty() {
            return Err(Error::InvalidInput {
                what: "recording",
                rule: "excites none of the calibration's parameters; move the platform more: all axes, both ways, several poses",
            });
        }
        let nf = free.len();
        let mt = m.transpose();
        let gh = &s.ata * &h;
        let n = &mt * &s.ata * &m;
        let rhs = &mt * (&s.aty - &gh);
        let (d, eig) = scaled_eigen(&n);
        let lmax = eig.eigenvalues.max().max(1e-300);
        let lmin = eig.eigenvalues.min();
        let floor = lmax * 1e-15;
        let vif: Vec<f64> = (0..nf)
            .map(|j| {
                (0..nf)
                    .map(|l| eig.eigenvectors[(j, l)].powi(2) / eig.eigenvalues[l].max(floor))
                    .sum()
            })
            .collect();
        let hold = |held: &mut [bool; PARAMETERS], reasons: &mut Vec<Held>, k: usize, r| {
            held[k] = true;
            reasons.push(Held {
                parameter: k,
                value: nom.value(k),
                reason: r,
            });
            if k == PAYLOAD {
                for c in PAYLOAD + 1..PARAMETERS {
                    if !held[c] {
                        held[c] = true;
                        reasons.push(Held {
                            parameter: c,
                            value: nom.value(c),
                            reason: HoldReason::PayloadHeld,
                        });
                    }
                }
            }
        };
        let worst = (0..nf)
            .max_by(|&a, &b| vif[a].total_cmp(&vif[b]))
            .unwrap_or(0);
        if !(vif[worst] <= st.max_vif) {
            hold(
                &mut held,
                &mut reasons,
                free[worst],
                HoldReason::Collinear { vif: vif[worst] },
            );
            continue;
        }
        // Inverse of n through the scaled eigen-decomposition (well conditioned here).
        let c_inv = &eig.eigenvectors
            * DMatrix::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l.max(floor)))
            * eig.eigenvectors.transpose();
        let n_inv = DMatrix::from_fn(nf, nf, |r, q| c_inv[(r, q)] * d[r] * d[q]);
        let phi = &n_inv * &rhs;
        let theta = &m * &phi + &h;
        let res = residuals(samples, &theta, gains);
        let rho = autocorrelation(&res, kept);
        let ss: f64 = res
            .iter()
            .zip(kept)
            .filter(|(_, &k)| k)
            .map(|(r, _)| r.iter().map(|v| v * v).sum::<f64>())
            .sum();
        // Cluster-robust covariance over time blocks: N^-1 (sum u u^T) N^-1 B / (B - 1).
        let scores = block_scores(samples, kept, &res, gains, st.block_s);
        let blocks = scores.len();
        if blocks < 2 {
            return Err(Error::InvalidInput {
                what: "recording",
                rule: "is too short for an uncertainty: fewer than two blocks of block_s kept",
            });
        }
        let mut meat = DMatrix::<f64>::zeros(nf, nf);
        for u in &scores {
            let v = &mt * u;
            meat += &v * v.transpose();
        }
        meat *= blocks as f64 / (blocks - 1) as f64;
        let cov_phi = &n_inv * meat * &n_inv;
        let cov_theta = &m * cov_phi * &mt;
        let (values, mut std) = physical(&theta, &cov_theta, nom);
        // A held parameter is assumed within its limit of nominal: what moving it by that does
        // to the fitted ones is added to their uncertainty (collinear ones absorb it).
        for r in reasons.iter().filter(|_| full) {
            let k = r.parameter;
            let moved = nom.moved(k, nom.limit(k, st));
            let (m2, h2, _) = constraint(&held, &moved);
            let mt2 = m2.transpose();
            let n2 = &mt2 * &s.ata * &m2;
            let rhs2 = &mt2 * (&s.aty - &s.ata * &h2);
            let (d2, eig2) = scaled_eigen(&n2);
            let floor2 = eig2.eigenvalues.max().max(1e-300) * 1e-15;
            let c2 = &eig2.eigenvectors
                * DMatrix::from_diagonal(&eig2.eigenvalues.map(|l| 1.0 / l.max(floor2)))
                * eig2.eigenvectors.transpose();
            let phi2 = DMatrix::from_fn(nf, nf, |a, b| c2[(a, b)] * d2[a] * d2[b]) * rhs2;
            let (values2, _) = physical(&(&m2 * phi2 + h2), &cov_theta, &moved);
            for &j in &free {
                let shift = values2[j] - values[j];
                std[j] = std[j].hypot(if shift.is_finite() {
                    shift
                } else {
                    f64::INFINITY
                });
            }
        }
        // The currents' timing is known to a sample period at best: the fit's sensitivity to
        // shifting them by `timing_uncertainty_samples` joins the uncertainty.
        if full && st.timing_uncertainty_samples > 0.0 {
            let shift = timing_shift(samples, kept, gains, st.timing_uncertainty_samples);
            let phi2 = &phi + &n_inv * (&mt * shift);
            let (values2, _) = physical(&(&m * phi2 + &h), &cov_theta, nom);
            for &j in &free {
                let d = values2[j] - values[j];
                std[j] = std[j].hypot(if d.is_finite() { d } else { f64::INFINITY });
            }
        }
        let over = free
            .iter()
            .enumerate()
            .map(|(j, &k)| (j, k, std[k] / nom.limit(k, st)))
            .filter(|&(_, _, r)| full && !(r <= 1.0))
            .max_by(|a, b| a.2.total_cmp(&b.2));
        if let Some((_, k, _)) = over {
            let reason = HoldReason::Uncertain {
                std: std[k],
                limit: nom.limit(k, st),
            };
            hold(&mut held, &mut reasons, k, reason);
            continue;
        }
        let mut vif_all = vec![f64::NAN; PARAMETERS];
        for (j, &k) in free.iter().enumerate() {
            vif_all[k] = vif[j];
        }
        return Ok(Fit {
            theta,
            std,
            vif: vif_all,
            held: reasons,
            ss,
            ss_tot: s.yy - s.ysum * s.ysum / s.rows.max(1) as f64,
            rows: s.rows,
            condition: lmax / lmin.max(1e-300),
            rho,
        });
    }
}

/// Physical parameters and their standard deviations (delta method on the full covariance of
/// `theta`, so always >= 0) in [`PARAMETER_NAMES`] order.
fn physical(theta: &DVector<f64>, cov: &DMatrix<f64>, nom: &Nominal) -> (Vec<f64>, Vec<f64>) {
    let mut values = vec![0.0; PARAMETERS];
    let mut std = vec![0.0; PARAMETERS];
    let mut put = |k: usize, v: f64, grad: &[(usize, f64)]| {
        values[k] = v;
        let mut var = 0.0;
        for &(a, ga) in grad {
            for &(b, gb) in grad {
                var += ga * gb * cov[(a, b)];
            }
        }
        std[k] = if var.is_nan() {
            f64::INFINITY
        } else {
            var.max(0.0).sqrt()
        };
    };
    for i in 0..6 {
        let (kg, g) = (PER_LEG * i, theta[PER_LEG * i]);
        put(kg, 1.0 / g, &[(kg, -1.0 / (g * g))]);
        for k in [kg + 1, kg + 2, kg + 4] {
            put(k, theta[k] / g, &[(kg, -theta[k] / (g * g)), (k, 1.0 / g)]);
        }
        put(kg + 3, theta[kg + 3] / nom.fpa, &[(kg + 3, 1.0 / nom.fpa)]);
    }
    let dm = theta[PAYLOAD];
    put(PAYLOAD, dm, &[(PAYLOAD, 1.0)]);
    for c in 0..3 {
        let k = PAYLOAD + 1 + c;
        if dm != 0.0 {
            put(
                k,
                theta[k] / dm,
                &[(PAYLOAD, -theta[k] / (dm * dm)), (k, 1.0 / dm)],
            );
        } else {
            put(k, nom.com[c], &[(PAYLOAD, f64::INFINITY)]);
        }
    }
    (values, std)
}

/// Passes of the band filter's moving average ([`IdentifySettings::band_filter_s`]).
const BAND_PASSES: usize = 3;

/// The centred moving average of `2 half + 1` samples (shortened at the ends), `BAND_PASSES`
/// times over, of one channel in place (prefix sums in `scratch`).
fn moving_average(v: &mut [f64], half: usize, scratch: &mut Vec<f64>) {
    let m = v.len();
    for _ in 0..BAND_PASSES {
        scratch.clear();
        scratch.push(0.0);
        let mut acc = 0.0;
        for x in v.iter() {
            acc += x;
            scratch.push(acc);
        }
        for (k, x) in v.iter_mut().enumerate() {
            let (a, b) = (k.saturating_sub(half), (k + half + 1).min(m));
            *x = (scratch[b] - scratch[a]) / (b - a) as f64;
        }
    }
}

/// The same linear filter on every regressor column and on the currents: the relation stays
/// exact (the parameters are constant), the noise the differenced accelerations carry above
/// the band goes.
fn band_filter(samples: &mut [Sample], half: usize) {
    if half == 0 {
        return;
    }
    let (mut ch, mut scratch) = (vec![0.0; samples.len()], Vec::new());
    let mut each = |get: &dyn Fn(&Sample) -> f64, set: &mut dyn FnMut(&mut Sample, f64)| {
        for (c, s) in ch.iter_mut().zip(samples.iter()) {
            *c = get(s);
        }
        moving_average(&mut ch, half, &mut scratch);
        for (c, s) in ch.iter().zip(samples.iter_mut()) {
            set(s, *c);
        }
    };
    for i in 0..6 {
        for j in 0..PER_LEG {
            each(&|s| s.drive[i][j], &mut |s, v| s.drive[i][j] = v);
        }
        for j in 0..4 {
            each(&|s| s.payload[i][j], &mut |s, v| s.payload[i][j] = v);
        }
        each(&|s| s.y[i], &mut |s, v| s.y[i] = v);
    }
}

/// Samples whose windowed residual shows contact, widened, with short kept islands removed.
#[allow(clippy::needless_range_loop)]
fn contact_free(
    times: &[f64],
    res: &[[f64; 6]],
    kept: &[bool],
    st: &IdentifySettings,
) -> Vec<bool> {
    let m = res.len();
    let mut dts: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let dt = median(&mut dts).max(1e-12);
    let samples_of = |s: f64| (s / dt).round().max(0.0) as usize;
    let half = samples_of(st.window_s) / 2;
    // Centred moving average of each leg's residual (prefix sums).
    let mut prefix = vec![[0.0; 6]; m + 1];
    for k in 0..m {
        for i in 0..6 {
            prefix[k + 1][i] = prefix[k][i] + res[k][i];
        }
    }
    let z: Vec<[f64; 6]> = (0..m)
        .map(|k| {
            let (a, b) = (k.saturating_sub(half), (k + half + 1).min(m));
            core::array::from_fn(|i| (prefix[b][i] - prefix[a][i]) / (b - a) as f64)
        })
        .collect();
    let mut contact = vec![false; m];
    for i in 0..6 {
        let mut v: Vec<f64> = (0..m).filter(|&k| kept[k]).map(|k| z[k][i]).collect();
        let med = median(&mut v);
        let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
        let sigma = 1.4826 * median(&mut dev);
        for k in 0..m {
            if !((z[k][i] - med).abs() <= st.reject_sigmas * sigma) {
                contact[k] = true;
            }
        }
    }
    let widen = half + samples_of(st.margin_s);
    let mut out = vec![true; m];
    for k in (0..m).filter(|&k| contact[k]) {
        for o in out
            .iter_mut()
            .take((k + widen + 1).min(m))
            .skip(k.saturating_sub(widen))
        {
            *o = false;
        }
    }
    // Kept islands shorter than min_span between rejected spans (or the ends) go too.
    let min_len = samples_of(st.min_span_s).max(1);
    if out.iter().any(|&k| !k) {
        let mut k = 0;
        while k < m {
            if out[k] {
                let start = k;
                while k < m && out[k] {
                    k += 1;
                }
                if k - start < min_len {
                    out[start..k].iter_mut().for_each(|o| *o = false);
                }
            } else {
                k += 1;
            }
        }
    }
    out
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    v.select_nth_unstable_by(mid, f64::total_cmp);
    v[mid]
}

/// Runs of equal flags as `[start, end]` times, those with the flag `want`.
fn spans(times: &[f64], kept: &[bool], want: bool) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < kept.len() {
        if kept[k] == want {
            let start = k;
            while k < kept.len() && kept[k] == want {
                k += 1;
            }
            out.push([times[start], times[k - 1]]);
        } else {
            k += 1;
        }
    }
    out
}

/// Identifies the parameters from a recording (see the module doc) with the default
/// [`IdentifySettings`].
pub fn identify(
    model: &Model,
    time_s: &[f64],
    leg_lengths_m: &[PerLeg],
    currents_a: &[PerLeg],
    leg_rates_m_s: Option<&[PerLeg]>,
) -> Result<Identification> {
    identify_with(
        model,
        time_s,
        leg_lengths_m,
        currents_a,
        leg_rates_m_s,
        &IdentifySettings::default(),
    )
}

/// Identifies the parameters from a recording that may contain contact.
///
/// Fit, compute each sample's leg-force residuals, reject the samples whose windowed residual
/// lies beyond the robust noise level (contact: a force the friction model cannot explain),
/// refit on the rest; until the kept set settles. In each fit a parameter that the kept samples
/// do not excite (variance inflation above `max_vif`) or determine (standard deviation above
/// its limit) is held at its nominal value, the worst first, and reported.
///
/// Refused: fewer than 200 samples; a leg that never moves both ways faster than 20 times the
/// friction smoothing speed; fewer than `min_kept_fraction` of the samples contact-free, or a
/// rejection that does not settle; every parameter held; and a result the platform reader
/// would refuse (the error names the field).
pub fn identify_with(
    model: &Model,
    time_s: &[f64],
    leg_lengths_m: &[PerLeg],
    currents_a: &[PerLeg],
    leg_rates_m_s: Option<&[PerLeg]>,
    settings: &IdentifySettings,
) -> Result<Identification> {
    let prepare_with = |currents: &[PerLeg]| {
        prepare(
            model,
            time_s,
            leg_lengths_m,
            currents,
            leg_rates_m_s,
            settings,
        )
    };
    // The recording's checks first, as in `identify_stribeck_grid`: both refuse alike.
    let prepared = prepare_with(currents_a)?;
    let inv_vst = inverse_stribeck_velocity(model, settings.stribeck_velocity_m_s)?;
    // The first fit consumes its samples (the band filter runs in place): a lag to correct
    // prepares the recording again, with the currents shifted (keeping a copy for it would
    // double every call's peak memory; the grid keeps one anyway and shifts that).
    let shifted = |shift_s: f64| prepare_with(&shifted_currents(time_s, currents_a, shift_s));
    fit_correcting_lag(model, prepared, shifted, inv_vst, settings)
}

/// Identifies the parameters as [`identify_with`] does, once for each Stribeck velocity of
/// `stribeck_velocities_m_s` (each fitted as `settings.stribeck_velocity_m_s = Some(v)`),
/// with the work that does not depend on it (forward kinematics, the inverse dynamics and
/// the payload's columns of every sample) done once: what `stewart identify --stribeck auto`
/// runs. Each velocity's result is exactly (bit for bit) what [`identify_with`] returns for
/// it. The outer error is what no velocity can pass (the recording's checks); an inner one
/// refuses that velocity alone.
pub fn identify_stribeck_grid(
    model: &Model,
    time_s: &[f64],
    leg_lengths_m: &[PerLeg],
    currents_a: &[PerLeg],
    leg_rates_m_s: Option<&[PerLeg]>,
    settings: &IdentifySettings,
    stribeck_velocities_m_s: &[f64],
) -> Result<Vec<Result<Identification>>> {
    let prepared = prepare(
        model,
        time_s,
        leg_lengths_m,
        currents_a,
        leg_rates_m_s,
        settings,
    )?;
    Ok(stribeck_velocities_m_s
        .iter()
        .map(|&v| {
            let settings = IdentifySettings {
                stribeck_velocity_m_s: Some(v),
                ..*settings
            };
            let inv_vst = inverse_stribeck_velocity(model, Some(v))?;
            let shifted = |shift_s: f64| {
                let currents = shifted_currents(time_s, currents_a, shift_s);
                Ok(prepared.with_currents(time_s, &currents, leg_rates_m_s.is_some()))
            };
            fit_correcting_lag(model, prepared.clone(), shifted, inv_vst, &settings)
        })
        .collect())
}

/// [`fit_prepared`], and while the fit shows the currents lagging the positions by more
/// than [`IdentifySettings::lag_correction_samples`], the fit again on `shifted(s)` (the
/// recording prepared with its currents taken `s` later), `s` the lag found so far, until
/// what is left settles or [`MAX_LAG_REFITS`] have run. A refit that fails leaves the last
/// result (its lag reported as it was).
fn fit_correcting_lag(
    model: &Model,
    prepared: Prepared,
    shifted: impl Fn(f64) -> Result<Prepared>,
    inv_vst: f64,
    settings: &IdentifySettings,
) -> Result<Identification> {
    let limit = settings.lag_correction_samples;
    let mut id = fit_prepared(model, prepared, inv_vst, settings)?;
    let interval = id.sample_interval_s;
    let mut shift_s = 0.0;
    if id.current_lag_s.abs() > limit * interval {
        for _ in 0..MAX_LAG_REFITS {
            let next_s = shift_s + id.current_lag_s;
            let Ok(next) = shifted(next_s).and_then(|p| fit_prepared(model, p, inv_vst, settings))
            else {
                break;
            };
            (id, shift_s) = (next, next_s);
            if id.current_lag_s.abs() <= LAG_SETTLED_SAMPLES * interval {
                break;
            }
        }
    }
    id.current_shift_s = shift_s;
    id.current_lag_s += shift_s;
    Ok(id)
}

/// The currents taken `shift_s` later: each sample's current the recording's at `t + shift_s`,
/// linearly interpolated between samples and held at the ends (A).
fn shifted_currents(time_s: &[f64], currents_a: &[PerLeg], shift_s: f64) -> Vec<PerLeg> {
    let n = time_s.len().min(currents_a.len());
    let mut j = 0;
    (0..n)
        .map(|k| {
            let t = time_s[k] + shift_s;
            if t <= time_s[0] {
                return currents_a[0];
            }
            if t >= time_s[n - 1] {
                return currents_a[n - 1];
            }
            while time_s[j + 1] < t {
                j += 1;
            }
            while time_s[j] > t {
                j -= 1;
            }
            let w = (t - time_s[j]) / (time_s[j + 1] - time_s[j]);
            currents_a[j] * (1.0 - w) + currents_a[j + 1] * w
        })
        .collect()
}

/// The current (A) the regression pairs with the motion at sample `k` (from 2): with the
/// drives' rates, that sample's; else the mean of the two period-averaged currents around
/// the positions' centred difference, each weighted by the other's interval.
fn paired_current(time_s: &[f64], currents_a: &[PerLeg], rates_given: bool, k: usize) -> PerLeg {
    if rates_given {
        currents_a[k]
    } else {
        let (h1, h2) = (time_s[k - 1] - time_s[k - 2], time_s[k] - time_s[k - 1]);
        (currents_a[k] * h2 + currents_a[k - 1] * h1) / (h1 + h2)
    }
}

/// `1 / v_st`, s/m: of the velocity asked for (checked), else the platform file's.
fn inverse_stribeck_velocity(model: &Model, asked_m_s: Option<f64>) -> Result<f64> {
    Ok(match asked_m_s {
        None => model.inv_stribeck_velocity_s_m,
        Some(v) => 1.0 / crate::model::check_stribeck_velocity("stribeck_velocity", v)?,
    })
}

/// A recording turned into regression samples, before the band filter and without the
/// Stribeck column (it depends on `v_st`; [`fit_prepared`] fills it from the direction and
/// rate columns).
#[derive(Clone)]
struct Prepared {
    samples: Vec<Sample>,
    /// What the band filter leaves of the currents' white noise (see [`prepare`]).
    noise_gain: f64,
    /// The band filter's half width, samples.
    half: usize,
    /// The median sample interval, s.
    interval_s: f64,
    /// The nominal force per ampere of every leg, N/A.
    fpa: f64,
}

impl Prepared {
    /// These samples with the measured currents `currents_a` instead (the same recording's
    /// times and positions, the samples' from the third on).
    fn with_currents(&self, time_s: &[f64], currents_a: &[PerLeg], rates_given: bool) -> Self {
        let mut out = self.clone();
        for (s, k) in out.samples.iter_mut().zip(2..) {
            let current = paired_current(time_s, currents_a, rates_given, k);
            s.y = core::array::from_fn(|i| self.fpa * current[i]);
        }
        out
    }
}

/// The checks of the recording and the regression samples of [`identify_with`], all but the
/// Stribeck column (see [`Prepared`]).
fn prepare(
    model: &Model,
    time_s: &[f64],
    leg_lengths_m: &[PerLeg],
    currents_a: &[PerLeg],
    leg_rates_m_s: Option<&[PerLeg]>,
    settings: &IdentifySettings,
) -> Result<Prepared> {
    let n = time_s.len();
    if n < 200
        || leg_lengths_m.len() != n
        || currents_a.len() != n
        || leg_rates_m_s.is_some_and(|r| r.len() != n)
    {
        return Err(Error::InvalidInput {
            what: "recording",
            rule: "needs at least 200 samples and one row of each column per sample",
        });
    }
    if (1..n).any(|k| !(time_s[k] > time_s[k - 1])) {
        return Err(Error::InvalidInput {
            what: "time",
            rule: "must increase strictly",
        });
    }
    if !(settings.lag_correction_samples >= 0.0) {
        return Err(Error::InvalidParameter {
            field: "lag_correction",
            value: settings.lag_correction_samples,
            rule: "must be at least 0 sample periods (infinity: never correct)",
        });
    }
    let median_s = crate::recording::median_interval_s(time_s);
    crate::recording::check_timestamps(time_s, leg_lengths_m, median_s)?;
    // Legs outside the platform's stroke are another machine's, or an encoder's zero taken
    // elsewhere: fitted, a 5 cm offset gave a payload 11 sigma off, without a warning (a
    // hostile review). The margin is the encoders' resolution and more.
    let margin = 1e-3 * (model.max_length_m - model.min_length_m);
    for l in leg_lengths_m {
        for i in 0..6 {
            if !(l[i] >= model.min_length_m - margin && l[i] <= model.max_length_m + margin) {
                return Err(Error::InvalidLegParameter {
                    field: "leg_lengths",
                    leg: i + 1,
                    rule: "leaves the platform's stroke (legs.min_length .. legs.max_length): is it the recording's platform, and the encoders' zero its?",
                });
            }
        }
    }
    let act = model.actuator();
    let fpa = Nominal::of(&model.params).fpa;
    let m_r = crate::actuator::reflected_inertia_kg(act);
    let vs = model.smoothing_velocity_m_s;
    let mut data = model.data();
    let fk = FkSettings {
        condition_limit: f64::INFINITY,
        ..FkSettings::default()
    };
    let mut poses = Vec::with_capacity(n);
    let mut last = model.home;
    for l in leg_lengths_m {
        last = forward_kinematics(model, &mut data, l, &last, &fk)?.pose;
        poses.push(last);
    }
    let mut samples: Vec<Sample> = Vec::with_capacity(n);
    let (mut vmin, mut vmax) = (
        PerLeg::repeat(f64::INFINITY),
        PerLeg::repeat(f64::NEG_INFINITY),
    );
    let g = model.gravity_base;
    for k in 2..n {
        let current = paired_current(time_s, currents_a, leg_rates_m_s.is_some(), k);
        let (l_dot, l_ddot, pose, t) = match leg_rates_m_s {
            Some(r) => {
                let dt = time_s[k] - time_s[k - 1];
                let p = Pose::new(
                    (poses[k].position_base + poses[k - 1].position_base) * 0.5,
                    poses[k].rotation,
                );
                (
                    (leg_lengths_m[k] - leg_lengths_m[k - 1]) / dt,
                    (r[k] - r[k - 1]) / dt,
                    p,
                    time_s[k],
                )
            }
            None => {
                let (h1, h2) = (time_s[k - 1] - time_s[k - 2], time_s[k] - time_s[k - 1]);
                let (l0, l1, l2) = (leg_lengths_m[k - 2], leg_lengths_m[k - 1], leg_lengths_m[k]);
                (
                    (l2 - l0) / (h1 + h2),
                    ((l2 - l1) / h2 - (l1 - l0) / h1) * (2.0 / (h1 + h2)),
                    poses[k - 1],
                    time_s[k - 1],
                )
            }
        };
        update_position(model, &mut data, &pose);
        let twist = solve(&data.jacobian, &l_dot)?;
        update_velocity(model, &mut data, &pose, &twist);
        let jdot = leg_accelerations(&data, &TwistRate::zeros());
        let rate = solve(&data.jacobian, &(l_ddot - jdot))?;
        let f_nom = crate::dynamics::inverse_dynamics(
            model,
            &mut data,
            &pose,
            &twist,
            &rate,
            &Wrench::zeros(),
        )?;
        // Payload regressor columns (wrench the legs must add), then in leg space.
        let a_p = linear(&rate);
        let alpha = angular(&rate);
        let w = angular(&twist);
        let cols: [Wrench; 4] = core::array::from_fn(|j| {
            if j == 0 {
                six(&(a_p - g), &Vector3::zeros())
            } else {
                let e = pose.rotation * Vector3::ith(j - 1, 1.0);
                six(
                    &(alpha.cross(&e) + w.cross(&w.cross(&e))),
                    &e.cross(&(a_p - g)),
                )
            }
        });
        let mut pay = [PerLeg::zeros(); 4];
        for j in 0..4 {
            pay[j] = solve_transpose(&data.jacobian, &cols[j])?;
        }
        samples.push(Sample {
            t,
            drive: core::array::from_fn(|i| {
                // The Stribeck column (4) is `fit_prepared`'s.
                [
                    f_nom[i] + m_r * l_ddot[i],
                    libm::tanh(l_dot[i] / vs),
                    l_dot[i],
                    1.0,
                    0.0,
                ]
            }),
            payload: core::array::from_fn(|i| core::array::from_fn(|j| pay[j][i])),
            y: core::array::from_fn(|i| fpa * current[i]),
        });
        for i in 0..6 {
            vmin[i] = vmin[i].min(l_dot[i]);
            vmax[i] = vmax[i].max(l_dot[i]);
        }
    }
    for i in 0..6 {
        if !(vmin[i] < -20.0 * vs && vmax[i] > 20.0 * vs) {
            return Err(Error::InvalidLegParameter {
                field: "recording",
                leg: i + 1,
                rule: "the leg must move both ways faster than 20 times actuator.friction_smoothing_velocity (the platform file's, 1 mm/s by default: 20 mm/s) to identify its friction: record a faster motion, or on a machine whose legs are that slow give its friction law's own smoothing velocity in the platform file",
            });
        }
    }
    let mut dts: Vec<f64> = samples.windows(2).map(|w| w[1].t - w[0].t).collect();
    let interval_s = median(&mut dts);
    let half = 0.5 * settings.band_filter_s / interval_s.max(1e-12);
    // A filter as long as the recording leaves nothing to fit (and a huge one would ask for
    // memory without bound: 1e9 s aborted the interpreter, a hostile review).
    if !(half.is_finite() && half >= 0.0 && 2.0 * half + 1.0 <= 0.1 * samples.len() as f64) {
        return Err(Error::InvalidParameter {
            field: "band_filter",
            value: settings.band_filter_s,
            rule: "must be at least 0 s and span at most a tenth of the recording's samples",
        });
    }
    let half = half.round() as usize;
    // What the filter leaves of the currents' white noise (rms, as a fraction of what the
    // unfiltered regression sees: one current, or the mean of two), so that the residuals are
    // reported, and checked against the sensor's noise, as before the filter.
    let noise_gain = {
        let mut v = vec![0.0; 2 * BAND_PASSES * half + 3];
        let mid = BAND_PASSES * half + 1;
        let taps: &[f64] = if leg_rates_m_s.is_some() {
            &[1.0]
        } else {
            &[0.5, 0.5]
        };
        v[mid..mid + taps.len()].copy_from_slice(taps);
        let before = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        moving_average(&mut v, half, &mut Vec::new());
        v.iter().map(|x| x * x).sum::<f64>().sqrt() / before
    };
    Ok(Prepared {
        samples,
        noise_gain,
        half,
        interval_s,
        fpa,
    })
}

/// The fit of [`identify_with`] on prepared samples, with Stribeck velocity `1 / inv_vst`:
/// its column, the band filter, the rejection rounds, the checks of the result.
fn fit_prepared(
    model: &Model,
    prepared: Prepared,
    inv_vst: f64,
    settings: &IdentifySettings,
) -> Result<Identification> {
    let Prepared {
        mut samples,
        noise_gain,
        half,
        interval_s,
        fpa,
    } = prepared;
    for s in &mut samples {
        for d in &mut s.drive {
            // exp(-(l_dot / v_st)^2) tanh(l_dot / v_s), from the rate and direction columns.
            let bell = d[2] * inv_vst;
            d[4] = libm::exp(-bell * bell) * d[1];
        }
    }
    band_filter(&mut samples, half);
    let nom = Nominal::of(&model.params);
    let times: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let m = samples.len();
    let mut kept = vec![true; m];
    let mut result = None;
    // Rounds hold only what is not excited at all until the rejection settles; then the full
    // checks, and the rejection must still hold with that fit.
    let mut full = false;
    for round in 1..=settings.max_iterations.max(1) {
        if kept.iter().filter(|&&k| k).count() < 200 {
            break;
        }
        // The payload's force is scaled by each leg's g_i too (a bilinear term): solve the
        // linear problem with the payload columns scaled by the last estimate of g, a few times.
        let mut gains = [1.0; 6];
        let mut last = None;
        for _ in 0..4 {
            let f = fit(&samples, &kept, &gains, &nom, settings, full)?;
            gains = core::array::from_fn(|i| f.theta[PER_LEG * i]);
            last = Some(f);
        }
        let f = last.ok_or(Error::InvalidInput {
            what: "recording",
            rule: "no samples",
        })?;
        let gains: [f64; 6] = core::array::from_fn(|i| f.theta[PER_LEG * i]);
        let res = residuals(&samples, &f.theta, &gains);
        let next = contact_free(&times, &res, &kept, settings);
        // With the full checks, or after half the rounds, a span once rejected stays
        // rejected: the rounds end (the kept set can only shrink).
        let next: Vec<bool> = if full || 2 * round > settings.max_iterations {
            kept.iter().zip(&next).map(|(a, b)| *a && *b).collect()
        } else {
            next
        };
        if next == kept {
            if full {
                result = Some((f, res, round));
                break;
            }
            full = true;
            continue;
        }
        kept = next;
    }
    let Some((f, res, iterations)) = result else {
        return Err(Error::InvalidInput {
            what: "recording",
            rule: "the contact rejection did not settle (too much of it shows contact, a leg-force residual the friction model cannot explain); record free motion",
        });
    };
    let used = kept.iter().filter(|&&k| k).count();
    if (used as f64) < settings.min_kept_fraction * m as f64 {
        return Err(Error::InvalidInput {
            what: "recording",
            rule: "too little of it is contact-free (a leg-force residual the friction model cannot explain in more than min_kept_fraction of the samples); record free motion",
        });
    }
    let (values, _) = physical(&f.theta, &DMatrix::zeros(PARAMETERS, PARAMETERS), &nom);
    let std = f.std.clone();
    // Not fitted, the platform file's Stribeck term is kept as it was (its calibration's, else
    // the actuator section's through the reader); fitted, per leg with the velocity used.
    let file_cal = model.params.calibration.as_ref();
    let mut cal = match settings.stribeck_velocity_m_s {
        None => CalibrationParams {
            stribeck_friction: file_cal.and_then(|c| c.stribeck_friction),
            stribeck_velocity: file_cal.and_then(|c| c.stribeck_velocity),
            ..CalibrationParams::default()
        },
        Some(v) => CalibrationParams {
            stribeck_friction: Some(core::array::from_fn(|i| values[PER_LEG * i + 4])),
            stribeck_velocity: Some(v),
            ..CalibrationParams::default()
        },
    };
    for i in 0..6 {
        cal.torque_constant_scale[i] = values[PER_LEG * i];
        cal.coulomb_friction[i] = values[PER_LEG * i + 1];
        cal.viscous_friction[i] = values[PER_LEG * i + 2];
        cal.current_offset[i] = values[PER_LEG * i + 3];
    }
    let payload_held = f.held.iter().any(|h| h.parameter == PAYLOAD);
    let mut std = std;
    let mut com = [
        values[PAYLOAD + 1],
        values[PAYLOAD + 2],
        values[PAYLOAD + 3],
    ];
    for h in &f.held {
        std[h.parameter] = 0.0;
        if h.parameter > PAYLOAD {
            com[h.parameter - PAYLOAD - 1] = h.value;
        }
    }
    if payload_held {
        com = nom.com;
    }
    let mut noise: Vec<f64> = (0..6)
        .map(|i| {
            let mut v: Vec<f64> = (0..m).filter(|&k| kept[k]).map(|k| res[k][i]).collect();
            let med = median(&mut v);
            let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
            1.4826 * median(&mut dev) / fpa
        })
        .collect();
    let current_lag_s = current_lag(&samples, &res, &kept);
    let id = Identification {
        current_lag_s,
        current_shift_s: 0.0,
        sample_interval_s: interval_s,
        calibration: cal,
        payload_mass_kg: values[PAYLOAD],
        payload_com_platform_m: com,
        std,
        vif: f.vif,
        held: f.held,
        rms_residual_a: (f.ss / f.rows.max(1) as f64).sqrt() / fpa / noise_gain,
        noise_a: median(&mut noise) / noise_gain,
        residual_autocorrelation: f.rho,
        r_squared: if f.ss_tot > 0.0 {
            1.0 - f.ss / f.ss_tot
        } else {
            0.0
        },
        samples: used,
        samples_total: m,
        condition: f.condition,
        used_spans: spans(&times, &kept, true),
        rejected_spans: spans(&times, &kept, false),
        iterations,
    };
    let sensor = model.params.sensing.current_noise_std;
    if sensor > 0.0 && !(id.rms_residual_a <= settings.max_noise_ratio * sensor) {
        return Err(Error::InvalidParameter {
            field: "recording",
            value: id.rms_residual_a / sensor,
            rule: "its RMS residual over the samples used, the value times sensing.current_noise_std, exceeds max_noise_ratio: the model does not explain the recording (unmodelled dynamics, a sample rate too low for differenced accelerations, or contact throughout); nothing is calibrated",
        });
    }
    if id.std.iter().any(|s| !(*s >= 0.0)) {
        return Err(Error::InvalidInput {
            what: "recording",
            rule: "gives a parameter without a finite uncertainty",
        });
    }
    // A current that reads against its leg's force fits a negative torque-constant factor,
    // which the reader would refuse as "must be finite (friction >= 0 ...)": name the sign
    // (a drive reporting the current the other way round, a hostile review).
    if let Some(i) = (0..6).find(|&i| id.calibration.torque_constant_scale[i] < 0.0) {
        return Err(Error::InvalidLegParameter {
            field: "motor_current",
            leg: i + 1,
            rule: "reads against the leg's force (a negative torque-constant factor fitted): is the current's sign the drive's? Negate it where the drive reports it the other way",
        });
    }
    // What the platform reader would refuse is refused here, before anything is written.
    Model::new(calibrated_params(&model.params, &id))?;
    Ok(id)
}

/// The platform's parameters with an identification applied: payload added to the platform's
/// mass and CoM (its inertia unchanged), and the per-leg calibration set.
pub fn calibrated_params(nominal: &ModelParams, id: &Identification) -> ModelParams {
    let mut p = nominal.clone();
    let m0 = p.platform.mass;
    let m1 = m0 + id.payload_mass_kg;
    for j in 0..3 {
        p.platform.com[j] =
            (m0 * p.platform.com[j] + id.payload_mass_kg * id.payload_com_platform_m[j]) / m1;
    }
    p.platform.mass = m1;
    p.calibration = Some(id.calibration);
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dense normal equations, `ata += a a^T` and `aty += a y` per row, as `sums` was
    /// first written.
    fn dense_sums(samples: &[Sample], kept: &[bool], gains: &[f64; 6]) -> (Vec<f64>, Vec<f64>) {
        let mut ata = vec![0.0; PARAMETERS * PARAMETERS];
        let mut aty = vec![0.0; PARAMETERS];
        for s in samples.iter().zip(kept).filter(|(_, &k)| k).map(|(s, _)| s) {
            for i in 0..6 {
                let row = full_row(s, i, gains);
                let idx: [usize; PER_LEG + 4] = core::array::from_fn(|j| {
                    if j < PER_LEG {
                        PER_LEG * i + j
                    } else {
                        PAYLOAD + j - PER_LEG
                    }
                });
                for &a in &idx {
                    aty[a] += row[a] * s.y[i];
                    for &b in &idx {
                        ata[a * PARAMETERS + b] += row[a] * row[b];
                    }
                }
            }
        }
        (ata, aty)
    }

    #[test]
    fn shifted_currents_interpolate_between_samples_and_hold_the_ends() {
        // Uneven sampling; a current linear in time is shifted exactly.
        let time: Vec<f64> = (0..50)
            .map(|k| 0.01 * k as f64 + 1e-4 * (k % 3) as f64)
            .collect();
        let line = |t: f64| PerLeg::from_fn(|i, _| 0.5 + (i as f64 + 1.0) * t);
        let currents: Vec<PerLeg> = time.iter().map(|&t| line(t)).collect();
        assert_eq!(shifted_currents(&time, &currents, 0.0), currents);
        for shift in [0.0037, -0.0213, 0.01] {
            let out = shifted_currents(&time, &currents, shift);
            for (k, c) in out.iter().enumerate() {
                let t = (time[k] + shift).clamp(time[0], time[49]);
                assert!(
                    (c - line(t)).abs().max() < 1e-12,
                    "shift {shift}, sample {k}"
                );
            }
        }
        let far = shifted_currents(&time, &currents, 10.0);
        assert!(far.iter().all(|c| *c == currents[49]));
    }

    #[test]
    fn the_blocked_sums_are_the_dense_sums_to_the_bit() {
        // Values of many magnitudes, so that a change in the order of the additions shows.
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let unit = (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            unit * libm::exp(8.0 * unit)
        };
        let samples: Vec<Sample> = (0..500)
            .map(|k| Sample {
                t: k as f64,
                drive: core::array::from_fn(|_| core::array::from_fn(|_| next())),
                payload: core::array::from_fn(|_| core::array::from_fn(|_| next())),
                y: core::array::from_fn(|_| next()),
            })
            .collect();
        let kept: Vec<bool> = (0..500).map(|k| k % 7 != 3).collect();
        let gains = [1.01, 0.97, 1.0, 1.03, 0.99, 1.02];
        let s = sums(&samples, &kept, &gains);
        let (ata, aty) = dense_sums(&samples, &kept, &gains);
        for a in 0..PARAMETERS {
            assert_eq!(s.aty[a].to_bits(), aty[a].to_bits(), "aty[{a}]");
            for b in 0..PARAMETERS {
                let dense = ata[a * PARAMETERS + b];
                assert_eq!(s.ata[(a, b)].to_bits(), dense.to_bits(), "ata[{a}, {b}]");
            }
        }
        assert_eq!(s.rows, 6 * kept.iter().filter(|&&k| k).count());
    }
}
