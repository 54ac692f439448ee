//! The platform file's `[calibration]` section: what is refused, and that the refusal says the
//! value and its own rule.

mod common;

use common::REFERENCE_TOML;
use stewart_core::platform_file::model_from_toml;
use stewart_core::Error;

/// The reference with a `[calibration]` whose `field` on leg 3 is `value` (TOML text).
fn calibrated(field: &str, value: &str) -> String {
    let mut rows = vec![
        ("coulomb_friction", ["20.0"; 6]),
        ("viscous_friction", ["200.0"; 6]),
        ("current_offset", ["0.0"; 6]),
        ("torque_constant_scale", ["1.0"; 6]),
    ];
    let mut text = format!("{REFERENCE_TOML}\n[calibration]\n");
    if field == "stribeck_friction" {
        rows.push(("stribeck_friction", ["0.0"; 6]));
    }
    for (name, mut values) in rows {
        if name == field {
            values[2] = value;
        }
        text += &format!("{name} = [{}]\n", values.join(", "));
    }
    text
}

#[test]
fn regression_a_refused_calibration_value_said_must_be_finite_without_the_value() {
    // Before: every refusal of a calibration value read "invalid parameter
    // `calibration.coulomb_friction` of leg 3: must be finite (friction >= 0, |offset| <= 100
    // A, scale in (0.5, 2))", for -1 N as for NaN, and never said the value: a user editing a
    // file, or `--save-calibration` refusing a learnt negative friction, could not tell which
    // number was wrong. Now the value and the field's own rule.
    let cases = [
        (
            "coulomb_friction",
            "-1.5",
            "= -1.5: must be finite and >= 0 N",
        ),
        (
            "viscous_friction",
            "-2.0",
            "= -2: must be finite and >= 0 N s/m",
        ),
        (
            "current_offset",
            "150.0",
            "= 150: must be finite and within +-100 A",
        ),
        (
            "torque_constant_scale",
            "0.4",
            "= 0.4: must be finite and in (0.5, 2)",
        ),
        (
            "torque_constant_scale",
            "nan",
            "= NaN: must be finite and in (0.5, 2)",
        ),
        (
            "stribeck_friction",
            "-25.0",
            "= -25: must be finite, at most 1e8 N",
        ),
    ];
    for (field, value, said) in cases {
        let err = model_from_toml(&calibrated(field, value)).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, Error::InvalidLegValue { leg: 3, .. }),
            "{field} {value}: {msg}"
        );
        let want = format!("`calibration.{field}` of leg 3 {said}");
        assert!(msg.contains(&want), "{field} {value}: {msg}\nwant: {want}");
    }
    // At the bounds: accepted, as before.
    for (field, value) in [
        ("coulomb_friction", "0.0"),
        ("current_offset", "-100.0"),
        ("torque_constant_scale", "1.99"),
        ("stribeck_friction", "-20.0"),
    ] {
        model_from_toml(&calibrated(field, value)).unwrap();
    }
}
