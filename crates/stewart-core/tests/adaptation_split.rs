//! The static split (`adaptation::StaticSplit`, `estimator.adaptation.static_split`): a tare is
//! one wrench at one pose; current offsets are forces along the legs, a payload a wrench fixed
//! to the platform. Away from the tare's pose they differ, and a motion that moves the legs'
//! directions enough tells them apart (docs/estimation.md, "A harder machine").

mod common;

use nalgebra::{Rotation3, Vector3};
use stewart_core::controller::adaptation::{Adaptation, AdaptationParams, Response};
use stewart_core::kinematics::{update_position, wrench_to_leg_forces, Lu6};
use stewart_core::{Model, PerLeg, Pose, Wrench};

/// Per-leg current offsets as the estimate reads them (N; 0.05 A is 26.9 N on the reference
/// platform), and a payload's wrench (N and N m: 20 kg, 0.1 m off the origin in x).
fn machine() -> (PerLeg, Wrench) {
    let offsets = PerLeg::from_column_slice(&[26.9, 20.0, 31.0, 24.0, 29.0, 22.0]);
    let payload = Wrench::from_column_slice(&[0.0, 0.0, -196.2, 0.0, 19.6, 0.0]);
    (offsets, payload)
}

/// A motion in z and x (the paper's z sine with an x sine of another period), m.
fn pose(t: f64) -> Pose {
    let z = 1.6 + 0.2 * (0.25 * core::f64::consts::PI * t).sin();
    let x = 0.1 * (2.0 * core::f64::consts::PI * 0.07 * t).sin();
    Pose::new(Vector3::new(x, 0.0, z), Rotation3::identity())
}

/// The raw leg-force estimate's static load at `pose`: minus the offsets (the correction's
/// sign) plus the payload's wrench along the legs, N.
fn raw(model: &Model, pose: &Pose) -> (PerLeg, nalgebra::Matrix6<f64>) {
    let (offsets, payload) = machine();
    let mut data = model.data();
    update_position(model, &mut data, pose);
    let legs = -offsets + wrench_to_leg_forces(&data, &payload).unwrap();
    (legs, data.jacobian)
}

/// Runs the adaptation as the observer does after a tare over 0.15-0.3 s: the residual after
/// the fixed tare `W0` (and without the split's share) each sample. Returns the adaptation, the
/// tare and its Jacobian.
fn learn(
    model: &Model,
    static_split: bool,
    until_s: f64,
) -> (Adaptation, Wrench, nalgebra::Matrix6<f64>) {
    let params = AdaptationParams {
        static_split,
        ..AdaptationParams::default()
    };
    let mut a = Adaptation::new(params, model).unwrap();
    let dt = 1e-3;
    let (mut w0, mut j0, mut count) = (Wrench::zeros(), nalgebra::Matrix6::zeros(), 0.0);
    for k in 150..300 {
        let (legs, j) = raw(model, &pose(k as f64 * dt));
        w0 += j.transpose() * legs;
        j0 += j;
        count += 1.0;
    }
    let (w0, j0) = (w0 / count, j0 / count);
    a.set_tare_jacobian(&j0);
    let mut lengths = leg_lengths(model, &pose(0.3));
    for k in 301..(until_s / dt) as usize {
        let p = pose(k as f64 * dt);
        let (legs, j) = raw(model, &p);
        let now = leg_lengths(model, &p);
        let rates = (now - lengths) / dt;
        lengths = now;
        a.follow(
            &rates,
            Some(&Response::FirstOrder {
                gain: PerLeg::repeat(1.0),
                midpoint: false,
            }),
        );
        let split = a.split_regressor(&Lu6::new(&j).unwrap());
        // The tare's fixed wrench along the legs at this pose.
        let fixed = j.transpose().lu().solve(&w0).unwrap();
        a.update_with_split(&(legs - fixed), &rates, true, dt, split.as_ref(), None);
    }
    (a, w0, j0)
}

fn leg_lengths(model: &Model, pose: &Pose) -> PerLeg {
    let mut data = model.data();
    update_position(model, &mut data, pose);
    data.leg_lengths_m
}

/// The static load the estimate reads at `pose` (N and N m) and what the tare (with the split's
/// share) removes there.
fn at_pushed_pose(model: &Model, a: &Adaptation, w0: &Wrench) -> (Wrench, Wrench) {
    let p = Pose::new(Vector3::new(0.2, 0.0, 1.3), Rotation3::identity());
    let (legs, j) = raw(model, &p);
    let corrected = j.transpose() * (legs + PerLeg::from_fn(|i, _| a.corrections()[i].offset_n));
    (corrected, *w0 + a.split_offset(&j))
}

#[test]
fn regression_a_wrench_tare_took_per_leg_current_offsets_as_a_fixed_wrench() {
    // Before: the tare was a wrench fixed in the base frame, 19 N off in fx at a pose 0.2 m
    // off in x with 0.05 A offsets on every leg (the harder machine's push x -11 %).
    let model = common::reference();
    let (offsets, _) = machine();
    let (with, w0, _) = learn(&model, true, 30.0);
    let (without, w0_plain, _) = learn(&model, false, 30.0);
    // The split's share against the machine's offsets: what a least-squares fit of the whole
    // motion recovers, noise-free, within the prior's pull.
    let share = with.static_split();
    for i in 0..6 {
        assert!(
            (share[i] - offsets[i]).abs() < 0.1 * offsets[i],
            "leg {i}: split {:.2} N, machine {:.2} N",
            share[i],
            offsets[i]
        );
    }
    let (read, removed) = at_pushed_pose(&model, &with, &w0);
    let (read_plain, removed_plain) = at_pushed_pose(&model, &without, &w0_plain);
    let error = (read - removed).fixed_rows::<3>(0).norm();
    let error_plain = (read_plain - removed_plain).fixed_rows::<3>(0).norm();
    assert!(error < 2.0, "with the split: {error:.2} N left");
    assert!(error_plain > 10.0, "without: {error_plain:.2} N left");
    assert!(!with.runaway());
}

#[test]
fn a_split_the_motion_does_not_excite_is_not_moved() {
    // Legs moving at the tare's pose (a leg rate without a pose change: the regressor is zero
    // there): nothing to tell the offsets from the payload by, and the split stays at none.
    let model = common::reference();
    let params = AdaptationParams {
        static_split: true,
        ..AdaptationParams::default()
    };
    let mut a = Adaptation::new(params, &model).unwrap();
    let (legs, j) = raw(&model, &pose(0.0));
    a.set_tare_jacobian(&j);
    let fixed = j.transpose().lu().solve(&(j.transpose() * legs)).unwrap();
    for k in 0..5000 {
        let rates = PerLeg::repeat(0.1 * (k as f64 * 1e-3).cos());
        a.follow(
            &rates,
            Some(&Response::FirstOrder {
                gain: PerLeg::repeat(1.0),
                midpoint: false,
            }),
        );
        let split = a.split_regressor(&Lu6::new(&j).unwrap());
        assert!(split.unwrap().amax() < 1e-9);
        a.update_with_split(&(legs - fixed), &rates, true, 1e-3, split.as_ref(), None);
    }
    assert!(a.static_split().amax() < 1e-9, "{}", a.static_split());
}

#[test]
fn the_static_split_is_bounded_and_its_bound_is_runaway() {
    // A residual no offsets can explain (a thousand times the offsets): the share stops at the
    // offset bound and the adaptation reports runaway.
    let model = common::reference();
    let params = AdaptationParams {
        static_split: true,
        ..AdaptationParams::default()
    };
    let mut a = Adaptation::new(params, &model).unwrap();
    let (_, j0) = raw(&model, &pose(0.2));
    a.set_tare_jacobian(&j0);
    let mut lengths = leg_lengths(&model, &pose(0.3));
    for k in 301..20_000 {
        let p = pose(k as f64 * 1e-3);
        let (_, j) = raw(&model, &p);
        let now = leg_lengths(&model, &p);
        let rates = (now - lengths) / 1e-3;
        lengths = now;
        a.follow(
            &rates,
            Some(&Response::FirstOrder {
                gain: PerLeg::repeat(1.0),
                midpoint: false,
            }),
        );
        let split = a.split_regressor(&Lu6::new(&j).unwrap()).unwrap();
        let residual = -(split * PerLeg::repeat(3.0e4));
        a.update_with_split(&residual, &rates, true, 1e-3, Some(&split), None);
    }
    let max = a.params().max_offset_n;
    assert!(a.static_split().amax() <= max);
    assert!(a.runaway());
}

#[test]
fn off_the_split_leaves_the_tare_a_fixed_wrench() {
    // The default: no split, whatever the motion (the tare a wrench fixed in the base frame).
    let model = common::reference();
    let (a, _, _) = learn(&model, false, 10.0);
    let (_, j) = raw(&model, &pose(3.0));
    assert_eq!(a.static_split(), PerLeg::zeros());
    assert!(a.split_regressor(&Lu6::new(&j).unwrap()).is_none());
    assert_eq!(a.split_offset(&j), Wrench::zeros());
}
