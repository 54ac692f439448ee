//! Inverse kinematics, the leg Jacobian, leg rates and accelerations (equations 1-6, 20).

use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::pose::{angular, linear, PerLeg, Pose, Twist, TwistRate, Wrench};
use nalgebra::{Matrix6, Vector3, Vector6, U6};

/// Where a leg stands against its stroke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitState {
    /// Inside `[min_length, max_length]`.
    Within,
    /// Shorter than `min_length`.
    BelowMin,
    /// Longer than `max_length`.
    AboveMax,
}

/// Position stage (inverse kinematics): leg vectors, lengths, unit vectors and the Jacobian at
/// `pose`.
///
/// Leg vector `L_i = p + R a_i - b_i` (section 1.1, with R from equation 1). Non-finite inputs
/// give non-finite outputs; a zero-length leg gives a non-finite unit vector.
pub fn update_position(model: &Model, data: &mut Data, pose: &Pose) {
    data.pose = *pose;
    for i in 0..6 {
        let r = pose.rotation * model.platform_joints_platform[i];
        let leg = pose.position_base + r - model.base_joints_base[i];
        let l = leg.norm();
        let n = leg / l;
        data.arms_base[i] = r;
        data.leg_vectors_base[i] = leg;
        data.leg_lengths_m[i] = l;
        data.unit_vectors_base[i] = n;
        let rn = r.cross(&n);
        for k in 0..3 {
            data.jacobian[(i, k)] = n[k];
            data.jacobian[(i, k + 3)] = rn[k];
        }
    }
}

/// [`update_position`], skipped when `reuse` is set and `data` holds the position stage at
/// `pose` already: its pose equal to `pose` bit for bit. The stage is a function of the pose
/// alone and only [`update_position`] writes it with the pose, so the stage is then the one it
/// would compute. For workspaces the caller owns and fills only through this module (the
/// controller's: the stage forward kinematics left at the measured pose is used again by the
/// estimator front, and at the next sample by the estimator at that pose); with `reuse` false
/// (a caller's `Data`, whose public fields may have been changed) it always fills.
#[inline]
pub(crate) fn update_position_reusing(model: &Model, data: &mut Data, pose: &Pose, reuse: bool) {
    if !(reuse && same_pose(&data.pose, pose)) {
        update_position(model, data, pose);
    }
}

/// Whether two poses are equal bit for bit (NaN is never equal).
fn same_pose(a: &Pose, b: &Pose) -> bool {
    let (pa, pb) = (a.position_base.as_slice(), b.position_base.as_slice());
    let (ra, rb) = (
        a.rotation.matrix().as_slice(),
        b.rotation.matrix().as_slice(),
    );
    pa.iter()
        .zip(pb)
        .chain(ra.iter().zip(rb))
        .fold(true, |same, (x, y)| {
            same & (x.to_bits() == y.to_bits() && !x.is_nan())
        })
}

/// Position and velocity stages at `pose` and `twist`: leg rates `l_dot = J1^-1 [v; omega]`
/// (equation 2, with angular velocity rather than Euler rates, so no E is inverted), upper joint
/// velocities and the legs' angular velocities.
pub fn update_velocity(model: &Model, data: &mut Data, pose: &Pose, twist: &Twist) {
    update_position(model, data, pose);
    update_velocity_stage(data, twist);
}

/// The velocity stage alone at `twist`, on the position stage already in `data` (the same
/// result, bit for bit, as [`update_velocity`] at that stage's pose, without recomputing the
/// position stage): for callers that just filled it.
pub fn update_velocity_stage(data: &mut Data, twist: &Twist) {
    data.twist = *twist;
    let v = linear(twist);
    let w = angular(twist);
    for i in 0..6 {
        let va = v + w.cross(&data.arms_base[i]);
        let n = data.unit_vectors_base[i];
        data.joint_velocities_base[i] = va;
        data.leg_rates_m_s[i] = n.dot(&va);
        data.leg_angular_velocities_base[i] = n.cross(&va) / data.leg_lengths_m[i];
    }
}

/// Acceleration of the upper joint of leg `i`, base frame, m/s^2: `v_dot + alpha x r + omega x
/// (omega x r)`. Needs the velocity stage.
#[inline]
pub(crate) fn joint_acceleration(data: &Data, accel: &TwistRate, i: usize) -> Vector3<f64> {
    let w = angular(&data.twist);
    let r = data.arms_base[i];
    linear(accel) + angular(accel).cross(&r) + w.cross(&w.cross(&r))
}

/// Leg accelerations (m/s^2) for a platform twist rate `[v_dot; alpha]` (base frame), equation
/// (5) `l_ddot = J^-1 q_ddot + d(J^-1)/dt q_dot` with the exact d/dt term, written per leg as
/// `l_ddot_i = n_i . a_ai + l_i |omega_i|^2`. Needs the velocity stage.
pub fn leg_accelerations(data: &Data, accel: &TwistRate) -> PerLeg {
    let mut out = PerLeg::zeros();
    for i in 0..6 {
        let aa = joint_acceleration(data, accel, i);
        let wl = data.leg_angular_velocities_base[i];
        out[i] = data.unit_vectors_base[i].dot(&aa) + data.leg_lengths_m[i] * wl.norm_squared();
    }
    out
}

/// Where each leg stands against the stroke limits of the model. Needs the position stage.
pub fn limit_states(model: &Model, data: &Data) -> [LimitState; 6] {
    let mut out = [LimitState::Within; 6];
    for (o, &l) in out.iter_mut().zip(data.leg_lengths_m.iter()) {
        *o = if l < model.min_length_m {
            LimitState::BelowMin
        } else if l > model.max_length_m {
            LimitState::AboveMax
        } else {
            LimitState::Within
        };
    }
    out
}

/// The leg Jacobian with its rotational columns divided by the model's characteristic length
/// `L_c` (m): `A = J diag(1, 1, 1, 1/L_c, 1/L_c, 1/L_c)`, dimensionless in both blocks (a unit
/// leg rate per m/s of translation and per rad/s of rotation times `L_c`). The matrix whose
/// condition number every singularity check of the crate uses. Needs the position stage.
pub fn scaled_jacobian(model: &Model, data: &Data) -> Matrix6<f64> {
    let mut j = data.jacobian;
    let s = 1.0 / model.characteristic_length_m;
    for k in 3..6 {
        for i in 0..6 {
            j[(i, k)] *= s;
        }
    }
    j
}

/// Exact condition number in the 2-norm, `kappa_2(A) = sigma_max / sigma_min`, of the scaled
/// Jacobian `A` ([`scaled_jacobian`]). Infinite when singular or not finite. Needs the position
/// stage.
///
/// One 6x6 symmetric eigenvalue problem (about 1.3 us): for tests, offline checks (the
/// workspace, the model's home) and the user. The control tick's singularity guard uses the
/// O(n^2) estimate [`condition_estimate`] instead, which bounds this value within a stated
/// factor.
pub fn condition_number(model: &Model, data: &Data) -> f64 {
    let j = scaled_jacobian(model, data);
    if !j.iter().all(|v| v.is_finite()) {
        return f64::INFINITY;
    }
    // The singular values of J are the square roots of the eigenvalues of J^T J: a symmetric
    // eigenvalue problem (tridiagonal QR, no vectors; measured 1.28 us against the SVD's 1.52 us,
    // docs/benchmarks.md). Squaring
    // costs half the digits: at a condition number of 1e6 the smallest eigenvalue still has ~4
    // significant digits, ample for a threshold of 1e3-1e4. Checked against the SVD in
    // `tests/kinematics.rs`.
    let ev = (j.transpose() * j).symmetric_eigenvalues();
    let (max, min) = (ev.max(), ev.min());
    if min > 0.0 && max.is_finite() {
        libm::sqrt(max / min)
    } else {
        f64::INFINITY
    }
}

/// Dimension of the matrices [`Lu6`] factors.
const N: usize = 6;

/// LU factorization with partial pivoting of a 6x6 matrix, `P A = L U` (LAPACK's `dgetrf`):
/// `L` unit lower triangular with `|l_ij| <= 1`, `U` upper triangular, `P` the row swaps.
/// Fixed size, on the stack; solves with `A` and with `A^T` (what the condition estimate
/// needs), each O(n^2) = 36 multiply-adds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lu6 {
    /// Row-major: `L` below the diagonal (its unit diagonal implied), `U` on and above it.
    lu: [[f64; N]; N],
    /// `1 / u_kk`.
    inv_diag: [f64; N],
    /// Row `k` was swapped with row `swaps[k] >= k` at step `k`.
    swaps: [usize; N],
}

impl Lu6 {
    /// Factors `a`; `None` when an entry is not finite or a pivot is exactly zero (singular).
    /// A matrix near singular factors, with a small pivot: its condition is what
    /// [`Lu6::condition_bound`] and [`Lu6::condition_estimate`] measure.
    pub fn new(a: &Matrix6<f64>) -> Option<Self> {
        let mut lu = [[0.0; N]; N];
        for (i, row) in lu.iter_mut().enumerate() {
            for (k, v) in row.iter_mut().enumerate() {
                *v = a[(i, k)];
            }
        }
        // Without stopping at the first (all finite on the hot path): no branch per entry.
        if !lu.iter().flatten().fold(true, |ok, v| ok & v.is_finite()) {
            return None;
        }
        let mut f = Self {
            lu,
            inv_diag: [0.0; N],
            swaps: [0; N],
        };
        // Step by step with the step a constant, so that every loop has fixed bounds (and
        // unrolls) and runs over U's part of the rows only.
        f.eliminate::<0>()?;
        f.eliminate::<1>()?;
        f.eliminate::<2>()?;
        f.eliminate::<3>()?;
        f.eliminate::<4>()?;
        f.eliminate::<5>()?;
        Some(f)
    }

    /// Step `K` of the elimination: the pivot of column `K` (the largest magnitude on or below
    /// the diagonal), the swap, `L`'s column `K`, and the update of the rows below right of
    /// the pivot (`L`'s entries left of `K` are not touched). `None` on a zero pivot.
    #[inline(always)]
    fn eliminate<const K: usize>(&mut self) -> Option<()> {
        let lu = &mut self.lu;
        let mut p = K;
        for i in K + 1..N {
            if lu[i][K].abs() > lu[p][K].abs() {
                p = i;
            }
        }
        self.swaps[K] = p;
        lu.swap(K, p);
        if lu[K][K] == 0.0 {
            return None;
        }
        let inv = 1.0 / lu[K][K];
        self.inv_diag[K] = inv;
        let u = lu[K];
        for row in lu[K + 1..].iter_mut() {
            let l = row[K] * inv;
            for c in K + 1..N {
                row[c] -= l * u[c];
            }
            row[K] = l;
        }
        Some(())
    }

    /// `x` with `A x = b`.
    pub fn solve(&self, b: &Vector6<f64>) -> Vector6<f64> {
        let lu = &self.lu;
        let mut x = [0.0; N];
        x.copy_from_slice(b.as_slice());
        for k in 0..N {
            x.swap(k, self.swaps[k]);
        }
        // L y = P b (unit diagonal), then U x = y.
        for i in 1..N {
            let mut s = x[i];
            for k in 0..i {
                s -= lu[i][k] * x[k];
            }
            x[i] = s;
        }
        for i in (0..N).rev() {
            let mut s = x[i];
            for k in i + 1..N {
                s -= lu[i][k] * x[k];
            }
            x[i] = s * self.inv_diag[i];
        }
        Vector6::from(x)
    }

    /// `A^-1`: [`Lu6::solve`] of each unit vector, the six at once, row by row over the
    /// columns: per column the same operations in the same order (the swaps, `s -= l x` over
    /// `k` ascending, then `s -= u x` and the scaling by the inverse pivot), so the same columns
    /// bit for bit, with the solves' loop overhead once and the columns side by side (half the
    /// instructions of six solves, [`Lu6::inverse_by_solves`]).
    pub fn inverse(&self) -> Matrix6<f64> {
        let lu = &self.lu;
        // x[i][c]: entry i of column c, from P e_c.
        let mut x = [[0.0; N]; N];
        for (i, row) in x.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        for k in 0..N {
            x.swap(k, self.swaps[k]);
        }
        for i in 1..N {
            for k in 0..i {
                let l = lu[i][k];
                let xk = x[k];
                for c in 0..N {
                    x[i][c] -= l * xk[c];
                }
            }
        }
        for i in (0..N).rev() {
            for k in i + 1..N {
                let u = lu[i][k];
                let xk = x[k];
                for c in 0..N {
                    x[i][c] -= u * xk[c];
                }
            }
            let d = self.inv_diag[i];
            for v in x[i].iter_mut() {
                *v *= d;
            }
        }
        Matrix6::from_fn(|i, c| x[i][c])
    }

    /// `A^-1` column by column from [`Lu6::solve`]: what [`Lu6::inverse`] computes, kept as
    /// its reference.
    pub fn inverse_by_solves(&self) -> Matrix6<f64> {
        let mut inv = Matrix6::zeros();
        for k in 0..N {
            inv.set_column(k, &self.solve(&unit(k)));
        }
        inv
    }

    /// `A^-1 = Y P` from `Y = U^-1 L^-1` (row-major, [`Lu6::inverse_unpermuted_into`]): column
    /// `j` of `Y` is column `p_j` of `A^-1`, where `P` moves row `p_j` of a vector to row `j`
    /// (the swaps applied in turn to the indices, as [`Lu6::inverse`] applies them to `I`).
    pub(crate) fn inverse_from_unpermuted(&self, y: &[[f64; N]; N]) -> Matrix6<f64> {
        let mut p = [0, 1, 2, 3, 4, 5];
        for k in 0..N {
            p.swap(k, self.swaps[k]);
        }
        let mut inv = Matrix6::zeros();
        for (j, &pj) in p.iter().enumerate() {
            for (i, row) in y.iter().enumerate() {
                inv[(i, pj)] = row[j];
            }
        }
        inv
    }

    /// [`Lu6::solve`], refused with [`Error::Singular`] when the solution is not finite (a
    /// tiny pivot): the check `solve` makes, for several solves with one factorization.
    pub fn solve_finite(&self, b: &Vector6<f64>) -> Result<Vector6<f64>> {
        finite(self.solve(b))
    }

    /// [`Lu6::solve_transpose`], refused with [`Error::Singular`] when not finite.
    pub fn solve_transpose_finite(&self, b: &Vector6<f64>) -> Result<Vector6<f64>> {
        finite(self.solve_transpose(b))
    }

    /// `x` with `A^T x = b`: `A^T = U^T L^T P`, so `U^T w = b`, `L^T v = w`, `x = P^T v`.
    pub fn solve_transpose(&self, b: &Vector6<f64>) -> Vector6<f64> {
        let lu = &self.lu;
        let mut x = [0.0; N];
        x.copy_from_slice(b.as_slice());
        for i in 0..N {
            let mut s = x[i];
            for k in 0..i {
                s -= lu[k][i] * x[k];
            }
            x[i] = s * self.inv_diag[i];
        }
        for i in (0..N - 1).rev() {
            let mut s = x[i];
            for k in i + 1..N {
                s -= lu[k][i] * x[k];
            }
            x[i] = s;
        }
        for k in (0..N).rev() {
            x.swap(k, self.swaps[k]);
        }
        Vector6::from(x)
    }

    /// The Frobenius norm of `A^-1`, exactly (up to rounding): `||A^-1||_F = ||U^-1 L^-1||_F`
    /// (`P` only permutes columns), `L^-1` by forward and `U^-1 L^-1` by back substitution,
    /// row by row over all six columns at once (about 150 multiply-adds, independent across
    /// columns).
    pub fn inverse_frobenius_norm(&self) -> f64 {
        self.inverse_frobenius_norm_rows_weighted(&[1.0; N])
    }

    /// `||S A^-1||_F` with `S = diag(s_i)`, given the weights `w_i = s_i^2`: the Frobenius norm
    /// of the inverse of `A S^-1` (`A` with its columns divided by `s_i`) from the factors of
    /// `A`. As [`Lu6::inverse_frobenius_norm`], which is this with unit weights (bit for bit).
    pub fn inverse_frobenius_norm_rows_weighted(&self, row_weight: &[f64; N]) -> f64 {
        self.inverse_unpermuted_into(row_weight, &mut [[0.0; N]; N])
    }

    /// [`Lu6::inverse_frobenius_norm_rows_weighted`], keeping the `U^-1 L^-1` it computes in
    /// `y` (row-major): `A^-1 = U^-1 L^-1 P`, whose columns are these permuted
    /// ([`Lu6::inverse_from_unpermuted`]), each computed with the operations [`Lu6::inverse`]
    /// does for it, in the same order (bar `- l * 0` on the exact zeros of `L^-1`, which leave
    /// them `+0`): the same inverse bit for bit.
    pub(crate) fn inverse_unpermuted_into(
        &self,
        row_weight: &[f64; N],
        y: &mut [[f64; N]; N],
    ) -> f64 {
        let lu = &self.lu;
        // y = L^-1, row by row: y_i = e_i - sum_{k<i} l_ik y_k. Row k of the unit lower
        // triangular L^-1 is zero right of its diagonal, so only columns c <= k are updated:
        // the others would take `- l * 0`, which leaves their +0 and the diagonal's 1 as they
        // are (the same values bit for bit as the full loop, in half the multiply-adds).
        for i in 0..N {
            let mut row = [0.0; N];
            row[i] = 1.0;
            for k in 0..i {
                let l = lu[i][k];
                for c in 0..=k {
                    row[c] -= l * y[k][c];
                }
            }
            y[i] = row;
        }
        // x = U^-1 y, from the last row up: x_i = (y_i - sum_{k>i} u_ik x_k) / u_ii.
        let mut sum = 0.0;
        for i in (0..N).rev() {
            let mut row = y[i];
            for k in i + 1..N {
                let u = lu[i][k];
                for c in 0..N {
                    row[c] -= u * y[k][c];
                }
            }
            for v in row.iter_mut() {
                *v *= self.inv_diag[i];
                sum += row_weight[i] * *v * *v;
            }
            y[i] = row;
        }
        libm::sqrt(sum)
    }

    /// A lower bound `gamma <= ||A^-1||_1` from a few solves with the factors (Hager 1984, with
    /// Higham's 1988 refinements: LAPACK's `dlacn2`, as `dgecon` uses it).
    ///
    /// `||A^-1||_1 = max over ||x||_1 = 1 of ||A^-1 x||_1` is a convex function's maximum over
    /// the unit 1-ball, reached at a vertex `e_j`. From `x = e / n`, each step takes the
    /// subgradient `z = A^-T sign(A^-1 x)` and moves to the vertex `e_j` of `z`'s largest
    /// entry, until the signs repeat, the estimate stops growing, `z` points back to the same
    /// vertex or five steps are done; then Higham's extra vector `b_i = (-1)^i (1 + i/(n-1))`
    /// (i from 0) guards against the matrices the steps are blind to. Usually 4 solves, at
    /// most 11.
    ///
    /// Every candidate is `||A^-1 v||_1 / ||v||_1` for some `v` (`||e/n||_1 = ||e_j||_1 = 1`,
    /// `||b||_1 = 3n/2`), so the result never exceeds `||A^-1||_1` (up to the solves'
    /// rounding). It may fall below it: no a-priori factor holds for every matrix, though it is
    /// usually exact or within a factor 3 (Higham 1988; Higham, *Accuracy and Stability of
    /// Numerical Algorithms*, 2nd ed., chapter 15). [`condition_estimate`] gives the factors
    /// measured on the reference platform.
    pub fn inverse_one_norm_estimate(&self) -> f64 {
        const ITMAX: usize = 5;
        let ones = Vector6::repeat(1.0 / N as f64);
        let y = self.solve(&ones);
        let mut est = y.lp_norm(1);
        let mut signs = y.map(sign);
        let mut z = self.solve_transpose(&signs);
        let mut j = z.iamax();
        for _ in 1..ITMAX {
            let y = self.solve(&unit(j));
            let old = est;
            est = est.max(y.lp_norm(1));
            let new_signs = y.map(sign);
            if new_signs == signs || !(est > old) {
                break;
            }
            signs = new_signs;
            z = self.solve_transpose(&signs);
            let last = j;
            j = z.iamax();
            if z[last].abs() >= z[j].abs() {
                break;
            }
        }
        let alt = Vector6::from_fn(|i, _| {
            let m = 1.0 + i as f64 / (N - 1) as f64;
            if i % 2 == 0 {
                m
            } else {
                -m
            }
        });
        let temp = 2.0 * self.solve(&alt).lp_norm(1) / (3 * N) as f64;
        let est = est.max(temp);
        if est.is_finite() {
            est
        } else {
            f64::INFINITY
        }
    }

    /// The Frobenius condition number `||A||_F ||A^-1||_F` of the factored matrix `a`: an
    /// upper bound of its 2-norm condition number (see [`condition_bound`]); infinite when not
    /// finite.
    pub fn condition_bound(&self, a: &Matrix6<f64>) -> f64 {
        let c = a.norm() * self.inverse_frobenius_norm();
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    }

    /// Estimate of the 1-norm condition number `kappa_1(A) = ||A||_1 ||A^-1||_1` of the
    /// factored matrix, given its 1-norm `a_one_norm` (largest column sum of `|a_ij|`, exact:
    /// [`one_norm`]). As LAPACK's `dgecon`; see [`Lu6::inverse_one_norm_estimate`] for how it
    /// bounds the true value.
    pub fn condition_estimate(&self, a_one_norm: f64) -> f64 {
        let c = a_one_norm * self.inverse_one_norm_estimate();
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    }
}

/// `x`, or [`Error::Singular`] when an entry is not finite.
fn finite(x: Vector6<f64>) -> Result<Vector6<f64>> {
    if x.as_slice().iter().fold(true, |ok, v| ok & v.is_finite()) {
        Ok(x)
    } else {
        Err(Error::Singular {
            condition: f64::INFINITY,
            limit: f64::INFINITY,
        })
    }
}

/// The factors of the Jacobian in `data` (its position stage), or [`Error::Singular`]: one
/// factorization for every solve with `J` and `J^T` at one pose. Kept in `data` with the
/// matrix (the last two): a Jacobian factored before, bit for bit the same, is not factored
/// again (the estimators' solves at the last sample's pose, whose factors the last forward
/// kinematics made for its condition check).
pub fn factor_jacobian(data: &mut Data) -> Result<Lu6> {
    if let Some(lu) = data.factors.get(&data.jacobian) {
        return Ok(lu);
    }
    let lu = Lu6::new(&data.jacobian).ok_or(Error::Singular {
        condition: f64::INFINITY,
        limit: f64::INFINITY,
    })?;
    data.factors.put(&data.jacobian, lu);
    Ok(lu)
}

/// The factors of the Jacobian in `data` (its position stage) and its inverse `J^-1`, or
/// [`Error::Singular`]: the memo's ([`factor_jacobian`]), with the inverse from the `U^-1 L^-1`
/// forward kinematics' condition bound left there ([`condition_bound_afresh`]) if it did, else
/// [`Lu6::inverse`]; the same inverse bit for bit either way. Not checked for finiteness.
pub(crate) fn factor_and_invert_jacobian(data: &mut Data) -> Result<(Lu6, Matrix6<f64>)> {
    if let Some(f) = data.factors.find(&data.jacobian) {
        let inv = match &f.inverse_unpermuted {
            Some(y) => f.lu.inverse_from_unpermuted(y),
            None => f.lu.inverse(),
        };
        return Ok((f.lu, inv));
    }
    let lu = factor_jacobian(data)?;
    Ok((lu, lu.inverse()))
}

/// [`condition_bound`] at a Jacobian factored afresh, without looking in the memo first (a
/// factorization is a function of the matrix alone), keeping there the factors and the
/// `U^-1 L^-1` the bound computes ([`Lu6::inverse_unpermuted_into`]): for a Jacobian that
/// cannot have been factored before on this workspace (forward kinematics' solution, a pose
/// just found), whose solves and inverse come next (the estimators', at the next sample).
/// Infinite when singular or not finite.
pub(crate) fn condition_bound_afresh(model: &Model, data: &mut Data) -> f64 {
    let Some(lu) = Lu6::new(&data.jacobian) else {
        return f64::INFINITY;
    };
    let a_norm = scaled_jacobian(model, data).norm();
    let w = model.characteristic_length_m * model.characteristic_length_m;
    let slot = data.factors.put(&data.jacobian, lu);
    let y = slot.inverse_unpermuted.insert([[0.0; N]; N]);
    let c = a_norm * lu.inverse_unpermuted_into(&[1.0, 1.0, 1.0, w, w, w], y);
    if c.is_finite() {
        c
    } else {
        f64::INFINITY
    }
}

/// The sign with `sign(0) = +1`, as `dlacn2` takes it.
fn sign(v: f64) -> f64 {
    if v >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// The unit vector `e_j`.
fn unit(j: usize) -> Vector6<f64> {
    let mut e = Vector6::zeros();
    e[j] = 1.0;
    e
}

/// The 1-norm of a matrix: its largest column sum of absolute values.
pub fn one_norm(a: &Matrix6<f64>) -> f64 {
    (0..N).map(|k| a.column(k).lp_norm(1)).fold(0.0, f64::max)
}

/// An upper bound of the exact 2-norm condition number of the scaled Jacobian
/// ([`scaled_jacobian`]) in O(n^3) = 360 multiply-adds after a 6x6 LU factorization: the
/// Frobenius condition number `kappa_F(A) = ||A||_F ||A^-1||_F`, `||A^-1||_F` from the six
/// columns of `A^-1 = D^-1 J^-1` (`A = J D`), from the factors of `J`
/// ([`Lu6::inverse_frobenius_norm_rows_weighted`]; those [`factor_jacobian`] kept in `data`, if
/// it holds them). Infinite when singular or not finite. Needs the position stage.
///
/// `kappa_2 <= kappa_F <= n kappa_2` (`n = 6`), for every matrix: the singular values
/// `s_1 >= .. >= s_n > 0` of `A` give `||A||_F^2 = sum s_i^2`, between `s_1^2` and `n s_1^2`,
/// and `||A^-1||_F^2 = sum 1 / s_i^2`, between `1 / s_n^2` and `n / s_n^2`; multiply. So a
/// check `condition_bound <= limit` passes only poses with `kappa_2 <= limit`: never weaker
/// than the exact check ([`condition_number`]) with the same limit. Near a singularity
/// `||A^-1||_F -> 1 / s_n`, and the bound tends to `kappa_2 ||A||_F / s_1`: on the reference
/// platform 1.35-1.54 `kappa_2` beyond `kappa_2 = 100` (`tests/condition.rs`).
pub fn condition_bound(model: &Model, data: &Data) -> f64 {
    match data
        .factors
        .get(&data.jacobian)
        .or_else(|| Lu6::new(&data.jacobian))
    {
        Some(lu) => condition_bound_factored(model, data, &lu),
        None => f64::INFINITY,
    }
}

/// [`condition_bound`] from the factors `lu` of the Jacobian in `data`: `A = J D` with
/// `D = diag(1, 1, 1, 1/L_c, 1/L_c, 1/L_c)`, so `A^-1 = D^-1 J^-1`, the rows of `J^-1` for the
/// rotation scaled by `L_c` ([`Lu6::inverse_frobenius_norm_rows_weighted`]): the bound at a
/// pose whose Jacobian is factored anyway, with no factorization of its own.
pub(crate) fn condition_bound_factored(model: &Model, data: &Data, lu: &Lu6) -> f64 {
    let a = scaled_jacobian(model, data);
    let w = model.characteristic_length_m * model.characteristic_length_m;
    let c = a.norm() * lu.inverse_frobenius_norm_rows_weighted(&[1.0, 1.0, 1.0, w, w, w]);
    if c.is_finite() {
        c
    } else {
        f64::INFINITY
    }
}

/// Estimate of the 1-norm condition number `kappa_1(A) = ||A||_1 ||A^-1||_1` of the scaled
/// Jacobian ([`scaled_jacobian`]), LAPACK-style: `||A||_1` exact, `||A^-1||_1` by Hager's and
/// Higham's estimator from a few O(n^2) solves with one LU factorization
/// ([`Lu6::inverse_one_norm_estimate`]; Hager 1984, Higham 1988, LAPACK `dgecon`). Infinite
/// when singular or not finite. Needs the position stage.
///
/// How it relates to the exact 2-norm condition number `kappa_2` ([`condition_number`]), for
/// `n = 6`:
/// - `kappa_2 / n <= kappa_1 <= n kappa_2`, because `||x||_2 <= ||x||_1 <= sqrt(n) ||x||_2`
///   gives `||B||_1 <= sqrt(n) ||B||_2` and `||B||_2 <= sqrt(n) ||B||_1` for `B = A` and
///   `B = A^-1`;
/// - `estimate <= kappa_1` always: the estimator returns `||A^-1 v||_1 / ||v||_1` for some `v`;
/// - `estimate >= kappa_1 / c` holds with no a-priori `c` for every matrix. On the reference
///   platform (200,000 random poses, `tests/condition.rs`): exact in half of them, within 1.08
///   wherever `kappa_2 >= 100`, and at worst 5.0 times low, at well-conditioned poses.
///
/// So `estimate > limit` proves `kappa_2 > limit / n`, but a low estimate proves nothing: it is
/// a lower bound, the wrong side for a singularity guard, and it costs more here than the
/// upper bound [`condition_bound`] (4-11 dependent solves against one inverse). The guards use
/// [`condition_bound`]; this is kept for comparison and offline use.
pub fn condition_estimate(model: &Model, data: &Data) -> f64 {
    let a = scaled_jacobian(model, data);
    match Lu6::new(&a) {
        Some(lu) => lu.condition_estimate(one_norm(&a)),
        None => f64::INFINITY,
    }
}

/// Wrench on the platform (base frame, about the platform origin) of axial leg forces (N,
/// positive pushing the platform away from the base): `W = J^T f`, equation (20).
pub fn leg_forces_to_wrench(data: &Data, leg_forces_n: &PerLeg) -> Wrench {
    data.jacobian.transpose() * leg_forces_n
}

/// Axial leg forces (N) that produce a wrench on the platform: `f = J^-T W` (equation 20
/// inverted). Refused with [`Error::Singular`] if `J` cannot be inverted.
pub fn wrench_to_leg_forces(data: &Data, wrench: &Wrench) -> Result<PerLeg> {
    solve_transpose(&data.jacobian, wrench)
}

/// Solves `J^T x = b` by LU with partial pivoting.
pub(crate) fn solve_transpose(j: &Matrix6<f64>, b: &Wrench) -> Result<PerLeg> {
    let lu = j.transpose().lu();
    match lu.solve(b) {
        Some(x) if x.as_slice().iter().all(|v| v.is_finite()) => Ok(x),
        _ => Err(Error::Singular {
            condition: f64::INFINITY,
            limit: f64::INFINITY,
        }),
    }
}

/// Solves `J x = b` by LU with partial pivoting.
pub(crate) fn solve(j: &Matrix6<f64>, b: &PerLeg) -> Result<Twist> {
    solve_factored(&j.lu(), b)
}

/// Solves `J x = b` with `J`'s LU factors (nalgebra's, as [`solve`]: the same result bit for
/// bit), for several right-hand sides at one pose.
pub(crate) fn solve_factored(lu: &nalgebra::LU<f64, U6, U6>, b: &PerLeg) -> Result<Twist> {
    match lu.solve(b) {
        Some(x) if x.as_slice().iter().all(|v| v.is_finite()) => Ok(x),
        _ => Err(Error::Singular {
            condition: f64::INFINITY,
            limit: f64::INFINITY,
        }),
    }
}

/// Platform twist from leg rates: `[v; omega] = J^-1 l_dot`. Needs the position stage.
pub fn twist_from_leg_rates(data: &Data, leg_rates_m_s: &PerLeg) -> Result<Twist> {
    solve(&data.jacobian, leg_rates_m_s)
}

/// Axial leg forces (N) of a wrench at `pose` (fills the position stage of `data` first).
pub fn wrench_to_leg_forces_at(
    model: &Model,
    data: &mut Data,
    pose: &Pose,
    wrench: &Wrench,
) -> Result<PerLeg> {
    update_position(model, data, pose);
    wrench_to_leg_forces(data, wrench)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eight poses of the reference platform about its home, a few cm and degrees apart.
    fn poses_about_home() -> (Model, [Pose; 8]) {
        let text = include_str!("../../../presets/reference.toml");
        let model = crate::platform_file::model_from_toml(text).unwrap();
        let poses = core::array::from_fn(|k| {
            let step = Twist::from_fn(|i, _| 0.03 * ((6 * k + i) as f64).sin());
            model.home.integrated(&step, 1.0)
        });
        (model, poses)
    }

    /// `||S A^-1||_F` as it was computed before the triangular shortcut: `L^-1` with every
    /// column updated, then `U^-1 L^-1` (the reference for the test below).
    fn inverse_frobenius_full_loops(lu: &Lu6, row_weight: &[f64; N]) -> f64 {
        let f = &lu.lu;
        let mut y = [[0.0; N]; N];
        for i in 0..N {
            let mut row = [0.0; N];
            row[i] = 1.0;
            for k in 0..i {
                for c in 0..N {
                    row[c] -= f[i][k] * y[k][c];
                }
            }
            y[i] = row;
        }
        let mut sum = 0.0;
        for i in (0..N).rev() {
            let mut row = y[i];
            for k in i + 1..N {
                for c in 0..N {
                    row[c] -= f[i][k] * y[k][c];
                }
            }
            for v in row.iter_mut() {
                *v *= lu.inv_diag[i];
                sum += row_weight[i] * *v * *v;
            }
            y[i] = row;
        }
        libm::sqrt(sum)
    }

    /// The inverse's Frobenius norm from the triangular loops equals the full loops' bit for
    /// bit, on Jacobians about home and on random matrices with negative and tiny pivots.
    #[test]
    fn the_inverse_frobenius_norm_skips_only_exact_zeros() {
        let (model, poses) = poses_about_home();
        let mut data = model.data();
        let w = [1.0, 1.0, 1.0, 0.3, 0.3, 0.3];
        let mut seed = 3u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut matrices: [Matrix6<f64>; 208] = [Matrix6::zeros(); 208];
        for (k, p) in poses.iter().enumerate() {
            update_position(&model, &mut data, p);
            matrices[k] = data.jacobian;
        }
        for (k, m) in matrices.iter_mut().enumerate().skip(8) {
            *m = Matrix6::from_fn(|_, _| next());
            if k % 4 == 0 {
                // Nearly singular: a row almost the sum of two others.
                let r = m.row(0) + m.row(1) + m.row(2) * 1e-6;
                m.set_row(5, &r);
            }
        }
        let mut factored = 0;
        for (k, m) in matrices.iter().enumerate() {
            // (4 of the 200 random ones have an exactly zero pivot: skipped.)
            let Some(lu) = Lu6::new(m) else { continue };
            factored += 1;
            for weights in [[1.0; N], w] {
                let fast = lu.inverse_frobenius_norm_rows_weighted(&weights);
                let full = inverse_frobenius_full_loops(&lu, &weights);
                assert_eq!(fast.to_bits(), full.to_bits(), "matrix {k}");
            }
        }
        assert!(factored > 150, "{factored}");
    }

    /// The memo of factorizations in `Data` gives what a fresh factorization gives, whichever
    /// poses came in between: a stale entry would solve at another pose.
    #[test]
    fn factor_jacobian_memo_returns_the_factors_of_the_present_jacobian() {
        let (model, poses) = poses_about_home();
        let mut data = model.data();
        let b = Vector6::from_fn(|i, _| 1.0 + i as f64);
        // Poses still held, poses already replaced, the same pose twice in a row.
        for k in [0, 1, 0, 2, 1, 3, 3, 0, 4, 5, 4, 6, 7, 5] {
            update_position(&model, &mut data, &poses[k]);
            let fresh = Lu6::new(&data.jacobian).unwrap();
            let memo = factor_jacobian(&mut data).unwrap();
            assert_eq!(memo, fresh, "pose {k}");
            assert_eq!(memo.solve(&b), fresh.solve(&b), "pose {k}");
        }
    }
}
