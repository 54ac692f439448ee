//! A generalized-momentum observer of the external load (after De Luca and Mattone), in leg
//! space for the closed-chain platform. Needs leg velocities, not accelerations.
//!
//! With the leg-space model `(M_l + M_r) l_ddot + Q_l l_dot + G_l = f_drive - F_f(l_dot) + f_ext`
//! (equation 28 with the drives' reflected inertia `M_r` and friction `F_f`, and `f_ext = J^-T
//! W_ext` the external wrench seen at the legs), the momentum `p = (M_l + M_r) l_dot` obeys
//! `p_dot = f_drive - F_f - Q_l l_dot - G_l + M_l_dot l_dot + f_ext`. The observer
//! `r_dot = K (p_dot - [known part] - r)` makes the residual r follow `f_ext` with a first-order
//! lag of bandwidth K. Discretely, per sample interval: the known part at the interval's middle,
//! `p_dot` as `(p_k - p_{k-1}) / dt`, and the first-order lag applied exactly
//! (`r_k = a r_{k-1} + (1 - a) raw_k`, `a = exp(-K dt)`), stable at any sample period. The
//! current is the drives' period average, matching `(p_k - p_{k-1}) / dt`, the period's mean of
//! `p_dot`, exactly when the velocities are instantaneous (the drives'); from positions they are
//! the interval means, good to second order.

use super::observer::EstimatorInput;
use crate::actuator::reflected_inertia_kg;
use crate::data::Data;
use crate::dynamics::joint_space_terms_inverted;
use crate::error::Result;
use crate::model::Model;
use crate::pose::{PerLeg, Pose};
use nalgebra::Matrix6;

/// The leg-space balance at one instant, shared by the momentum-type observers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegBalance {
    /// `M_l + M_r`, kg.
    pub mass: Matrix6<f64>,
    /// `p = (M_l + M_r) l_dot`, N s.
    pub momentum: PerLeg,
    /// Known forces without the drive, the friction and the `M_dot l_dot` term:
    /// `-Q_l l_dot - G_l`, N (the friction is taken over the interval,
    /// [`PreviousBalance::interval_known`]).
    pub known: PerLeg,
    /// Drive forces from the measured currents less their offsets, N.
    pub drive: PerLeg,
}

/// The leg-space balance at `pose` with leg rates (m/s) and currents (A).
pub(crate) fn leg_balance(
    model: &Model,
    data: &mut Data,
    pose: &Pose,
    leg_rates_m_s: &PerLeg,
    currents_a: &PerLeg,
    reuse: bool,
) -> Result<LegBalance> {
    // The joint-space terms take the platform twist: from the leg rates through J^-1 (one
    // factorization of J for that solve; the terms' J^-1 the one forward kinematics' condition
    // bound left with it at this pose, if it did). With `reuse`, the position stage in `data`
    // if it is at `pose` (`update_position_reusing`).
    crate::kinematics::update_position_reusing(model, data, pose, reuse);
    let (lu, j_inv) = crate::kinematics::factor_and_invert_jacobian(data)?;
    let twist = lu.solve_finite(leg_rates_m_s)?;
    let terms = joint_space_terms_inverted(model, data, &j_inv, &twist)?;
    let mass =
        terms.mass_kg + Matrix6::from_diagonal_element(reflected_inertia_kg(model.actuator()));
    let known = -terms.velocity_n - terms.gravity_n;
    let drive = PerLeg::from_fn(|i, _| {
        let d = &model.leg_drives[i];
        (currents_a[i] - d.current_offset_a) * d.force_per_amp_n_a
    });
    Ok(LegBalance {
        mass,
        momentum: mass * leg_rates_m_s,
        known,
        drive,
    })
}

/// The previous sample's balance, for the known part over the interval that ends now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PreviousBalance {
    mass: Matrix6<f64>,
    known: PerLeg,
    velocity: PerLeg,
    lengths: PerLeg,
}

impl PreviousBalance {
    pub(crate) fn zero() -> Self {
        Self {
            mass: Matrix6::zeros(),
            known: PerLeg::zeros(),
            velocity: PerLeg::zeros(),
            lengths: PerLeg::zeros(),
        }
    }

    /// Known forces over the interval of `dt_s` seconds to `now` (N): the known part at the
    /// interval's middle, the friction's mean over the interval ([`interval_friction`], its
    /// viscous part at the legs' travel from `self`'s lengths to `leg_lengths_m`, m, over `dt_s`),
    /// `M_dot l_dot` by the change of the mass matrix, and the drive force (the
    /// period-averaged current covers the interval); with each leg's Coulomb direction over the
    /// interval ([`interval_mean_tanh`]), for the adaptation's interval regressor.
    pub(crate) fn interval_known(
        &self,
        model: &Model,
        now: &LegBalance,
        leg_rates_m_s: &PerLeg,
        leg_lengths_m: &PerLeg,
        dt_s: f64,
    ) -> (PerLeg, PerLeg) {
        let v_mid = (leg_rates_m_s + self.velocity) * 0.5;
        let m_dot_v = (now.mass - self.mass) / dt_s * v_mid;
        let v_mean = (leg_lengths_m - self.lengths) / dt_s;
        let vs = model.smoothing_velocity_m_s;
        let direction = PerLeg::from_fn(|i, _| {
            interval_mean_tanh(vs, self.velocity[i], leg_rates_m_s[i], v_mean[i])
        });
        let friction = PerLeg::from_fn(|i, _| {
            let stribeck = if model.leg_drives[i].stribeck_n == 0.0 {
                0.0
            } else {
                interval_mean_stribeck(
                    vs,
                    model.inv_stribeck_velocity_s_m,
                    self.velocity[i],
                    leg_rates_m_s[i],
                    v_mean[i],
                )
            };
            interval_friction(model, i, direction[i], stribeck, v_mean[i])
        });
        (
            (now.known + self.known) * 0.5 - friction + m_dot_v + now.drive,
            direction,
        )
    }

    /// Keeps `now` for the next interval.
    pub(crate) fn remember(
        &mut self,
        now: &LegBalance,
        leg_rates_m_s: &PerLeg,
        leg_lengths_m: &PerLeg,
    ) {
        self.mass = now.mass;
        self.known = now.known;
        self.velocity = *leg_rates_m_s;
        self.lengths = *leg_lengths_m;
    }
}

/// Leg `i`'s friction (N, [`Model::leg_friction_force`]) averaged over an interval with the
/// mean rate `mean_m_s` (m/s, the leg's travel over the interval divided by its length) and the
/// Coulomb direction's mean `coulomb_direction` over it ([`interval_mean_tanh`], over the rate's
/// quadratic through the two ends with that mean): the viscous part's mean is exactly `b` times
/// the mean rate, whatever the rate did within the interval; the Coulomb part's is `c` times the
/// direction's.
///
/// The viscous part at the ends' average rate, taken before, is wrong by `b` times the
/// difference between that average and the travel's: within a 50 Hz period the drives'
/// velocity is no ramp. On a machine whose viscous friction is large against its legs' inertia
/// (the bench's 3 kg hexapod, 500 N s/m per leg and 15 kg of reflected inertia) the difference,
/// through the estimate and a light impedance (5 kg, 20 rad/s), kept the legs oscillating at the
/// Nyquist rate once a push opened the gate (fz swinging 40 N a sample, `contact_force_limit`;
/// test `test_viscous_friction_over_a_period_is_taken_at_the_legs_mean_rate`). The Coulomb part
/// over a ramp, with the viscous part at the travel, left the reference platform's legs
/// stepping 7 / 9 mm/s a sample at 50 Hz (momentum / Kalman, quiet quantized current sensor,
/// the gate's deadband at zero); over the quadratic, 3 mm/s, as the paper method's 4.5.
///
/// The average of the two ends, taken before either, is wrong by up to the whole Coulomb force
/// where the rate crosses `v_s` (1 mm/s) within the interval: a leg reversing, or a loop's
/// motion around its reversal. At 50 Hz that error, through the estimate and the admittance,
/// kept the legs reversing: the momentum-type observers oscillated at 50 Hz once the contact
/// gate let them through (z 10-12 mm peak to peak, the legs' rates stepping 30 mm/s a sample, on
/// the reference platform without noise and friction mismatch; without Coulomb friction
/// 0.07 mm).
///
/// The platform file's Stribeck term, if any, is `F_st` times `stribeck_shape`, the mean of
/// `exp(-(v / v_st)^2) tanh(v / v_s)` over the interval ([`interval_mean_stribeck`]; 0 without
/// one).
pub(crate) fn interval_friction(
    model: &Model,
    i: usize,
    coulomb_direction: f64,
    stribeck_shape: f64,
    mean_m_s: f64,
) -> f64 {
    let d = &model.leg_drives[i];
    d.coulomb_n * coulomb_direction + d.stribeck_n * stribeck_shape + d.viscous_n_s_m * mean_m_s
}

/// Beyond this many Stribeck velocities `exp(-(v / v_st)^2)` is below 1e-15.
pub(crate) const STRIBECK_FAR: f64 = 6.0;

/// The mean of the Stribeck term's shape `exp(-(v / v_st)^2) tanh(v / v_s)` ([`Model::
/// leg_friction_force`]; `v_s` in m/s, `inv_vst_s_m = 1 / v_st` in s/m) over an interval along
/// the rate's quadratic of [`interval_mean_tanh`] (ends `v0_m_s`, `v1_m_s`, mean `mean_m_s`,
/// m/s): in its [`QUADRATIC_PIECES`] straight pieces, each `tanh`'s exact mean over the piece
/// times the bell at the piece's middle (the bell is smooth where `v_st` is well above `v_s`,
/// as on a ball screw: 10 mm/s against 1 mm/s); 0 where the rate stays beyond
/// [`STRIBECK_FAR`] `v_st` on one side.
pub(crate) fn interval_mean_stribeck(
    vs_m_s: f64,
    inv_vst_s_m: f64,
    v0_m_s: f64,
    v1_m_s: f64,
    mean_m_s: f64,
) -> f64 {
    let q = RateQuadratic::new(v0_m_s, v1_m_s, mean_m_s);
    let at = |s: f64| q.at(s);
    if one_side([v0_m_s, v1_m_s, q.extremum()], STRIBECK_FAR / inv_vst_s_m).is_some() {
        return 0.0;
    }
    let n = QUADRATIC_PIECES as f64;
    let (mut xa, mut la) = (v0_m_s / vs_m_s, ln_cosh(v0_m_s / vs_m_s));
    let mut sum = 0.0;
    for k in 1..=QUADRATIC_PIECES {
        let xb = at(k as f64 / n) / vs_m_s;
        let lb = ln_cosh(xb);
        let bell = at((k as f64 - 0.5) / n);
        sum += ramp_mean_tanh(xa, la, xb, lb) * crate::model::stribeck_shape(bell, inv_vst_s_m);
        (xa, la) = (xb, lb);
    }
    sum / n
}

/// Pieces of the rate's quadratic over an interval in [`interval_mean_tanh`].
const QUADRATIC_PIECES: usize = 16;

/// The mean of `tanh(v / v_s)` (`v_s` in m/s) over an interval whose rate goes from `v0_m_s` to
/// `v1_m_s` (m/s) with the mean `mean_m_s` (m/s): along the quadratic
/// `v(s) = v0 + (v1 - v0) s + 6 (mean - (v0 + v1) / 2) s (1 - s)`, `s` in [0, 1] (the one through
/// both ends with that mean), in [`QUADRATIC_PIECES`] straight pieces, each exact:
/// `v_s (ln cosh(v_b / v_s) - ln cosh(v_a / v_s)) / (v_b - v_a)`. A ramp (mean at the ends'
/// average) is one piece.
pub(crate) fn interval_mean_tanh(vs_m_s: f64, v0_m_s: f64, v1_m_s: f64, mean_m_s: f64) -> f64 {
    let q = RateQuadratic::new(v0_m_s, v1_m_s, mean_m_s);
    let (x0, x1) = (v0_m_s / vs_m_s, v1_m_s / vs_m_s);
    if !(q.bump.abs() > 1e-9 * vs_m_s) {
        return ramp_mean_tanh(x0, ln_cosh(x0), x1, ln_cosh(x1));
    }
    let at = |s: f64| q.at(s) / vs_m_s;
    // Beyond 19 `v_s` on one side all along (the ends and the extremum between), `tanh` is
    // +-1 to 1e-16: most samples, without the pieces.
    if let Some(sign) = one_side([x0, x1, q.extremum() / vs_m_s], FAR) {
        return sign;
    }
    let n = QUADRATIC_PIECES as f64;
    let mut sum = 0.0;
    // `ln cosh` only where a piece needs it (not beyond FAR on one side), each point's once.
    let (mut xa, mut la) = (x0, f64::NAN);
    for k in 1..=QUADRATIC_PIECES {
        let xb = at(k as f64 / n);
        let mut lb = f64::NAN;
        sum += if xa > FAR && xb > FAR {
            1.0
        } else if xa < -FAR && xb < -FAR {
            -1.0
        } else {
            if la.is_nan() {
                la = ln_cosh(xa);
            }
            lb = ln_cosh(xb);
            ramp_mean_tanh(xa, la, xb, lb)
        };
        (xa, la) = (xb, lb);
    }
    sum / n
}

/// A leg's rate over an interval as [`interval_mean_tanh`] takes it, m/s: the quadratic in the
/// interval's fraction `s` through its ends `v0`, `v1` with the interval's mean.
#[derive(Debug, Clone, Copy)]
struct RateQuadratic {
    v0: f64,
    v1: f64,
    /// The quadratic's excess over the straight line, `6 (mean - (v0 + v1) / 2)`.
    bump: f64,
}

impl RateQuadratic {
    fn new(v0_m_s: f64, v1_m_s: f64, mean_m_s: f64) -> Self {
        Self {
            v0: v0_m_s,
            v1: v1_m_s,
            bump: 6.0 * (mean_m_s - 0.5 * (v0_m_s + v1_m_s)),
        }
    }

    /// The rate at fraction `s` of the interval.
    #[inline]
    fn at(&self, s: f64) -> f64 {
        self.v0 + (self.v1 - self.v0) * s + self.bump * s * (1.0 - s)
    }

    /// The rate at its extremum within the interval, or at its start if it has none there.
    fn extremum(&self) -> f64 {
        let turn = if self.bump != 0.0 {
            0.5 + (self.v1 - self.v0) / (2.0 * self.bump)
        } else {
            f64::NAN
        };
        if (0.0..=1.0).contains(&turn) {
            self.at(turn)
        } else {
            self.v0
        }
    }
}

/// The side (+1 or -1) on which all of `values` lie beyond `far`, if they do.
fn one_side(values: [f64; 3], far: f64) -> Option<f64> {
    [1.0, -1.0]
        .into_iter()
        .find(|&sign| values.iter().all(|&v| sign * v > far))
}

/// Beyond this many `v_s`, `tanh` is +-1 to 1e-16 (see [`ln_cosh`]).
const FAR: f64 = 19.0;

/// The mean of `tanh x` over a straight piece from `xa` to `xb`, with their `ln cosh`
/// (`la`, `lb`): `(lb - la) / (xb - xa)`; `tanh` at the middle for a piece too short for it;
/// the sign for one beyond [`FAR`] on one side.
fn ramp_mean_tanh(xa: f64, la: f64, xb: f64, lb: f64) -> f64 {
    if xa > FAR && xb > FAR {
        1.0
    } else if xa < -FAR && xb < -FAR {
        -1.0
    } else if (xb - xa).abs() > 1e-6 {
        (lb - la) / (xb - xa)
    } else {
        libm::tanh(0.5 * (xa + xb))
    }
}

/// `ln cosh x` without overflow: `|x| + ln(1 + exp(-2 |x|)) - ln 2`; beyond `|x| = 19` the
/// middle term is below 1e-16 of it and is left out (a leg moving faster than 19 `v_s`: most
/// samples, without an exponential and a logarithm).
fn ln_cosh(x: f64) -> f64 {
    let a = x.abs();
    if a > 19.0 {
        a - core::f64::consts::LN_2
    } else {
        a + libm::log1p(libm::exp(-2.0 * a)) - core::f64::consts::LN_2
    }
}

/// The momentum observer's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumObserver {
    bandwidth_rad_s: f64,
    residual_n: PerLeg,
    momentum: PerLeg,
    previous: PreviousBalance,
    samples: u32,
    /// The residual carries on after a [`MomentumObserver::resync`] (not restarted from zero).
    warm: bool,
}

/// One step's result of a momentum-type observer (this one, and
/// [`super::wrench_kalman::WrenchKalman`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegForceEstimate {
    /// External force per leg (`J^-T W_ext`), N; zero until the observer is ready.
    pub leg_forces_n: PerLeg,
    /// Its variance per leg, N^2 (from the current noise, or the filter's covariance;
    /// infinite until ready).
    pub variance_n2: PerLeg,
    /// Each leg's Coulomb direction `tanh(v / v_s)` averaged over the interval the friction was
    /// taken over (`interval_mean_tanh`; NaN until there is one): the adaptation's interval
    /// regressor takes the same.
    pub coulomb_direction: PerLeg,
}

impl MomentumObserver {
    /// An observer with bandwidth K (rad/s, > 0; checked by the caller's params).
    pub fn new(bandwidth_rad_s: f64) -> Self {
        Self {
            bandwidth_rad_s,
            residual_n: PerLeg::zeros(),
            momentum: PerLeg::zeros(),
            previous: PreviousBalance::zero(),
            samples: 0,
            warm: false,
        }
    }

    /// Drop the history, keep the residual: the next sample starts the momentum's differences
    /// again and the one after goes on from the residual (a sample whose interval the drives'
    /// period-averaged currents no longer cover: [`super::estimator::PaperEstimator::resync`]).
    pub fn resync(&mut self) {
        self.samples = 0;
        self.warm = true;
    }

    /// Forget the state.
    pub fn reset(&mut self) {
        self.samples = 0;
        self.residual_n = PerLeg::zeros();
        self.warm = false;
    }

    /// One sample `input.dt_s` after the previous: the measured `pose` of the instant, its leg
    /// velocities (`leg_rates_m_s`, m/s: the drives' or from differenced positions; zero if
    /// absent), the currents averaged over the interval that ends there (A), and the current
    /// noise standard deviation (A) for the variance. Refused if the Jacobian is singular.
    pub fn update(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &EstimatorInput,
        current_noise_std_a: f64,
    ) -> Result<LegForceEstimate> {
        self.update_reusing(model, data, input, current_noise_std_a, false)
    }

    /// [`MomentumObserver::update`]; with `reuse`, the position stage in `data` if it is at
    /// `input.pose` ([`crate::kinematics::update_position_reusing`]).
    pub(crate) fn update_reusing(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &EstimatorInput,
        current_noise_std_a: f64,
        reuse: bool,
    ) -> Result<LegForceEstimate> {
        let zero = PerLeg::zeros();
        let leg_rates_m_s = input.leg_rates_m_s.as_ref().unwrap_or(&zero);
        let (pose, currents_a, dt_s) = (&input.pose, &input.currents_a, input.dt_s);
        let now = leg_balance(model, data, pose, leg_rates_m_s, currents_a, reuse)?;
        let mut out = LegForceEstimate {
            leg_forces_n: PerLeg::zeros(),
            variance_n2: PerLeg::repeat(f64::INFINITY),
            coulomb_direction: PerLeg::repeat(f64::NAN),
        };
        if self.samples >= 1 {
            let (known, direction) = self.previous.interval_known(
                model,
                &now,
                leg_rates_m_s,
                &input.leg_lengths_m,
                dt_s,
            );
            out.coulomb_direction = direction;
            let raw = (now.momentum - self.momentum) / dt_s - known;
            let a = libm::exp(-self.bandwidth_rad_s * dt_s);
            self.residual_n = if self.samples == 1 && !self.warm {
                raw * (1.0 - a)
            } else {
                self.residual_n * a + raw * (1.0 - a)
            };
            self.warm = false;
            out.leg_forces_n = self.residual_n;
            out.variance_n2 = PerLeg::from_fn(|i, _| {
                let s = model.leg_drives[i].force_per_amp_n_a * current_noise_std_a;
                s * s * (1.0 - a) / (1.0 + a)
            });
        }
        self.momentum = now.momentum;
        self.previous
            .remember(&now, leg_rates_m_s, &input.leg_lengths_m);
        self.samples = self.samples.saturating_add(1);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::interval_friction;

    /// `f`'s mean over [0, 1] by Simpson's rule on 20 000 panels.
    fn simpson(f: impl Fn(f64) -> f64) -> f64 {
        let n = 20_000;
        let h = 1.0 / n as f64;
        let sum: f64 = (0..=n)
            .map(|k| {
                let w = if k == 0 || k == n {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * f(k as f64 * h)
            })
            .sum();
        sum * h / 3.0
    }

    /// The closed form against the friction law integrated numerically (Simpson, 20 000
    /// panels) over a rate ramp: across zero, within the smoothing, far beyond it, equal ends.
    #[test]
    fn the_interval_friction_is_the_mean_of_the_friction_law_over_the_ramp() {
        let model = crate::platform_file::model_from_toml(include_str!(
            "../../../../presets/reference.toml"
        ))
        .unwrap();
        let vs = model.params.actuator.friction_smoothing_velocity.unwrap();
        let cases = [
            (-0.02, 0.03),
            (0.0005, -0.0004),
            (0.0, 0.001),
            (0.15, 0.16),
            (-0.3, -0.29),
            (0.01, 0.01),
            (0.0002, 0.0002 + 1e-12),
            (-0.05, 0.05),
        ];
        for (v0, v1) in cases {
            let numeric = simpson(|s| model.leg_friction_force(2, v0 + (v1 - v0) * s));
            let mean = 0.5 * (v0 + v1);
            let closed = interval_friction(
                &model,
                2,
                super::interval_mean_tanh(vs, v0, v1, mean),
                0.0,
                mean,
            );
            assert!(
                (closed - numeric).abs() < 1e-6 * (1.0 + numeric.abs()),
                "{v0} .. {v1}: {closed} against {numeric}"
            );
        }
        // Along a quadratic with another mean than the ends' (the drives' rate within a 50 Hz
        // period is no ramp): against the same law integrated numerically over the quadratic.
        for (v0, v1, mean) in [
            (-0.02, 0.03, 0.012),
            (0.0005, -0.0004, 0.0011),
            (0.004, 0.006, -0.001),
            (0.15, 0.16, 0.17),
            (-0.01, -0.01, 0.0),
        ] {
            let bump = 6.0 * (mean - 0.5 * (v0 + v1));
            let numeric = simpson(|s| libm::tanh((v0 + (v1 - v0) * s + bump * s * (1.0 - s)) / vs));
            let pieces = super::interval_mean_tanh(vs, v0, v1, mean);
            assert!(
                (pieces - numeric).abs() < 5e-3,
                "{v0} .. {v1} mean {mean}: {pieces} against {numeric}"
            );
        }
        // Across a reversal the ends' average (0 here) is wrong by most of the Coulomb force.
        let c = model.leg_drives[2].coulomb_n;
        let across = interval_friction(
            &model,
            2,
            super::interval_mean_tanh(vs, -0.001, 0.02, 0.5 * (0.02 - 0.001)),
            0.0,
            0.5 * (0.02 - 0.001),
        );
        let ends = 0.5 * (model.leg_friction_force(2, -0.001) + model.leg_friction_force(2, 0.02));
        assert!(across - ends > 0.3 * c, "{across} against {ends}");
    }

    /// With a Stribeck term in the platform file, the interval's friction against the law
    /// (Stribeck included) integrated numerically over the rate's quadratic: across zero,
    /// within the bell, beyond it, a reversal within the interval; and 0 far beyond.
    #[test]
    fn the_interval_friction_holds_the_files_stribeck_term() {
        let text = include_str!("../../../../presets/reference.toml").replace(
            "[actuator]",
            "[actuator]\nstribeck_friction = 30.0\nstribeck_velocity = 0.01",
        );
        let model = crate::platform_file::model_from_toml(&text).unwrap();
        assert!(model.has_stribeck);
        let vs = model.params.actuator.friction_smoothing_velocity.unwrap();
        let inv_vst = model.inv_stribeck_velocity_s_m;
        for (v0, v1, mean) in [
            (-0.02, 0.03, 0.005),
            (-0.02, 0.03, 0.012),
            (0.0005, -0.0004, 0.0011),
            (0.004, 0.006, -0.001),
            (0.004, 0.006, 0.005),
            (0.015, 0.03, 0.02),
            (-0.01, -0.01, 0.0),
            (0.0002, 0.0002, 0.0002),
        ] {
            let bump = 6.0 * (mean - 0.5 * (v0 + v1));
            let rate = |s: f64| v0 + (v1 - v0) * s + bump * s * (1.0 - s);
            let numeric = simpson(|s| model.leg_friction_force(2, rate(s)));
            let closed = interval_friction(
                &model,
                2,
                super::interval_mean_tanh(vs, v0, v1, mean),
                super::interval_mean_stribeck(vs, inv_vst, v0, v1, mean),
                mean,
            );
            // The Coulomb share's pieces to 5e-3 of it, the bell's midpoints to 1 % of F_st.
            let tol = 5e-3 * model.leg_drives[2].coulomb_n + 0.01 * 30.0;
            assert!(
                (closed - numeric).abs() < tol,
                "{v0} .. {v1} mean {mean}: {closed} against {numeric}"
            );
        }
        assert_eq!(
            super::interval_mean_stribeck(vs, inv_vst, 0.07, 0.09, 0.08),
            0.0
        );
        assert_eq!(
            super::interval_mean_stribeck(vs, inv_vst, -0.07, -0.09, -0.08),
            0.0
        );
    }
}
