//! A recording's observer is set up by the loop's front (`EstimatorSpec::observer_params`):
//! the contact rule and every adaptation setting the same, only what has no meaning over a
//! recording changed (issue 11: offline the contact levels were not raised by the estimate's
//! noise, and the look-back and the static split could not be set).

mod common;

use stewart_core::config::{controller_params, AdaptationSpec, ControllerConfig, EstimatorSpec};
use stewart_core::controller::machine_scale::MachineScale;
use stewart_core::recording::{
    check_timestamps, median_interval_s, timestamp_jitter, RecordingSettings,
};
use stewart_core::PerLeg;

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

/// Smooth leg motion (sines, m) at time `t`, quantized as a 2^17-count, 5 mm encoder would.
fn legs_at(t: f64) -> PerLeg {
    let q = 0.005 / 131072.0;
    PerLeg::from_fn(|i, _| {
        let l = 1.6 + 0.1 * (2.0 * std::f64::consts::PI * 0.2 * t + i as f64).sin();
        (l / q).round() * q
    })
}

/// A deterministic noise, uniform in [-1, 1] (splitmix64 of the index).
fn noise(k: usize) -> f64 {
    let mut z = (k as u64)
        .wrapping_add(1)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
}

#[test]
fn timestamps_noisier_than_their_samples_are_told_from_true_jitter() {
    let n = 5000;
    let even: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
    let legs: Vec<PerLeg> = even.iter().map(|&t| legs_at(t)).collect();
    assert_eq!(
        timestamp_jitter(&even, &legs, median_interval_s(&even)),
        None
    );
    // Even samples stamped with noise of 0.5 % and 5 % of a period: refused, the jitter named.
    for amp in [5e-6, 5e-5] {
        let stamped: Vec<f64> = (0..n).map(|k| even[k] + amp * noise(k)).collect();
        let jitter =
            timestamp_jitter(&stamped, &legs, median_interval_s(&stamped)).expect("noisy stamps");
        // Uniform in +-amp: the intervals' rms deviation is amp sqrt(2/3) over the period.
        assert!(
            (jitter / (amp * (2.0f64 / 3.0).sqrt() / 1e-3) - 1.0).abs() < 0.1,
            "{jitter}"
        );
        let err = check_timestamps(&stamped, &legs, median_interval_s(&stamped)).unwrap_err();
        assert!(format!("{err}").contains("`time`"), "{err}");
        // The same with rows dropped (gaps of two and more periods are left out).
        let kept: Vec<usize> = (0..n).filter(|k| k % 7 != 3).collect();
        let t: Vec<f64> = kept.iter().map(|&k| stamped[k]).collect();
        let l: Vec<PerLeg> = kept.iter().map(|&k| legs[k]).collect();
        assert!(timestamp_jitter(&t, &l, median_interval_s(&t)).is_some());
    }
    // Samples truly taken at jittered times (5 %), stamped truly: taken as they are.
    let jittered: Vec<f64> = (0..n).map(|k| even[k] + 5e-5 * noise(k)).collect();
    let legs_jittered: Vec<PerLeg> = jittered.iter().map(|&t| legs_at(t)).collect();
    assert_eq!(
        timestamp_jitter(&jittered, &legs_jittered, median_interval_s(&jittered)),
        None
    );
    check_timestamps(&jittered, &legs_jittered, median_interval_s(&jittered)).unwrap();
    // Even samples with rows dropped (gaps), stamped truly: taken as they are.
    let kept: Vec<usize> = (0..n).filter(|k| k % 7 != 3).collect();
    let t: Vec<f64> = kept.iter().map(|&k| even[k]).collect();
    let l: Vec<PerLeg> = kept.iter().map(|&k| legs[k]).collect();
    assert_eq!(timestamp_jitter(&t, &l, median_interval_s(&t)), None);
    // A still machine shows nothing either way: taken as it is.
    let still = vec![legs[0]; n];
    let stamped: Vec<f64> = (0..n).map(|k| even[k] + 5e-5 * noise(k)).collect();
    assert_eq!(
        timestamp_jitter(&stamped, &still, median_interval_s(&stamped)),
        None
    );
}
