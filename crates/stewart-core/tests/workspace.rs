//! The workspace checks (`workspace`), by independent means: the segment distance against
//! sampling, a move's first stroke failure against `max_travel` along the same line, the leg
//! speeds against differences of leg lengths along the move, the move's twist against
//! differences of its poses.

mod common;

use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;
use stewart_core::kinematics::update_position;
use stewart_core::platform_file::model_from_toml;
use stewart_core::pose::six;
use stewart_core::workspace::{
    check_pose, max_travel, move_sample, segment_distance, validate_move, Check, Reach,
};
use stewart_core::{Model, Pose, Twist};

/// The reference platform file without its `[limits]` section (the last one).
fn without_limits() -> &'static str {
    let text = common::REFERENCE_TOML;
    &text[..text
        .find("\n[limits]")
        .expect("the reference file has limits")]
}

/// The reference platform with only the limits given.
fn with_limits(extra: &str) -> Model {
    model_from_toml(&format!("{}\n[limits]\n{extra}\n", without_limits())).unwrap()
}

fn home_plus(model: &Model, dz: f64) -> Pose {
    Pose::new(
        model.home.position_base + Vector3::new(0.0, 0.0, dz),
        model.home.rotation,
    )
}

proptest! {
    #[test]
    fn the_segment_distance_is_the_sampled_minimum(
        p in proptest::array::uniform12(-1.0..1.0f64),
    ) {
        let v = |k: usize| Vector3::new(p[k], p[k + 1], p[k + 2]);
        let (p0, p1, q0, q1) = (v(0), v(3), v(6), v(9));
        let d = segment_distance(&p0, &p1, &q0, &q1);
        let n = 400;
        let mut sampled = f64::INFINITY;
        for i in 0..=n {
            let a = p0 + (p1 - p0) * (i as f64 / n as f64);
            for j in 0..=n {
                let b = q0 + (q1 - q0) * (j as f64 / n as f64);
                sampled = sampled.min((a - b).norm());
            }
        }
        // Never more than what sampling finds, and within the grid's resolution of it.
        let step = ((p1 - p0).norm() + (q1 - q0).norm()) / n as f64;
        prop_assert!(d <= sampled + 1e-12, "{d} > {sampled}");
        prop_assert!(d >= sampled - step, "{d} << {sampled}");
    }
}

#[test]
fn home_passes_and_each_limit_fails_when_set_below_home() {
    let model = with_limits("");
    let reach = Reach::new(&model);
    let mut data = model.data();
    let r = check_pose(&model, &reach, &mut data, &model.home);
    assert!(r.ok(), "{r:?}");
    // At home every leg is along its home direction: both joint angles zero.
    assert!(r.value[Check::BaseJointAngle.index()] < 1e-7);
    assert!(r.value[Check::PlatformJointAngle.index()] < 1e-7);
    let d_home = r.value[Check::LegDistance.index()];
    let k_home = r.value[Check::Condition.index()];
    let tilted = Pose::new(
        model.home.position_base,
        Rotation3::new(Vector3::new(0.1, 0.0, 0.0)),
    );
    for (limit, check, pose) in [
        (
            format!("leg_min_distance = {}", d_home * 1.01),
            Check::LegDistance,
            model.home,
        ),
        (
            format!("max_condition = {}", k_home * 0.99),
            Check::Condition,
            model.home,
        ),
        (
            "base_joint_max_angle = 0.01".to_string(),
            Check::BaseJointAngle,
            tilted,
        ),
        (
            "platform_joint_max_angle = 0.01".to_string(),
            Check::PlatformJointAngle,
            tilted,
        ),
    ] {
        let m = with_limits(&limit);
        let reach = Reach::new(&m);
        let r = check_pose(&m, &reach, &mut data, &pose);
        assert!(r.failed[check.index()], "{limit}: {r:?}");
        let others = (0..7).filter(|&k| k != check.index()).all(|k| !r.failed[k]);
        assert!(others, "{limit}: {r:?}");
    }
}

#[test]
fn a_moves_first_stroke_failure_is_where_max_travel_ends() {
    let model = with_limits("");
    let reach = Reach::new(&model);
    let mut data = model.data();
    let up = Twist::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    let reach_up = max_travel(&model, &reach, &mut data, &model.home, &up, 2.0).unwrap();
    // Leg length grows with z: the travel ends where the longest leg reaches max_length.
    update_position(&model, &mut data, &home_plus(&model, reach_up));
    assert!((data.leg_lengths_m.max() - model.max_length_m).abs() < 1e-9);
    // A move of 0.8 m up in 2 s crosses that point: its first stroke failure is there.
    let (dz, duration, dt) = (0.8, 2.0, 1e-3);
    let to = home_plus(&model, dz);
    let report = validate_move(&model, &reach, &mut data, &model.home, &to, duration, dt).unwrap();
    let t = report.first_failure_s[Check::Stroke.index()].expect("leaves the stroke");
    let z_at = move_sample(&model.home, &to, duration, t)
        .pose
        .position_base
        .z;
    let z_before = move_sample(&model.home, &to, duration, t - dt)
        .pose
        .position_base
        .z;
    let limit = model.home.position_base.z + reach_up;
    assert!(
        z_before <= limit && limit <= z_at,
        "{z_before} {limit} {z_at}"
    );
    // A move inside passes.
    let inside = home_plus(&model, 0.1);
    let ok = validate_move(&model, &reach, &mut data, &model.home, &inside, 2.0, 1e-3).unwrap();
    assert!(ok.ok(), "{ok:?}");
    assert_eq!(ok.samples, 2001);
}

#[test]
fn the_leg_speed_along_a_move_is_the_rate_of_its_leg_lengths() {
    let model = with_limits("max_leg_speed = 0.1");
    let reach = Reach::new(&model);
    let mut data = model.data();
    let to = Pose::new(
        model.home.position_base + Vector3::new(0.1, -0.05, 0.2),
        Rotation3::new(Vector3::new(0.05, 0.0, 0.1)),
    );
    let duration = 1.0;
    let r = validate_move(&model, &reach, &mut data, &model.home, &to, duration, 1e-3).unwrap();
    // The largest leg rate by differences of leg lengths.
    let h = 1e-5;
    let mut fastest: f64 = 0.0;
    for k in 1..1000 {
        let t = k as f64 * 1e-3;
        let len = |t: f64, data: &mut stewart_core::Data| {
            update_position(
                &model,
                data,
                &move_sample(&model.home, &to, duration, t).pose,
            );
            data.leg_lengths_m
        };
        let rate = (len(t + h, &mut data) - len(t - h, &mut data)) / (2.0 * h);
        fastest = fastest.max(rate.amax());
    }
    let v = r.worst.value[Check::LegSpeed.index()];
    assert!(
        (v - fastest).abs() < 1e-6 * fastest.max(1.0),
        "{v} vs {fastest}"
    );
    assert_eq!(
        r.first_failure_s[Check::LegSpeed.index()].is_some(),
        fastest > 0.1
    );
}

#[test]
fn the_move_twist_is_the_derivative_of_its_poses() {
    let model = common::reference();
    let to = Pose::new(
        model.home.position_base + Vector3::new(0.1, -0.05, 0.2),
        Rotation3::new(Vector3::new(0.2, -0.1, 0.3)),
    );
    let (duration, h) = (1.5, 1e-4);
    for &t in &[0.1, 0.4, 0.75, 1.3] {
        let m = move_sample(&model.home, &to, duration, t);
        let (a, b) = (
            move_sample(&model.home, &to, duration, t - h).pose,
            move_sample(&model.home, &to, duration, t + h).pose,
        );
        let fd = six(
            &((b.position_base - a.position_base) / (2.0 * h)),
            &((b.rotation * a.rotation.inverse()).scaled_axis() / (2.0 * h)),
        );
        assert!((m.twist - fd).amax() < 1e-6, "t {t}: {} vs {fd}", m.twist);
        let (ta, tb) = (
            move_sample(&model.home, &to, duration, t - h).twist,
            move_sample(&model.home, &to, duration, t + h).twist,
        );
        assert!(
            (m.twist_rate - (tb - ta) / (2.0 * h)).amax() < 1e-6,
            "t {t}"
        );
    }
    // At rest at both ends, there at the poses.
    let end = move_sample(&model.home, &to, duration, duration);
    assert_eq!(end.twist, Twist::zeros());
    assert!((end.pose.position_base - to.position_base).norm() < 1e-15);
}

#[test]
fn a_leg_force_limit_below_the_static_load_fails_at_the_start() {
    let model = with_limits("max_leg_force = 100.0");
    let reach = Reach::new(&model);
    let mut data = model.data();
    let to = home_plus(&model, 0.05);
    let r = validate_move(&model, &reach, &mut data, &model.home, &to, 1.0, 0.01).unwrap();
    assert_eq!(r.first_failure_s[Check::LegForce.index()], Some(0.0));
    // The platform (120 kg) and the legs on six legs: a few hundred newtons each.
    let f = r.worst.value[Check::LegForce.index()];
    assert!(f > 150.0 && f < 1000.0, "{f}");
}

#[test]
fn the_reference_platform_s_limits_bound_its_turn_before_the_stroke_does() {
    // With its [limits] (joint cones of 0.6 rad, 80 mm legs) the reference platform's turn
    // about z from home ends at a limit other than the stroke, earlier than without them;
    // moving along x it ends at the stroke either way.
    let model = common::reference();
    let bare = with_limits("");
    let (reach, reach_bare) = (Reach::new(&model), Reach::new(&bare));
    let mut data = model.data();
    let turn = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let s = max_travel(&model, &reach, &mut data, &model.home, &turn, 3.0).unwrap();
    let s_bare = max_travel(&bare, &reach_bare, &mut data, &bare.home, &turn, 3.0).unwrap();
    assert!(s > 0.1 && s < s_bare - 1e-3, "{s} vs {s_bare}");
    let past = Pose::new(
        model.home.position_base,
        Rotation3::new(Vector3::new(0.0, 0.0, s + 1e-6)) * model.home.rotation,
    );
    let r = check_pose(&model, &reach, &mut data, &past);
    assert!(!r.failed[Check::Stroke.index()] && !r.ok(), "{r:?}");
    let x = Twist::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let a = max_travel(&model, &reach, &mut data, &model.home, &x, 3.0).unwrap();
    let b = max_travel(&bare, &reach_bare, &mut data, &bare.home, &x, 3.0).unwrap();
    assert!((a - b).abs() < 1e-9, "{a} vs {b}");
}

#[test]
fn a_bad_limit_or_move_is_refused_by_name() {
    let err = model_from_toml(&format!(
        "{}\n[limits]\nmax_leg_speed = -1.0\n",
        without_limits()
    ))
    .unwrap_err()
    .to_string();
    assert!(err.contains("limits.max_leg_speed"), "{err}");
    let err = model_from_toml(&format!(
        "{}\n[limits]\nmax_speed = 1.0\n",
        without_limits()
    ))
    .unwrap_err()
    .to_string();
    assert!(err.contains("max_speed"), "{err}");
    let model = common::reference();
    let reach = Reach::new(&model);
    let mut data = model.data();
    let h = model.home;
    for (d, dt) in [(0.0, 1e-3), (f64::NAN, 1e-3), (1.0, 0.0), (1e3, 1e-5)] {
        assert!(
            validate_move(&model, &reach, &mut data, &h, &h, d, dt).is_err(),
            "{d} {dt}"
        );
    }
    let zero = Twist::zeros();
    assert!(max_travel(&model, &reach, &mut data, &h, &zero, 1.0).is_err());
}

#[test]
fn regression_a_move_shorter_than_the_step_was_checked_only_at_its_rested_ends() {
    // A hostile review: at 50 Hz a 15 ms move of 0.3 m needs 27.5 m/s of leg speed and passed
    // (samples at 0 and at the end only, both at rest). Now checked at 16 intervals at least:
    // the same speed as with a fine step, within the sampling of the midpoint.
    let model = with_limits("max_leg_speed = 0.5");
    let reach = Reach::new(&model);
    let mut data = model.data();
    let to = Pose::new(
        model.home.position_base + Vector3::new(0.3, 0.0, 0.1),
        model.home.rotation,
    );
    let coarse = validate_move(&model, &reach, &mut data, &model.home, &to, 0.015, 0.02).unwrap();
    let fine = validate_move(&model, &reach, &mut data, &model.home, &to, 0.015, 1e-5).unwrap();
    let k = Check::LegSpeed.index();
    assert!(
        !coarse.ok() && coarse.first_failure_s[k].is_some(),
        "{coarse:?}"
    );
    assert_eq!(coarse.samples, 17);
    let (a, b) = (coarse.worst.value[k], fine.worst.value[k]);
    assert!(a > 20.0 && (a - b).abs() < 0.01 * b, "{a} vs {b}");
}

#[test]
fn regression_max_travel_jumped_over_the_workspace_with_a_far_limit_or_a_fast_turn() {
    // A hostile review: a limit of 1e18 m along x gave 0 (the first of 256 steps was already
    // far outside), a direction of 128 turns per unit gave the whole limit (every step a full
    // turn). Now the step follows the machine: the same travel as with a near limit.
    let model = common::reference();
    let reach = Reach::new(&model);
    let mut data = model.data();
    let h = model.home;
    let x = Twist::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let near = max_travel(&model, &reach, &mut data, &h, &x, 2.0).unwrap();
    let far = max_travel(&model, &reach, &mut data, &h, &x, 1e18).unwrap();
    assert!(near > 0.5 && (far - near).abs() < 1e-9, "{near} vs {far}");
    let turns = 2.0 * core::f64::consts::PI * 128.0;
    let unit = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let fast = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, turns);
    let angle = max_travel(&model, &reach, &mut data, &h, &unit, 3.0).unwrap();
    let s = max_travel(&model, &reach, &mut data, &h, &fast, 2.0).unwrap();
    assert!((s * turns - angle).abs() < 1e-9, "{} vs {angle}", s * turns);
}
