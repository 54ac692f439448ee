//! Kinematics checked by independent means: round trips and central finite differences.

mod common;

use common::{inside, pose_strategy, reference, six_strategy};
use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;
use stewart_core::forward_kinematics::{forward_kinematics, FkSettings};
use stewart_core::kinematics::{
    condition_number, leg_accelerations, leg_forces_to_wrench, limit_states, update_position,
    update_velocity, wrench_to_leg_forces, LimitState,
};
use stewart_core::orientation::*;
use stewart_core::{Error, Pose, Twist};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn ik_then_fk_returns_the_pose(pose in pose_strategy(), guess_offset in six_strategy(0.05)) {
        let model = reference();
        prop_assume!(inside(&model, &pose));
        let mut data = model.data();
        update_position(&model, &mut data, &pose);
        let lengths = data.leg_lengths_m;
        let guess = pose.integrated(&guess_offset, 1.0);
        let sol = forward_kinematics(&model, &mut data, &lengths, &guess, &FkSettings::default())
            .expect("converges inside the workspace");
        prop_assert!(sol.residual_m <= 1e-10);
        prop_assert!(sol.iterations <= 6, "took {} iterations", sol.iterations);
        prop_assert!((sol.pose.position_base - pose.position_base).amax() < 1e-9);
        prop_assert!((sol.pose.rotation.matrix() - pose.rotation.matrix()).amax() < 1e-9);
    }

    #[test]
    fn jacobian_matches_central_differences_of_leg_lengths(pose in pose_strategy(), twist in six_strategy(1.0)) {
        let model = reference();
        let mut data = model.data();
        update_velocity(&model, &mut data, &pose, &twist);
        let h = 1e-6;
        let mut dp = model.data();
        let mut dm = model.data();
        update_position(&model, &mut dp, &pose.integrated(&twist, h));
        update_position(&model, &mut dm, &pose.integrated(&twist, -h));
        let fd = (dp.leg_lengths_m - dm.leg_lengths_m) / (2.0 * h);
        prop_assert!((fd - data.leg_rates_m_s).amax() < 1e-7, "fd {fd} analytic {}", data.leg_rates_m_s);
        prop_assert!((data.jacobian * twist - data.leg_rates_m_s).amax() < 1e-12);
    }

    #[test]
    fn leg_accelerations_match_differences_of_leg_rates(pose in pose_strategy(), twist in six_strategy(0.5), accel in six_strategy(2.0)) {
        // Trajectory with constant twist rate: p(t) = p + v t + a t^2 / 2, omega(t) = omega + alpha t,
        // orientation integrated by a fine midpoint rule; compare l_ddot with differences of l_dot.
        let model = reference();
        let mut data = model.data();
        update_velocity(&model, &mut data, &pose, &twist);
        let analytic = leg_accelerations(&data, &accel);
        let h = 1e-5;
        let state_at = |t: f64| {
            let steps = 20;
            let dt = t / steps as f64;
            let mut p = pose;
            for k in 0..steps {
                let tm = (k as f64 + 0.5) * dt;
                p = p.integrated(&(twist + accel * tm), dt);
            }
            // Position exactly from the closed form; orientation from the integration.
            let v = twist.fixed_rows::<3>(0).into_owned();
            let a = accel.fixed_rows::<3>(0).into_owned();
            p.position_base = pose.position_base + v * t + a * (0.5 * t * t);
            (p, twist + accel * t)
        };
        let mut d = model.data();
        let (pp, tp) = state_at(h);
        update_velocity(&model, &mut d, &pp, &tp);
        let lp = d.leg_rates_m_s;
        let (pm, tm) = state_at(-h);
        update_velocity(&model, &mut d, &pm, &tm);
        let lm = d.leg_rates_m_s;
        let fd = (lp - lm) / (2.0 * h);
        prop_assert!((fd - analytic).amax() < 1e-5, "fd {fd} analytic {analytic}");
    }

    #[test]
    fn euler_zxz_round_trips_and_is_a_rotation(phi in -3.1..3.1f64, theta in 0.0..3.1f64, psi in -3.1..3.1f64) {
        let r = rotation_from_euler_zxz(phi, theta, psi);
        let m = r.matrix();
        prop_assert!((m.transpose() * m - nalgebra::Matrix3::identity()).amax() < 1e-14);
        prop_assert!((m.determinant() - 1.0).abs() < 1e-14);
        let e = euler_zxz_from_rotation(&r);
        let r2 = rotation_from_euler_zxz(e[0], e[1], e[2]);
        prop_assert!((r2.matrix() - m).amax() < 1e-12);
        // Equation (1) is the product Rz Rx Rz.
        let prod = Rotation3::from_axis_angle(&Vector3::z_axis(), phi)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), theta)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), psi);
        prop_assert!((prod.matrix() - m).amax() < 1e-14);
        // Quaternion round trip.
        let q = quaternion_from_rotation(&r);
        let r3 = rotation_from_quaternion(q).unwrap();
        prop_assert!((r3.matrix() - m).amax() < 1e-12);
    }

    #[test]
    fn euler_rate_map_matches_differences_of_the_rotation(phi in -3.0..3.0f64, theta in 0.1..3.0f64, psi in -3.0..3.0f64, rates in proptest::array::uniform3(-1.0..1.0f64)) {
        let h = 1e-6;
        let rp = rotation_from_euler_zxz(phi + rates[0] * h, theta + rates[1] * h, psi + rates[2] * h);
        let rm = rotation_from_euler_zxz(phi - rates[0] * h, theta - rates[1] * h, psi - rates[2] * h);
        // omega^ = R_dot R^T
        let r = rotation_from_euler_zxz(phi, theta, psi);
        let rdot = (rp.matrix() - rm.matrix()) / (2.0 * h);
        let w_hat = rdot * r.matrix().transpose();
        let fd = Vector3::new(w_hat[(2, 1)], w_hat[(0, 2)], w_hat[(1, 0)]);
        let w = angular_velocity_from_euler_zxz_rates([phi, theta, psi], rates);
        prop_assert!((fd - w).amax() < 1e-8);
        let back = euler_zxz_rates_from_angular_velocity([phi, theta, psi], &w, 1e-6).unwrap();
        for k in 0..3 { prop_assert!((back[k] - rates[k]).abs() < 1e-9); }
    }

    #[test]
    fn wrench_map_is_the_transpose_of_the_velocity_map(pose in pose_strategy(), f in six_strategy(500.0), twist in six_strategy(1.0)) {
        // Virtual power: f . l_dot = W . twist.
        let model = reference();
        let mut data = model.data();
        update_velocity(&model, &mut data, &pose, &twist);
        let w = leg_forces_to_wrench(&data, &f);
        prop_assert!((f.dot(&data.leg_rates_m_s) - w.dot(&twist)).abs() < 1e-9 * (1.0 + w.norm()));
        let back = wrench_to_leg_forces(&data, &w).unwrap();
        prop_assert!((back - f).amax() < 1e-8);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn condition_number_matches_the_svd_of_the_scaled_jacobian(
        pose in pose_strategy(),
        squash in 0.0..1.0f64,
    ) {
        // Towards singular poses too: the platform pulled down and twisted far (up to 1.2 rad).
        let model = reference();
        let twisted = Pose::new(
            pose.position_base,
            Rotation3::new(Vector3::new(0.0, 0.0, 1.2 * squash)) * pose.rotation,
        );
        let mut data = model.data();
        update_position(&model, &mut data, &twisted);
        let mut j = data.jacobian;
        for i in 0..6 {
            for k in 3..6 {
                j[(i, k)] /= model.characteristic_length_m;
            }
        }
        let sv = j.singular_values();
        let by_svd = sv.max() / sv.min();
        let fast = condition_number(&model, &data);
        prop_assume!(by_svd < 1e6);
        prop_assert!((fast - by_svd).abs() <= 1e-6 * by_svd * by_svd.max(1.0), "{fast} vs {by_svd}");
    }
}

#[test]
fn condition_number_is_infinite_at_a_singular_or_broken_jacobian() {
    let model = reference();
    let mut data = model.data();
    update_position(&model, &mut data, &model.home);
    // Two equal rows: rank 5.
    let row = data.jacobian.row(0).into_owned();
    data.jacobian.set_row(1, &row);
    let c = condition_number(&model, &data);
    assert!(c > 1e7, "condition {c}");
    data.jacobian[(0, 0)] = f64::NAN;
    assert_eq!(condition_number(&model, &data), f64::INFINITY);
}

#[test]
fn home_is_within_limits_and_well_conditioned() {
    let model = reference();
    let mut data = model.data();
    update_position(&model, &mut data, &model.home);
    assert_eq!(limit_states(&model, &data), [LimitState::Within; 6]);
    let c = condition_number(&model, &data);
    assert!(c > 1.0 && c < 20.0, "condition {c}");
}

#[test]
fn limit_states_name_each_leg() {
    let model = reference();
    let mut data = model.data();
    let low = Pose::from_euler_zxz([0.0, 0.0, 0.9], [0.0; 3]);
    update_position(&model, &mut data, &low);
    assert_eq!(limit_states(&model, &data), [LimitState::BelowMin; 6]);
    let high = Pose::from_euler_zxz([0.0, 0.0, 2.5], [0.0; 3]);
    update_position(&model, &mut data, &high);
    assert_eq!(limit_states(&model, &data), [LimitState::AboveMax; 6]);
}

#[test]
fn euler_rates_are_refused_at_home() {
    let err =
        euler_zxz_rates_from_angular_velocity([0.0, 0.0, 0.0], &Vector3::new(0.0, 1.0, 0.0), 1e-6)
            .unwrap_err();
    assert!(matches!(err, Error::EulerSingular { .. }));
}

#[test]
fn fk_reports_unreachable_lengths_instead_of_a_wrong_pose() {
    let model = reference();
    let mut data = model.data();
    // Lengths no pose can have: one leg far longer than the others.
    let lengths = stewart_core::PerLeg::new(1.6, 1.6, 1.6, 1.6, 1.6, 4.5);
    let err = forward_kinematics(
        &model,
        &mut data,
        &lengths,
        &model.home,
        &FkSettings::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, Error::NoConvergence { .. } | Error::Singular { .. }),
        "{err:?}"
    );
    let nan = stewart_core::PerLeg::new(1.6, 1.6, f64::NAN, 1.6, 1.6, 1.6);
    let err = forward_kinematics(&model, &mut data, &nan, &model.home, &FkSettings::default())
        .unwrap_err();
    assert!(matches!(err, Error::InvalidInput { .. }));
}

#[test]
fn fk_from_home_guess_converges_across_the_workspace_in_few_iterations() {
    let model = reference();
    let mut data = model.data();
    let target = Pose::new(
        Vector3::new(0.15, -0.1, 1.75),
        Rotation3::new(Vector3::new(0.1, -0.05, 0.15)),
    );
    update_position(&model, &mut data, &target);
    let lengths = data.leg_lengths_m;
    let sol = forward_kinematics(
        &model,
        &mut data,
        &lengths,
        &model.home,
        &FkSettings::default(),
    )
    .unwrap();
    assert!(sol.iterations <= 8, "{}", sol.iterations);
    assert!((sol.pose.position_base - target.position_base).amax() < 1e-9);
    let _ = Twist::zeros();
}
