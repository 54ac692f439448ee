//! The platform file's Stribeck term (`actuator.stribeck_friction`, `.stribeck_velocity`, and
//! their per-leg calibration forms): the friction law it gives, what is refused, and the round
//! trip through a written file.

mod common;

use common::REFERENCE_TOML;
use stewart_core::platform_file::{model_from_toml, params_to_toml};
use stewart_core::Error;

const SMOOTHING: &str =
    "friction_smoothing_velocity = 1.0e-3  # m/s, width of the Coulomb zero crossing";

fn with_actuator(extra: &str) -> String {
    assert!(REFERENCE_TOML.contains(SMOOTHING));
    REFERENCE_TOML.replacen(SMOOTHING, &format!("{SMOOTHING}\n{extra}"), 1)
}

fn calibration(extra: &str) -> String {
    format!(
        "{REFERENCE_TOML}\n[calibration]\ncoulomb_friction = [20.0, 21.0, 22.0, 23.0, 24.0, 25.0]\n\
         viscous_friction = [200.0, 200.0, 200.0, 200.0, 200.0, 200.0]\n\
         current_offset = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
         torque_constant_scale = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n{extra}"
    )
}

/// The law written out by hand (`f64` methods, not the model's `libm` path).
fn law(fc: f64, fst: f64, vst: f64, b: f64, v: f64) -> f64 {
    (fc + fst * (-(v / vst).powi(2)).exp()) * (v / 1e-3).tanh() + b * v
}

#[test]
fn the_stribeck_term_adds_a_breakaway_that_falls_off_over_its_velocity() {
    let plain = model_from_toml(REFERENCE_TOML).unwrap();
    let m = model_from_toml(&with_actuator(
        "stribeck_friction = 10.0\nstribeck_velocity = 0.02",
    ))
    .unwrap();
    assert!(m.has_stribeck && !plain.has_stribeck);
    for v in [
        -0.2, -0.03, -0.005, -1e-4, 0.0, 3e-4, 0.002, 0.01, 0.02, 0.05, 0.4,
    ] {
        for i in 0..6 {
            let f = m.leg_friction_force(i, v);
            let want = law(20.0, 10.0, 0.02, 200.0, v);
            assert!(
                (f - want).abs() < 1e-9 * (1.0 + want.abs()),
                "{v}: {f} {want}"
            );
        }
        // Without the term, the paper's law to the bit; far beyond v_st the two agree.
        assert_eq!(
            plain.leg_friction_force(0, v),
            20.0 * libm::tanh(v / 1e-3) + 200.0 * v
        );
        if v.abs() > 0.2 {
            assert!((m.leg_friction_force(0, v) - plain.leg_friction_force(0, v)).abs() < 1e-9);
        }
    }
    // At 1 mm/s-ish speeds, nearly the whole breakaway (30 N against 20 N).
    assert!((m.leg_coulomb_level_n(0, 0.0) - 30.0).abs() < 1e-12);
    // The default velocity is 10 mm/s: the excess at v = 10 mm/s is 1/e of it.
    let d = model_from_toml(&with_actuator("stribeck_friction = 10.0")).unwrap();
    let excess = d.leg_coulomb_level_n(0, 0.01) - 20.0;
    assert!(
        (excess - 10.0 / std::f64::consts::E).abs() < 1e-9,
        "{excess}"
    );
}

#[test]
fn the_calibration_gives_each_leg_its_own_breakaway() {
    let m = model_from_toml(&calibration(
        "stribeck_friction = [0.0, 5.0, 10.0, 15.0, 20.0, -25.0]\nstribeck_velocity = 0.005",
    ))
    .unwrap();
    for (i, fst) in [0.0, 5.0, 10.0, 15.0, 20.0, -25.0].iter().enumerate() {
        let fc = 20.0 + i as f64;
        let f = m.leg_friction_force(i, 0.003);
        let want = law(fc, *fst, 0.005, 200.0, 0.003);
        assert!(
            (f - want).abs() < 1e-9 * want.abs(),
            "leg {}: {f} {want}",
            i + 1
        );
    }
    // Without per-leg values the actuator section's value holds on every leg.
    let m = model_from_toml(&format!(
        "{}\n[calibration]\ncoulomb_friction = [20.0, 21.0, 22.0, 23.0, 24.0, 25.0]\n\
         viscous_friction = [200.0, 200.0, 200.0, 200.0, 200.0, 200.0]\n\
         current_offset = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
         torque_constant_scale = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n",
        with_actuator("stribeck_friction = 4.0")
    ))
    .unwrap();
    assert!(m.leg_drives.iter().all(|d| d.stribeck_n == 4.0));
}

#[test]
fn a_bad_stribeck_term_is_refused_naming_it() {
    for (extra, field) in [
        ("stribeck_friction = nan", "actuator.stribeck_friction"),
        ("stribeck_friction = inf", "actuator.stribeck_friction"),
        // Below -coulomb_friction (20 N) the breakaway level would be negative.
        ("stribeck_friction = -20.5", "actuator.stribeck_friction"),
        ("stribeck_velocity = 0.0", "actuator.stribeck_velocity"),
        ("stribeck_velocity = -0.01", "actuator.stribeck_velocity"),
        ("stribeck_velocity = 1e-7", "actuator.stribeck_velocity"),
        ("stribeck_velocity = nan", "actuator.stribeck_velocity"),
    ] {
        let err = model_from_toml(&with_actuator(extra)).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::InvalidParameter { .. }), "{msg}");
        assert!(msg.contains(field), "{extra}: {msg}");
    }
    // -coulomb_friction itself is allowed (the friction at rest is then the viscous part's).
    model_from_toml(&with_actuator("stribeck_friction = -20.0")).unwrap();
    let err = model_from_toml(&calibration(
        "stribeck_friction = [0.0, 0.0, -30.0, 0.0, 0.0, 0.0]",
    ))
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, Error::InvalidLegValue { leg: 3, value, .. } if value == -30.0)
            && msg.contains("calibration.stribeck_friction"),
        "{msg}"
    );
    let msg = model_from_toml(&calibration("stribeck_velocity = 20.0"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("calibration.stribeck_velocity"), "{msg}");
    let msg = model_from_toml(&calibration("stribeck_friction = [1.0, 2.0]"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("stribeck_friction"), "{msg}");
}

#[test]
fn a_written_file_keeps_its_stribeck_term() {
    for text in [
        with_actuator("stribeck_friction = 7.5\nstribeck_velocity = 0.015"),
        calibration("stribeck_friction = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]\nstribeck_velocity = 0.03"),
        REFERENCE_TOML.to_string(),
    ] {
        let m = model_from_toml(&text).unwrap();
        let again = model_from_toml(&params_to_toml(&m.params).unwrap()).unwrap();
        assert_eq!(again.params, m.params);
        for v in [0.0, 0.004, -0.02] {
            assert_eq!(again.leg_friction_force(2, v), m.leg_friction_force(2, v));
        }
    }
    // A file without the term is written without it.
    let m = model_from_toml(REFERENCE_TOML).unwrap();
    assert!(!params_to_toml(&m.params).unwrap().contains("stribeck"));
}
