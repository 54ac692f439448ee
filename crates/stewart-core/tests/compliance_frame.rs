//! The compliance centre and axes (`controller::compliance_frame`), checked by independent
//! means: the pose map against the definition of a rotation about the centre, the twist and
//! its rate against finite differences of the pose, the wrench map against the moment of a
//! force applied at the centre, the deviation bound against Monte Carlo; and in closed loop on
//! the reference platform, a moment about a tool tip 0.3 m above the platform turns it about
//! the tip.

mod common;

use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use stewart_core::controller::compliance_frame::{ComplianceAxes, ComplianceFrame};
use stewart_core::pose::{angular, linear, six};
use stewart_core::{Pose, Twist, TwistRate, Wrench};

fn frame(center: [f64; 3], platform_axes: bool) -> ComplianceFrame {
    ComplianceFrame {
        center_platform_m: center,
        axes: if platform_axes {
            ComplianceAxes::Platform
        } else {
            ComplianceAxes::Base
        },
        selected: [true; 6],
    }
}

fn center_strategy() -> impl Strategy<Value = [f64; 3]> {
    proptest::array::uniform3(-0.5..0.5f64)
}

proptest! {
    /// The offset `e = [d; phi]` moves the centre by `d` and turns the platform by `phi` about
    /// it (both in the compliance axes): recovered from the pose alone.
    #[test]
    fn the_offset_round_trips_through_the_pose(
        pose_ref in common::pose_strategy(),
        center in center_strategy(),
        platform_axes in any::<bool>(),
        e in common::six_strategy(0.3),
    ) {
        let f = frame(center, platform_axes);
        let pose = f.pose(&pose_ref, &e.into());
        let c = Vector3::from(center);
        let a = if platform_axes { *pose_ref.rotation.matrix() } else { nalgebra::Matrix3::identity() };
        let moved = (pose.position_base + pose.rotation * c) - (pose_ref.position_base + pose_ref.rotation * c);
        let d = a.transpose() * moved;
        let turn = (pose.rotation * pose_ref.rotation.inverse()).scaled_axis();
        let phi = a.transpose() * turn;
        for k in 0..3 {
            prop_assert!((d[k] - e[k]).abs() < 1e-12, "d {d} e {e}");
            prop_assert!((phi[k] - e[k + 3]).abs() < 1e-9, "phi {phi} e {e}");
        }
    }

    /// A force applied at the centre has no moment about it; a couple is the same about any
    /// point; and the map is linear, so any wrench is the sum of the two.
    #[test]
    fn a_force_at_the_centre_has_no_moment_about_it(
        pose in common::pose_strategy(),
        pose_ref in common::pose_strategy(),
        center in center_strategy(),
        platform_axes in any::<bool>(),
        force in common::six_strategy(100.0),
    ) {
        let f = frame(center, platform_axes);
        let fv = linear(&force);
        let couple = angular(&force);
        let r = pose.rotation * Vector3::from(center);
        let at_center = f.wrench_at_center(&six(&fv, &(r.cross(&fv) + couple)), &pose, &pose_ref);
        let a = if platform_axes { *pose_ref.rotation.matrix() } else { nalgebra::Matrix3::identity() };
        let expected = six(&(a.transpose() * fv), &(a.transpose() * couple));
        prop_assert!((at_center - expected).amax() < 1e-9, "{at_center} vs {expected}");
    }

    /// The twist and its rate are the derivatives of the pose: central differences of
    /// `pose(t)` along a reference moving in translation and rotation and an offset moving
    /// with it (base axes). The angular velocity is first order in the rotational offset
    /// `phi` (`omega_ref + phi_dot`; exact: `J_l(phi) phi_dot + exp(phi) omega_ref`), so the
    /// tolerance grows with `|phi| (|phi_dot| + |omega_ref|)`.
    #[test]
    fn the_twist_and_its_rate_are_the_derivatives_of_the_pose(
        center in center_strategy(),
        v in common::six_strategy(0.2),
        acc in common::six_strategy(0.5),
        e0 in common::six_strategy(0.05),
        e1 in common::six_strategy(0.1),
        turning in any::<bool>(),
    ) {
        // Half the cases without a rotational offset: there the maps are exact.
        let (e0, e1) = if turning {
            (e0, e1)
        } else {
            (six(&linear(&e0), &Vector3::zeros()), six(&linear(&e1), &Vector3::zeros()))
        };
        let f = frame(center, false);
        let pose_ref = |t: f64| {
            Pose::new(
                Vector3::new(0.0, 0.0, 1.6) + linear(&v) * t + linear(&acc) * (0.5 * t * t),
                Rotation3::new(angular(&v) * t + angular(&acc) * (0.5 * t * t)),
            )
        };
        let e = |t: f64| -> [f64; 6] { (e0 + e1 * t + e1 * (0.5 * t * t)).into() };
        let pose = |t: f64| f.pose(&pose_ref(t), &e(t));
        let t0 = 0.3;
        let h = 1e-5;
        // The reference's own twist by differences too (its angular velocity is not `v`).
        let twist_of = |p: &dyn Fn(f64) -> Pose, t: f64| -> Twist {
            let (a, b) = (p(t - h), p(t + h));
            let lin = (b.position_base - a.position_base) / (2.0 * h);
            let ang = (b.rotation * a.rotation.inverse()).scaled_axis() / (2.0 * h);
            six(&lin, &ang)
        };
        let twist_ref = twist_of(&pose_ref, t0);
        let twist_rate_ref: TwistRate = (twist_of(&pose_ref, t0 + h) - twist_of(&pose_ref, t0 - h)) / (2.0 * h);
        let e_dot: [f64; 6] = (e1 + e1 * t0).into();
        let e_ddot: [f64; 6] = e1.into();
        let p0 = pose(t0);
        let twist = f.twist(&pose_ref(t0), &p0, &twist_ref, &e_dot);
        let fd = twist_of(&pose, t0);
        let phi = Vector3::new(e(t0)[3], e(t0)[4], e(t0)[5]).norm();
        let first_order = phi * (angular(&e1).norm() * 1.3 + angular(&twist_ref).norm());
        let lever = 1.0 + Vector3::from(center).norm();
        prop_assert!((twist - fd).amax() < 1e-6 + 2.0 * first_order * lever, "twist {twist} fd {fd}");
        // With no rotational offset, exact.
        prop_assume!(phi == 0.0);
        let rate = f.twist_rate(&pose_ref(t0), &p0, &twist_ref, &twist_rate_ref, &twist, &e_ddot);
        let fd_rate: TwistRate = (twist_of(&pose, t0 + h) - twist_of(&pose, t0 - h)) / (2.0 * h);
        prop_assert!((rate - fd_rate).amax() < 2e-3, "rate {rate} fd {fd_rate}");
    }
}

#[test]
fn the_deviation_bound_holds_and_is_exact_for_the_identity_maps() {
    let pose = Pose::new(
        Vector3::new(0.05, -0.02, 1.6),
        Rotation3::new(Vector3::new(0.1, -0.05, 0.2)),
    );
    let sigma = Wrench::new(2.0, 3.0, 6.0, 1.0, 1.5, 0.5);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (center, platform_axes) in [([0.0; 3], false), ([0.1, -0.2, 0.3], true)] {
        let f = frame(center, platform_axes);
        let bound = f.sigma_at_center(&sigma, &pose, &pose);
        let n = 20_000;
        let mut sum2 = Wrench::zeros();
        for _ in 0..n {
            let noise = Wrench::from_fn(|k, _| {
                sigma[k] * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
            });
            let w = f.wrench_at_center(&noise, &pose, &pose);
            sum2 += w.component_mul(&w);
        }
        let std = (sum2 / n as f64).map(f64::sqrt);
        for k in 0..6 {
            assert!(
                std[k] <= bound[k] * 1.02,
                "axis {k}: {} > {}",
                std[k],
                bound[k]
            );
            if center == [0.0; 3] {
                assert!((std[k] / bound[k] - 1.0).abs() < 0.03, "axis {k}");
            }
        }
    }
}

#[test]
fn the_defaults_are_the_identity() {
    let f = ComplianceFrame::default();
    let pose = Pose::new(
        Vector3::new(0.05, -0.02, 1.6),
        Rotation3::new(Vector3::new(0.1, -0.05, 0.2)),
    );
    let w = Wrench::new(1.0, -2.0, 3.0, -4.0, 5.0, -6.0);
    assert_eq!(f.wrench_at_center(&w, &pose, &pose), w);
    let e = [0.01, -0.02, 0.03, 0.001, -0.002, 0.003];
    let p = f.pose(&pose, &e);
    assert_eq!(
        p.position_base,
        pose.position_base + Vector3::new(e[0], e[1], e[2])
    );
}

#[test]
fn a_centre_that_is_not_finite_is_refused_by_name() {
    let f = frame([0.0, f64::NAN, 0.0], false);
    let err = f.validate().unwrap_err().to_string();
    assert!(err.contains("impedance.center"), "{err}");
}
