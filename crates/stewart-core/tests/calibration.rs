//! Calibration on simulated recordings (noise, mismatch, the plant's own dynamics): contact is
//! found and left out, and what cannot be trusted is refused, never written.

mod common;

use stewart_core::calibration::{
    calibrated_params, identify, identify_stribeck_grid, identify_with, IdentifySettings,
};
use stewart_core::sim::{log_columns, Scenario, Simulation};
use stewart_core::{Model, PerLeg};

/// A free-motion excitation (all axes) with a push in the middle, on a mismatched machine.
const EXCITATION_WITH_PUSH: &str = r#"{
  "duration": 12.0,
  "controller": {"period": 0.001, "compliance": false},
  "plant": {"step": 0.0001, "seed": 23},
  "reference": {
    "x": {"kind": "sine", "offset": 0.0, "amplitude": 0.08, "frequency_hz": 0.37},
    "y": {"kind": "sine", "offset": 0.0, "amplitude": 0.08, "frequency_hz": 0.29, "phase": 1.0},
    "z": {"kind": "sine", "offset": 1.65, "amplitude": 0.15, "frequency_hz": 0.21, "phase": 0.5},
    "phi": {"kind": "sine", "offset": 0.0, "amplitude": 1.0, "frequency_hz": 0.19},
    "theta": {"kind": "sine", "offset": 0.06, "amplitude": 0.04, "frequency_hz": 0.43},
    "psi": {"kind": "sine", "offset": 0.0, "amplitude": -1.0, "frequency_hz": 0.19, "phase": 0.2}
  },
  "impedance": {"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300], "stiffness": [500,500,500,500,500,500]},
  "wrench": [{"start": 5.0, "end": 7.0, "value": [120, -40, -60, 0, 0, 15], "ramp": 0.2}],
  "mismatch": {"payload_mass": 15.0, "friction_scale": 1.3, "torque_constant_scale": 1.04},
  "supervisor": {"contact_force_limit": 1.0e4}
}"#;

struct Recorded {
    time: Vec<f64>,
    lengths: Vec<PerLeg>,
    currents: Vec<PerLeg>,
    rates: Vec<PerLeg>,
}

fn record(model: &Model, json: &str) -> Recorded {
    let mut sim = Simulation::new(model, Scenario::from_json(json).unwrap()).unwrap();
    sim.advance_to(f64::INFINITY).unwrap();
    let cols = log_columns();
    let n = sim.columns();
    let log = sim.log();
    let col = |name: &str| cols.iter().position(|c| c == name).unwrap();
    let per_leg = |prefix: &str, unit: &str, r: usize| {
        PerLeg::from_fn(|i, _| log[r * n + col(&format!("{prefix}_{}_{unit}", i + 1))])
    };
    let rows = log.len() / n;
    Recorded {
        time: (0..rows).map(|r| log[r * n + col("time_s")]).collect(),
        lengths: (0..rows).map(|r| per_leg("leg_length", "m", r)).collect(),
        currents: (0..rows).map(|r| per_leg("current_raw", "a", r)).collect(),
        rates: (0..rows).map(|r| per_leg("leg_rate", "m_s", r)).collect(),
    }
}

#[test]
fn regression_identify_leaves_out_a_push_instead_of_fitting_it() {
    // Before: the push was fitted as payload and K_t (payload +75 kg, K_t x1.38 on the paper
    // run). Now the push's span is rejected by its residual and the rest fits the machine.
    let model = common::reference();
    let rec = record(&model, EXCITATION_WITH_PUSH);
    let id = identify(&model, &rec.time, &rec.lengths, &rec.currents, None).unwrap();
    let covers = id
        .rejected_spans
        .iter()
        .any(|s| s[0] <= 5.05 && s[1] >= 6.95);
    assert!(covers, "rejected {:?}", id.rejected_spans);
    assert!(id.used_spans.iter().all(|s| s[1] < 5.0 || s[0] > 7.0));
    for i in 0..6 {
        let s = id.calibration.torque_constant_scale[i];
        assert!((s - 1.04).abs() < 0.02, "leg {i}: K_t scale {s}");
        let c = id.calibration.coulomb_friction[i];
        assert!((c - 26.0).abs() < 2.0, "leg {i}: Coulomb {c}");
    }
    assert!(
        (id.payload_mass_kg - 15.0).abs() < 3.0,
        "payload {}",
        id.payload_mass_kg
    );
    assert!(id.std.iter().all(|s| *s >= 0.0 && s.is_finite()));
    Model::new(calibrated_params(&model.params, &id)).unwrap();
}

#[test]
fn regression_identify_refuses_a_recording_that_is_contact_throughout() {
    // A push held over the whole recording cannot be told from the drives: refused, not
    // written as a heavier payload.
    let model = common::reference();
    let json = EXCITATION_WITH_PUSH
        .replace(
            r#""start": 5.0, "end": 7.0"#,
            r#""start": 0.0, "end": 12.0"#,
        )
        .replace(r#""duration": 12.0"#, r#""duration": 6.0"#);
    let rec = record(&model, &json);
    match identify(&model, &rec.time, &rec.lengths, &rec.currents, None) {
        Err(e) => assert!(format!("{e}").contains("recording"), "{e}"),
        Ok(id) => {
            // If it is accepted, the constant push must not show up as payload.
            assert!(
                id.payload_mass_kg.abs() < 3.0,
                "payload {}",
                id.payload_mass_kg
            );
        }
    }
}

/// The grid's result at each of `velocities`, and beside each a fit of its own at it
/// (`identify_with` with that Stribeck velocity).
type Fits = Vec<stewart_core::Result<stewart_core::calibration::Identification>>;
fn grid_and_alone(
    model: &Model,
    rec: &Recorded,
    currents: &[PerLeg],
    rates: Option<&[PerLeg]>,
    settings: &IdentifySettings,
    velocities: &[f64],
) -> (Fits, Fits) {
    let (t, l) = (&rec.time, &rec.lengths);
    let grid = identify_stribeck_grid(model, t, l, currents, rates, settings, velocities).unwrap();
    let alone = velocities
        .iter()
        .map(|&v| {
            let one = IdentifySettings {
                stribeck_velocity_m_s: Some(v),
                ..*settings
            };
            identify_with(model, t, l, currents, rates, &one)
        })
        .collect();
    (grid, alone)
}

#[test]
fn the_stribeck_grid_gives_each_velocity_what_its_own_fit_gives_bit_for_bit() {
    // `identify --stribeck auto` prepares the recording once for every velocity; each
    // velocity's result (its value, its refusal) must be what a fit of its own returns.
    let model = common::reference();
    let rec = record(&model, EXCITATION_WITH_PUSH);
    let settings = IdentifySettings::default();
    let velocities = [0.005, 0.02, 0.0, 0.05];
    let (grid, alone) = grid_and_alone(&model, &rec, &rec.currents, None, &settings, &velocities);
    assert_eq!(grid.len(), velocities.len());
    for ((v, from_grid), alone) in velocities.iter().zip(&grid).zip(&alone) {
        // Debug text: every float to its last bit, NaN (a held parameter's VIF) included.
        assert_eq!(format!("{from_grid:?}"), format!("{alone:?}"), "v_st = {v}");
    }
    assert!(grid[0].is_ok() && grid[1].is_ok() && grid[3].is_ok());
    let refused = format!("{}", grid[2].as_ref().unwrap_err());
    assert!(refused.contains("stribeck_velocity"), "{refused}");
    // What no velocity can pass is the outer error, as a fit of its own gives it.
    let short = &rec.time[..150];
    let outer = identify_stribeck_grid(
        &model,
        short,
        &rec.lengths[..150],
        &rec.currents[..150],
        None,
        &settings,
        &velocities,
    )
    .unwrap_err();
    let alone = identify_with(
        &model,
        short,
        &rec.lengths[..150],
        &rec.currents[..150],
        None,
        &settings,
    )
    .unwrap_err();
    assert_eq!(format!("{outer}"), format!("{alone}"));
}

#[test]
fn regression_identify_refuses_legs_outside_the_stroke_and_a_filter_longer_than_the_recording() {
    // Before (a hostile review): an encoder zero that puts the legs past the stroke was fitted,
    // exit 0, a payload of -10 kg written; a 1e9 s band filter asked for 24 TB and aborted the
    // interpreter.
    let model = common::reference();
    let rec = record(&model, EXCITATION_WITH_PUSH);
    let shifted: Vec<PerLeg> = rec.lengths.iter().map(|l| l.add_scalar(0.6)).collect();
    let msg = identify(&model, &rec.time, &shifted, &rec.currents, None)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("leg_lengths") && msg.contains("stroke"),
        "{msg}"
    );
    for band_filter_s in [1e9, f64::INFINITY, -0.01, 0.2 * 12.0] {
        let settings = IdentifySettings {
            band_filter_s,
            ..IdentifySettings::default()
        };
        let msg = identify_with(
            &model,
            &rec.time,
            &rec.lengths,
            &rec.currents,
            None,
            &settings,
        )
        .unwrap_err()
        .to_string();
        assert!(msg.contains("band_filter"), "{band_filter_s}: {msg}");
    }
    // A long filter inside the bound is still taken.
    let settings = IdentifySettings {
        band_filter_s: 0.05,
        ..IdentifySettings::default()
    };
    identify_with(
        &model,
        &rec.time,
        &rec.lengths,
        &rec.currents,
        None,
        &settings,
    )
    .unwrap();
}

#[test]
fn regression_a_latency_of_the_currents_biased_the_payload_and_is_corrected() {
    // Before: currents 4 samples late (a drive's or a logger's latency) were fitted as they
    // came, the payload kilograms off with nothing corrected. Now the lag the residuals show
    // is corrected: the currents shifted by it and the fit repeated.
    let model = common::reference();
    let rec = record(&model, EXCITATION_WITH_PUSH);
    let late: Vec<PerLeg> = (0..rec.currents.len())
        .map(|k| rec.currents[k.saturating_sub(4)])
        .collect();
    let clean = identify(&model, &rec.time, &rec.lengths, &rec.currents, None).unwrap();
    assert_eq!(
        clean.current_shift_s, 0.0,
        "clean: lag {}",
        clean.current_lag_s
    );
    let never = IdentifySettings {
        lag_correction_samples: f64::INFINITY,
        ..IdentifySettings::default()
    };
    let as_recorded = identify_with(&model, &rec.time, &rec.lengths, &late, None, &never).unwrap();
    let corrected = identify(&model, &rec.time, &rec.lengths, &late, None).unwrap();
    let std = clean.std[30];
    // The test can fail: uncorrected, the lag moves the payload by more than two sigmas.
    assert!(
        (as_recorded.payload_mass_kg - clean.payload_mass_kg).abs() > 2.0 * std,
        "uncorrected {} vs {} +- {std}",
        as_recorded.payload_mass_kg,
        clean.payload_mass_kg
    );
    assert_eq!(as_recorded.current_shift_s, 0.0);
    assert!(
        (corrected.payload_mass_kg - clean.payload_mass_kg).abs() < 0.2 * std,
        "corrected {} vs {} +- {std}",
        corrected.payload_mass_kg,
        clean.payload_mass_kg
    );
    for i in 0..6 {
        let (a, b) = (
            corrected.calibration.torque_constant_scale[i],
            clean.calibration.torque_constant_scale[i],
        );
        assert!(
            (a - b).abs() < 0.2 * clean.std[5 * i],
            "leg {i}: K_t {a} vs {b}"
        );
    }
    assert!(
        (corrected.current_shift_s - 4e-3).abs() < 0.3e-3,
        "{}",
        corrected.current_shift_s
    );
    assert!(
        (corrected.current_lag_s - 4e-3).abs() < 0.3e-3,
        "{}",
        corrected.current_lag_s
    );
    // The grid shifts its prepared samples, a fit of its own prepares the recording again:
    // the same result to the bit, with positions differenced and with the drives' rates.
    for rates in [None, Some(&rec.rates[..])] {
        let settings = IdentifySettings::default();
        let (grid, alone) = grid_and_alone(&model, &rec, &late, rates, &settings, &[0.01]);
        let alone = alone[0].as_ref().unwrap();
        assert!(alone.current_shift_s > 3e-3, "{}", alone.current_shift_s);
        // Debug text: every float to its last bit.
        assert_eq!(
            format!("{:?}", grid[0].as_ref().unwrap()),
            format!("{alone:?}")
        );
    }
    let bad = IdentifySettings {
        lag_correction_samples: -1.0,
        ..IdentifySettings::default()
    };
    let err = identify_with(&model, &rec.time, &rec.lengths, &late, None, &bad).unwrap_err();
    assert!(format!("{err}").contains("lag_correction"), "{err}");
    // The grid refuses it as what no velocity can pass, as a fit of its own does.
    let (t, l) = (&rec.time, &rec.lengths);
    let outer = identify_stribeck_grid(&model, t, l, &late, None, &bad, &[0.01]).unwrap_err();
    assert_eq!(format!("{outer}"), format!("{err}"));
}
