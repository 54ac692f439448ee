//! The controller's force and speed defaults follow the machine (`controller::machine_scale`):
//! on the reference platform they are the constants they replace, bit for bit; on another
//! machine they are the same multiples of its own scales.

mod common;

use stewart_core::config::{
    controller_params, ControllerSpec, EstimatorSpec, ImpedanceSpec, SupervisorSpec,
};
use stewart_core::controller::adaptation::AdaptationParams;
use stewart_core::controller::machine_scale::MachineScale;
use stewart_core::controller::observer::Method;
use stewart_core::params::ModelParams;

fn spec(json: &str) -> (ControllerSpec, ImpedanceSpec, EstimatorSpec) {
    let c: ControllerSpec = serde_json::from_str(r#"{"period": 0.001}"#).unwrap();
    let i: ImpedanceSpec =
        serde_json::from_str(r#"{"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300], "stiffness": [500,500,500,500,500,500]}"#)
            .unwrap();
    let e: EstimatorSpec = serde_json::from_str(json).unwrap();
    (c, i, e)
}

#[test]
fn the_reference_platforms_scaled_defaults_are_the_constants_they_replace() {
    let p = common::reference().params;
    let s = MachineScale::of(&p);
    assert_eq!(s, MachineScale::REFERENCE);
    let (c, i, e) = spec("{}");
    let params = controller_params(&c, &i, &e, &p);
    assert_eq!(params.estimator.contact_on_n, 10.0);
    assert_eq!(params.estimator.contact_off_n, 10.0);
    assert!(matches!(
        params.estimator.method,
        Method::Paper { current_process_noise_a2_per_s } if current_process_noise_a2_per_s == 1e-3
    ));
    let d = params.gate.deadband;
    assert_eq!(&d[..3], &[3.0; 3]);
    assert!(d[3..].iter().all(|m| (m - 0.5).abs() < 1e-15), "{d:?}");
    let a = params.estimator.adaptation;
    assert_eq!(
        (
            a.freeze_force_n,
            a.freeze_moment_n_m,
            a.reference_speed_m_s,
            a.min_speed_m_s
        ),
        (30.0, 10.0, 0.05, 0.005)
    );
    assert_eq!(
        (a.max_coulomb_n, a.max_viscous_n_s_m, a.max_offset_n),
        (100.0, 1000.0, 200.0)
    );
    assert_eq!(a, AdaptationParams::default());
    let (ck, ik, ek) = spec(r#"{"method": "kalman"}"#);
    let kp = controller_params(&ck, &ik, &ek, &p);
    assert!(matches!(
        kp.estimator.method,
        Method::Kalman { force_noise_n2_per_s } if force_noise_n2_per_s == 3e3
    ));
    let sup: SupervisorSpec = serde_json::from_str("{}").unwrap();
    let sp = sup.params(&s);
    assert_eq!(sp.contact_force_limit_n, 140.0);
    assert!(sp.wrench_component_limits[3..]
        .iter()
        .all(|m| (m - 100.0).abs() < 1e-12));
}

/// The reference platform with its forces `k` times larger (friction, mass), its joint circle
/// `r` times larger and its legs `v` times faster.
fn scaled(k: f64, r: f64, v: f64) -> ModelParams {
    let mut p = common::reference().params;
    p.actuator.coulomb_friction *= k;
    p.actuator.viscous_friction *= k;
    p.platform.mass *= k;
    p.platform.joints.radius = p.platform.joints.radius.map(|x| x * r);
    p.limits.max_leg_speed = p.limits.max_leg_speed.map(|x| x * v);
    p
}

#[test]
fn every_force_default_is_the_same_multiple_of_a_machines_own_scale() {
    let (k, r, v) = (40.0, 0.5, 0.1);
    let p = scaled(k, r, v);
    let (c, i, e) = spec("{}");
    let big = controller_params(&c, &i, &e, &p);
    let reference = controller_params(&c, &i, &e, &common::reference().params);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
    assert!(close(
        big.estimator.contact_on_n,
        k * reference.estimator.contact_on_n
    ));
    for axis in 0..3 {
        assert!(close(
            big.gate.deadband[axis],
            k * reference.gate.deadband[axis]
        ));
        assert!(close(
            big.gate.deadband[axis + 3],
            k * r * reference.gate.deadband[axis + 3]
        ));
    }
    let (a, b) = (big.estimator.adaptation, reference.estimator.adaptation);
    assert!(close(a.freeze_force_n, k * b.freeze_force_n));
    assert!(close(a.freeze_moment_n_m, k * r * b.freeze_moment_n_m));
    assert!(close(a.max_coulomb_n, k * b.max_coulomb_n));
    assert!(close(a.max_offset_n, k * b.max_offset_n));
    // Viscous: five times the file's, or the force scale at a fifth of the speed scale if more.
    assert!(close(
        a.max_viscous_n_s_m,
        5.0 * (200.0 * k).max(20.0 * k / (0.2 * 0.5 * v))
    ));
    assert!(close(a.reference_speed_m_s, v * b.reference_speed_m_s));
    assert!(close(a.min_speed_m_s, v * b.min_speed_m_s));
    // The paper method's filter: the same in force terms, k^2 larger (same drives).
    match (big.estimator.method, reference.estimator.method) {
        (
            Method::Paper {
                current_process_noise_a2_per_s: q,
            },
            Method::Paper {
                current_process_noise_a2_per_s: q0,
            },
        ) => assert!(close(q, k * k * q0)),
        other => panic!("{other:?}"),
    }
    let sup: SupervisorSpec = serde_json::from_str("{}").unwrap();
    let s = sup.params(&MachineScale::of(&p));
    assert!(close(s.contact_force_limit_n, 140.0 * k));
    assert!(close(s.wrench_component_limits[5], 100.0 * k * r));
}

#[test]
fn the_force_scale_is_the_larger_of_the_friction_and_a_sixtieth_of_the_weight() {
    let mut p = common::reference().params;
    p.actuator.coulomb_friction = 0.0;
    assert_eq!(MachineScale::of(&p).force_n, 120.0 * 9.81 / 60.0);
    p.actuator.coulomb_friction = 55.0;
    assert_eq!(MachineScale::of(&p).force_n, 55.0);
    // A calibrated file's per-leg friction, not the nominal one.
    p.calibration = Some(stewart_core::params::CalibrationParams {
        coulomb_friction: [60.0, 62.0, 64.0, 66.0, 68.0, 70.0],
        ..Default::default()
    });
    assert_eq!(MachineScale::of(&p).force_n, 65.0);
    // Neither friction nor weight (gravity off): 1 N, not 0 (a zero scale made every default
    // zero, refused naming fields the user never set: hostile review).
    let mut none = common::reference().params;
    none.actuator.coulomb_friction = 0.0;
    none.gravity = [0.0; 3];
    assert_eq!(MachineScale::of(&none).force_n, 1.0);
    // No leg speed limit in the file: 0.5 m/s.
    p.limits.max_leg_speed = None;
    assert_eq!(MachineScale::of(&p).speed_m_s, 0.5);
}

#[test]
fn a_value_the_configuration_sets_is_kept_on_any_machine() {
    let p = scaled(40.0, 0.5, 0.1);
    let (c, i, e) = spec(
        r#"{"contact_threshold": 7.0, "wrench_deadband": [1,2,3,4,5,6], "current_process_noise": 2e-3,
            "adaptation": {"freeze_force": 11.0, "freeze_moment": 1.5, "min_speed": 0.001,
                           "reference_speed": 0.02, "max_coulomb": 3.0, "max_viscous": 4.0, "max_offset": 5.0}}"#,
    );
    let params = controller_params(&c, &i, &e, &p);
    assert_eq!(params.estimator.contact_on_n, 7.0);
    assert_eq!(params.gate.deadband, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert!(matches!(
        params.estimator.method,
        Method::Paper { current_process_noise_a2_per_s } if current_process_noise_a2_per_s == 2e-3
    ));
    let a = params.estimator.adaptation;
    assert_eq!(
        (
            a.freeze_force_n,
            a.freeze_moment_n_m,
            a.min_speed_m_s,
            a.reference_speed_m_s
        ),
        (11.0, 1.5, 0.001, 0.02)
    );
    assert_eq!(
        (a.max_coulomb_n, a.max_viscous_n_s_m, a.max_offset_n),
        (3.0, 4.0, 5.0)
    );
    let sup: SupervisorSpec =
        serde_json::from_str(r#"{"contact_force_limit": 90.0, "wrench_limit": [1,1,1,2,2,2]}"#)
            .unwrap();
    let s = sup.params(&MachineScale::of(&p));
    assert_eq!(s.contact_force_limit_n, 90.0);
    assert_eq!(s.wrench_component_limits, [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
}

#[test]
fn regression_the_leg_speed_limit_ignored_the_platform_files_max_leg_speed() {
    // A desktop hexapod declaring 10 mm/s: before, the supervisor's 0.5 m/s default let its
    // legs be commanded at 48 mm/s (the tenth hostile review). Now the file's limit is the
    // default and a bound on a larger setting; a file without one keeps 0.5 m/s and takes
    // any setting.
    let speed = |file: Option<f64>, set: &str| {
        let mut p = common::reference().params;
        p.limits.max_leg_speed = file;
        let sup: SupervisorSpec = serde_json::from_str(set).unwrap();
        sup.params(&MachineScale::of(&p)).rate.velocity_m_s
    };
    assert_eq!(speed(Some(0.01), "{}"), 0.01);
    assert_eq!(speed(Some(0.01), r#"{"velocity_limit": 0.5}"#), 0.01);
    assert_eq!(speed(Some(0.01), r#"{"velocity_limit": 0.005}"#), 0.005);
    assert_eq!(speed(None, "{}"), 0.5);
    assert_eq!(speed(None, r#"{"velocity_limit": 2.0}"#), 2.0);
    assert_eq!(speed(Some(0.5), "{}"), 0.5); // the reference platform's, as before
}
