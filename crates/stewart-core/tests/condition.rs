//! The singularity guard's condition numbers against the exact ones (docs/benchmarks.md, "The
//! control tick"): the LU (`Lu6`) against nalgebra's, the bound `kappa_F = ||A||_F ||A^-1||_F`
//! the guards use against the exact 2-norm `kappa_2` (the SVD), and the LAPACK-style 1-norm
//! estimate (Hager, Higham) against the exact `kappa_1`, over random poses of the reference
//! platform up to singular ones.

mod common;

use common::{pose_strategy, reference};
use nalgebra::{Matrix6, Rotation3, Vector3};
use proptest::prelude::*;
use stewart_core::forward_kinematics::{forward_kinematics, FkSettings};
use stewart_core::kinematics::{
    condition_bound, condition_estimate, condition_number, one_norm, scaled_jacobian,
    update_position, Lu6,
};
use stewart_core::{Data, Model, Pose};

/// A pose of `pose_strategy` twisted about the base z axis by `twist` rad: at about 1.2-1.6 rad
/// the platform approaches its rotational singularity, so the condition number ranges from 3.5
/// (home) up to 1e8 and beyond.
fn twisted(pose: &Pose, twist: f64, tilt: [f64; 2]) -> Pose {
    Pose::new(
        pose.position_base,
        Rotation3::new(Vector3::new(tilt[0], tilt[1], 0.0))
            * Rotation3::new(Vector3::new(0.0, 0.0, twist))
            * pose.rotation,
    )
}

/// The exact 2-norm condition number of the scaled Jacobian by the SVD, and the exact 1-norm
/// one from the inverse.
fn exact(model: &Model, data: &Data) -> (f64, f64) {
    let a = scaled_jacobian(model, data);
    let sv = a.singular_values();
    let inv = a.try_inverse().expect("invertible");
    (sv.max() / sv.min(), one_norm(&a) * one_norm(&inv))
}

fn at(model: &Model, pose: &Pose) -> Data {
    let mut data = model.data();
    update_position(model, &mut data, pose);
    data
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn the_bound_and_the_estimate_bracket_the_exact_condition_numbers_as_stated(
        pose in pose_strategy(),
        twist in 0.0..1.6f64,
        tilt in proptest::array::uniform2(-0.4..0.4f64),
    ) {
        let model = reference();
        let data = at(&model, &twisted(&pose, twist, tilt));
        let (k2, k1) = exact(&model, &data);
        prop_assume!(k2 < 1e8);
        // Up to the rounding of the inverse, ~kappa eps.
        let tol = 1e-9 * k2.max(1.0);
        // The bound: kappa_2 <= kappa_F <= n kappa_2.
        let bound = condition_bound(&model, &data);
        prop_assert!(bound >= k2 * (1.0 - tol), "bound {bound} below kappa_2 {k2}");
        prop_assert!(bound <= 6.0 * k2 * (1.0 + tol), "bound {bound} above 6 kappa_2 {k2}");
        // What the docs state for the reference platform near a singularity.
        if k2 >= 100.0 {
            prop_assert!(bound <= 1.6 * k2, "bound {bound}, kappa_2 {k2}: over 1.6");
        }
        // The old check, the exact eigenvalue one, agrees with the SVD (what it is kept for).
        let eig = condition_number(&model, &data);
        prop_assert!((eig - k2).abs() <= 1e-6 * k2 * k2.max(1.0) || k2 > 1e6);
        // The estimate: a lower bound of kappa_1, always; kappa_1 and kappa_2 within n = 6.
        let est = condition_estimate(&model, &data);
        prop_assert!(est <= k1 * (1.0 + tol), "estimate {est} above kappa_1 {k1}");
        prop_assert!(k1 <= 6.0 * k2 * (1.0 + tol) && k2 <= 6.0 * k1 * (1.0 + tol));
        // Near a singularity it is exact or nearly (measured: within 1.08 beyond kappa_2 =
        // 100); anywhere, within the worst measured 5.0, with margin.
        if k2 >= 100.0 {
            prop_assert!(est >= k1 / 1.5, "estimate {est}, kappa_1 {k1}, kappa_2 {k2}");
        }
        prop_assert!(est >= k1 / 8.0, "estimate {est}, kappa_1 {k1}");
    }

    #[test]
    fn lu6_inverse_is_its_six_solves_bit_for_bit(
        pose in pose_strategy(),
        twist in 0.0..1.2f64,
        scale in proptest::array::uniform6(0.01..100.0f64),
    ) {
        // Rows scaled apart, so that the pivots come from every row (the swaps differ).
        let model = reference();
        let data = at(&model, &twisted(&pose, twist, [0.0; 2]));
        let mut a = data.jacobian;
        for (i, s) in scale.iter().enumerate() {
            a.row_mut(i).scale_mut(*s);
        }
        let lu = Lu6::new(&a).expect("factors");
        let (fast, reference) = (lu.inverse(), lu.inverse_by_solves());
        for (x, y) in fast.iter().zip(reference.iter()) {
            prop_assert_eq!(x.to_bits(), y.to_bits());
        }
    }

    #[test]
    fn lu6_solves_as_nalgebra_does(
        pose in pose_strategy(),
        twist in 0.0..1.2f64,
        b in common::six_strategy(1.0),
    ) {
        let model = reference();
        let data = at(&model, &twisted(&pose, twist, [0.0; 2]));
        let a = data.jacobian;
        let lu = Lu6::new(&a).expect("factors");
        let x = lu.solve(&b);
        let y = lu.solve_transpose(&b);
        let scale = b.norm() * a.try_inverse().unwrap().norm();
        prop_assert!((a * x - b).amax() <= 1e-12 * scale.max(1.0) * a.norm());
        prop_assert!((a.transpose() * y - b).amax() <= 1e-12 * scale.max(1.0) * a.norm());
        let reference = a.lu().solve(&b).unwrap();
        prop_assert!((x - reference).amax() <= 1e-10 * scale.max(1.0));
        let f = a.try_inverse().unwrap().norm();
        prop_assert!((lu.inverse_frobenius_norm() - f).abs() <= 1e-10 * f * scale.max(1.0));
    }
}

#[test]
fn the_factorization_refuses_singular_and_non_finite_matrices() {
    let model = reference();
    let mut data = at(&model, &model.home);
    // Two equal rows: rank 5, an exactly zero pivot or a tiny one.
    let row = data.jacobian.row(0).into_owned();
    data.jacobian.set_row(1, &row);
    let b = condition_bound(&model, &data);
    assert!(b > 1e12, "bound {b}");
    assert!(condition_estimate(&model, &data) > 1e12);
    assert!(Lu6::new(&Matrix6::zeros()).is_none());
    data.jacobian[(0, 0)] = f64::NAN;
    assert_eq!(condition_bound(&model, &data), f64::INFINITY);
    assert_eq!(condition_estimate(&model, &data), f64::INFINITY);
    let mut m = Matrix6::identity();
    m[(2, 2)] = f64::INFINITY;
    assert!(Lu6::new(&m).is_none());
}

#[test]
fn at_home_the_bound_and_the_estimate_are_small() {
    let model = reference();
    let data = at(&model, &model.home);
    let (k2, k1) = exact(&model, &data);
    let bound = condition_bound(&model, &data);
    assert!(k2 > 3.0 && k2 < 4.0, "kappa_2 {k2}");
    assert!(
        bound >= k2 && bound <= 3.5 * k2,
        "bound {bound}, kappa_2 {k2}"
    );
    let est = condition_estimate(&model, &data);
    assert!(
        est <= k1 * (1.0 + 1e-12) && est >= k1 / 8.0,
        "{est} vs {k1}"
    );
}

#[test]
fn forward_kinematics_reports_the_bound_and_refuses_above_its_limit() {
    // The check at the solution is the bound: never weaker than the exact value's.
    let model = reference();
    let pose = twisted(&model.home, 1.0, [0.05, -0.02]);
    let data = at(&model, &pose);
    let lengths = data.leg_lengths_m;
    let (k2, _) = exact(&model, &data);
    let mut work = model.data();
    let sol = forward_kinematics(&model, &mut work, &lengths, &pose, &FkSettings::default())
        .expect("converges");
    assert!((sol.condition - condition_bound(&model, &data)).abs() <= 1e-9 * sol.condition);
    assert!(sol.condition >= k2);
    // A limit between the exact value and the bound refuses: the old check would have passed.
    let settings = FkSettings {
        condition_limit: 0.5 * (k2 + sol.condition),
        ..FkSettings::default()
    };
    let err = forward_kinematics(&model, &mut work, &lengths, &pose, &settings).unwrap_err();
    assert!(
        matches!(err, stewart_core::Error::Singular { .. }),
        "{err:?}"
    );
}

#[test]
fn the_bound_is_as_tight_as_stated_along_a_path_into_the_singularity() {
    // Twisting the platform towards its singularity: kappa_2 rises past 1e3 and the bound
    // stays within 1.35-1.6 of it, so a guard at 1e3 on the bound stops where the old one at
    // 1e3 on kappa_2 did, or a little before.
    let model = reference();
    let mut crossed = false;
    for k in 0..2000 {
        let twist = 1.0 + 0.6 * k as f64 / 2000.0;
        let data = at(&model, &twisted(&model.home, twist, [0.0; 2]));
        let (k2, _) = exact(&model, &data);
        if k2.is_nan() || k2 >= 1e8 {
            break;
        }
        let bound = condition_bound(&model, &data);
        assert!(bound >= k2 * (1.0 - 1e-9), "{bound} vs {k2}");
        if k2 >= 100.0 {
            assert!(bound <= 1.6 * k2, "{bound} vs {k2}");
        }
        if k2 > 1e3 {
            crossed = true;
            assert!(bound > 1e3);
        }
    }
    assert!(crossed, "the path reaches kappa_2 = 1e3");
}

/// Poses across and beyond the workspace (x, y within 0.5 m, z 1-2.2 m, twist within 1.6 rad,
/// tilt within 0.6 rad), from a fixed generator: many of them near a singularity.
fn sweep(model: &Model, n: usize, mut check: impl FnMut(&Data, f64, f64)) {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut r = |lo: f64, hi: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut data = model.data();
    for _ in 0..n {
        let position = Vector3::new(r(-0.5, 0.5), r(-0.5, 0.5), r(1.0, 2.2));
        let rotation = Rotation3::new(Vector3::new(r(-0.6, 0.6), r(-0.6, 0.6), 0.0))
            * Rotation3::new(Vector3::new(0.0, 0.0, r(-1.6, 1.6)));
        update_position(model, &mut data, &Pose::new(position, rotation));
        let (k2, k1) = exact(model, &data);
        if k2 < 1e8 {
            check(&data, k2, k1);
        }
    }
}

#[test]
fn over_50k_poses_the_bound_holds_with_the_stated_factors() {
    let model = reference();
    let (mut near, mut lo, mut hi) = (0, f64::INFINITY, 0.0f64);
    let (mut worst_est, mut worst_est_near) = (1.0f64, 1.0f64);
    sweep(&model, 50_000, |data, k2, k1| {
        let bound = condition_bound(&model, data);
        let est = condition_estimate(&model, data);
        assert!(
            bound >= k2 * (1.0 - 1e-9 * k2),
            "bound {bound} below kappa_2 {k2}"
        );
        assert!(bound <= 6.0 * k2 * (1.0 + 1e-9 * k2));
        assert!(
            est <= k1 * (1.0 + 1e-9 * k2),
            "estimate {est} above kappa_1 {k1}"
        );
        worst_est = worst_est.max(k1 / est);
        if k2 >= 100.0 {
            near += 1;
            lo = lo.min(bound / k2);
            hi = hi.max(bound / k2);
            worst_est_near = worst_est_near.max(k1 / est);
        }
    });
    // The region where the guard decides is covered, and the bound is as tight there as the
    // docs state (measured over 200,000 such poses: 1.35-1.54).
    assert!(near > 1000, "{near} poses beyond kappa_2 = 100");
    assert!(lo >= 1.3 && hi <= 1.6, "bound / kappa_2 in [{lo}, {hi}]");
    assert!(lo < 1.4, "the tightest case is reached: {lo}");
    // The estimate: within 1.08 near a singularity, 5.0 at worst (docs).
    assert!(worst_est_near <= 1.1, "{worst_est_near}");
    assert!(worst_est <= 6.0, "{worst_est}");
}

#[test]
fn forward_kinematics_keeps_the_rotation_orthonormal_over_a_long_warm_started_run() {
    // 100,000 samples, each started from the last solution: the rotation stays a rotation to
    // rounding (one Björck step per Newton step).
    let model = reference();
    let mut data = model.data();
    let mut last = model.home;
    let mut worst = 0.0f64;
    for k in 0..100_000 {
        let t = k as f64 * 1e-3;
        let pose = Pose::from_euler_zxz(
            [0.1 * t.sin(), 0.05 * t.cos(), 1.6 + 0.2 * (0.8 * t).sin()],
            [0.3 * t, 0.1 + 0.05 * (0.3 * t).sin(), -0.3 * t],
        );
        update_position(&model, &mut data, &pose);
        let lengths = data.leg_lengths_m;
        last = forward_kinematics(&model, &mut data, &lengths, &last, &FkSettings::default())
            .expect("converges")
            .pose;
        let r = last.rotation.matrix();
        worst = worst.max((r.transpose() * r - nalgebra::Matrix3::identity()).amax());
        assert!((last.position_base - pose.position_base).amax() < 1e-9);
    }
    assert!(worst < 1e-14, "largest |R^T R - I| {worst}");
    assert!((last.rotation.matrix().determinant() - 1.0).abs() < 1e-14);
}
