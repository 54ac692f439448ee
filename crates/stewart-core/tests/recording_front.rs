//! A recording's observer is set up by the loop's front (`EstimatorSpec::observer_params`):
//! the contact rule and every adaptation setting the same, only what has no meaning over a
//! recording changed (issue 11: offline the contact levels were not raised by the estimate's
//! noise, and the look-back and the static split could not be set).

mod common;

use stewart_core::config::{controller_params, AdaptationSpec, ControllerConfig, EstimatorSpec};
use stewart_core::controller::machine_scale::MachineScale;
use stewart_core::recording::{median_interval_s, RecordingSettings};

const CONFIG: &str = r#"{
    "controller": {"period": 0.02},
    "impedance": {"mass": [20, 20, 20, 20, 20, 20], "damping": [300, 300, 300, 300, 300, 300],
                  "stiffness": [500, 500, 500, 500, 500, 500]},
    "estimator": {"method": "momentum", "noise_sigmas": 2.5,
                  "adaptation": {"lookback": 0.3, "static_split": true, "settle": 0.7}}
}"#;

#[test]
fn a_recording_observer_is_the_loop_observer_but_for_what_a_recording_has_not() {
    let model = common::reference();
    let config = ControllerConfig::from_json(CONFIG).unwrap();
    let in_loop = controller_params(
        &config.controller,
        &config.impedance,
        &config.estimator,
        &model.params,
    )
    .estimator;
    let offline =
        RecordingSettings::from_estimator(&config.estimator, 0.02, &model.params, 4.0, 1e3);
    // The contact rule and the adaptation as the loop has them.
    assert_eq!(offline.contact_noise_sigmas, 2.5);
    assert_eq!(offline.contact_noise_sigmas, in_loop.contact_noise_sigmas);
    assert_eq!(offline.contact_on_n, in_loop.contact_on_n);
    assert_eq!(offline.adaptation, in_loop.adaptation);
    assert_eq!(offline.adaptation.lookback_s, 0.3);
    assert!(offline.adaptation.static_split);
    assert_eq!(offline.method, in_loop.method);
    assert_eq!(offline.current_noise_std_a, in_loop.current_noise_std_a);
    // Only these differ.
    assert_eq!(offline.contact_off_n, 4.0);
    assert_eq!(offline.condition_limit, 1e3);
    assert!(offline.detect_changes && !in_loop.detect_changes);
    assert_eq!(offline.start_tare_s, 0.0);
    // And by default, the loop's default rule: 3 sigma.
    let d = EstimatorSpec::default();
    let offline = RecordingSettings::from_estimator(&d, 1e-3, &model.params, 5.0, 1e3);
    assert_eq!(offline.contact_noise_sigmas, 3.0);
}

#[test]
fn the_adaptation_section_is_read_by_one_reader_naming_the_field() {
    let spec = AdaptationSpec::from_json(r#"{"lookback": 0.25, "static_split": true}"#).unwrap();
    assert_eq!(spec.params(&MachineScale::REFERENCE).lookback_s, 0.25);
    assert!(spec.params(&MachineScale::REFERENCE).static_split);
    let err = AdaptationSpec::from_json(r#"{"lookback": "long"}"#).unwrap_err();
    assert!(format!("{err}").contains("lookback"), "{err}");
    let err = AdaptationSpec::from_json(r#"{"look_back": 0.2}"#).unwrap_err();
    assert!(
        format!("{err}").contains("unknown field `look_back`"),
        "{err}"
    );
}

#[test]
fn the_median_interval_of_a_jittery_recording() {
    assert!(median_interval_s(&[0.0]).is_nan());
    assert_eq!(median_interval_s(&[0.0, 0.25, 0.5, 0.75, 5.0]), 0.25);
}
