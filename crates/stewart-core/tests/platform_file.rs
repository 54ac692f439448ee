//! Platform files: the reference loads, and every kind of bad file is refused with an error that
//! names the field, the value and the rule.

mod common;

use common::REFERENCE_TOML;
use stewart_core::platform_file::model_from_toml;
use stewart_core::Error;

fn with(find: &str, replace: &str) -> String {
    assert!(REFERENCE_TOML.contains(find), "fixture lacks {find}");
    REFERENCE_TOML.replacen(find, replace, 1)
}

fn message(text: &str) -> String {
    model_from_toml(text).unwrap_err().to_string()
}

#[test]
fn reference_loads_with_its_numbers() {
    let m = model_from_toml(REFERENCE_TOML).unwrap();
    assert_eq!(m.platform_mass_kg, 120.0);
    assert!((m.base_joints_base[0].norm() - 1.0).abs() < 1e-15);
    assert!((m.platform_joints_platform[3].norm() - 0.7).abs() < 1e-15);
    assert_eq!(m.home.position_base.z, 1.6);
    assert_eq!(m.params.sensing.encoder_counts_per_rev, 1 << 20);
}

#[test]
fn missing_field_is_named() {
    let msg = message(&with("mass = 4.0                            # kg\n", ""));
    assert!(msg.contains("legs.rod") && msg.contains("mass"), "{msg}");
}

#[test]
fn unknown_field_is_named() {
    let msg = message(&with("[legs.rod]", "[legs.rod]\nmas = 4.0"));
    assert!(msg.contains("legs.rod") && msg.contains("mas"), "{msg}");
}

#[test]
fn wrong_type_is_named() {
    let msg = message(&with("mass = 120.0", "mass = \"heavy\""));
    assert!(msg.contains("platform.mass"), "{msg}");
}

#[test]
fn syntax_error_is_reported_with_its_line() {
    let msg = message(&with("mass = 120.0", "mass = = 120.0"));
    assert!(msg.contains("line"), "{msg}");
}

#[test]
fn nan_and_bad_values_are_refused_with_field_value_and_rule() {
    let cases = [
        (with("mass = 120.0", "mass = nan"), "platform.mass"),
        (with("mass = 120.0", "mass = -1.0"), "platform.mass"),
        (
            with(
                "inertia = [12.0, 12.0, 20.0]",
                "inertia = [12.0, 12.0, 0.0]",
            ),
            "platform.inertia",
        ),
        (
            with("inertia = [12.0, 12.0, 20.0]", "inertia = [1.0, 1.0, 20.0]"),
            "platform.inertia",
        ),
        (with("lead = 0.010", "lead = 0.0"), "actuator.lead"),
        (with("lead = 0.010", "lead = 2.0"), "actuator.lead"),
        (
            with("efficiency = 0.90", "efficiency = 1.2"),
            "actuator.efficiency",
        ),
        (
            with("efficiency = 0.90", "efficiency = 0.0"),
            "actuator.efficiency",
        ),
        (
            with("min_length = 1.20", "min_length = 2.30"),
            "legs.min_length",
        ),
        (
            with(
                "inertia = [0.12, 0.12, 0.004]",
                "inertia = [0.12, 0.13, 0.004]",
            ),
            "legs.rod.inertia",
        ),
        (
            with("torque_constant = 0.95", "torque_constant = inf"),
            "actuator.torque_constant",
        ),
        (
            with("current_noise_std = 0.03", "current_noise_std = -0.03"),
            "sensing.current_noise_std",
        ),
    ];
    for (text, field) in cases {
        let err = model_from_toml(&text).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::InvalidParameter { .. }), "{msg}");
        assert!(msg.contains(field), "{msg} should name {field}");
    }
}

#[test]
fn coincident_joints_are_refused_naming_the_leg() {
    let msg = message(&with(
        "angles_deg = [260.0, 280.0, 20.0, 40.0, 140.0, 160.0]",
        "angles_deg = [260.0, 280.0, 20.0, 20.0, 140.0, 160.0]",
    ));
    assert!(
        msg.contains("base.joints") && msg.contains("leg 4"),
        "{msg}"
    );
}

#[test]
fn home_outside_the_limits_is_refused() {
    let msg = message(&with(
        "position = [0.0, 0.0, 1.6]",
        "position = [0.0, 0.0, 2.6]",
    ));
    assert!(msg.contains("home") && msg.contains("leg"), "{msg}");
}

#[test]
fn singular_home_is_refused() {
    // All platform joints at the same angle pairs as the base: legs meet in pairs, a classic
    // architecture singularity (the platform can turn about z freely).
    let text = with(
        "angles_deg = [220.0, 320.0, 340.0, 80.0, 100.0, 200.0]",
        "angles_deg = [260.0, 280.0, 20.0, 40.0, 140.0, 160.0]",
    )
    .replacen("radius = 0.7", "radius = 1.0", 1);
    let msg = message(&text);
    assert!(msg.contains("singular"), "{msg}");
}

#[test]
fn both_joint_forms_at_once_are_refused() {
    let msg = message(&with(
        "[base.joints]                         # lower (universal) joints b_1..b_6, in B\nradius = 1.0",
        "[base.joints]\nradius = 1.0\npoints = [[1,0,0],[0,1,0],[-1,0,0],[0,-1,0],[0.7,0.7,0],[-0.7,0.7,0]]",
    ));
    assert!(msg.contains("base.joints"), "{msg}");
}

#[test]
fn regression_an_array_longer_than_its_field_was_read_truncated() {
    // The TOML reader filled `gravity` (3 values) from the first three of four and dropped the
    // fourth without a word; the Python bindings caught it, stewart-rt did not.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../python/stewart/presets/reference.toml"
    ))
    .unwrap();
    for (field, from, to) in [
        (
            "gravity",
            "gravity = [0.0, 0.0, -9.81]",
            "gravity = [0.0, 0.0, -9.81, 1.0]",
        ),
        (
            "home.position",
            "position = [0.0, 0.0, 1.6]",
            "position = [0.0, 0.0, 1.6, 2.0]",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let err =
            stewart_core::platform_file::parse_params(&text.replacen(from, to, 1)).unwrap_err();
        let msg = format!("{err}");
        assert!(
            msg.contains(field) && msg.contains("4 values given, the field takes 3"),
            "{msg}"
        );
    }
    // The file as shipped still reads.
    stewart_core::platform_file::model_from_toml(&text).unwrap();
}
