//! The estimator front's online adaptation and the contact gate, each checked against what it
//! promises (docs/estimation.md): the adaptation recovers friction and offsets from noisy
//! residuals, moves nothing the motion does not excite, freezes when told, stays bounded; the
//! gate passes nothing below its deadband, opens without a jump, and closes with hysteresis.

mod common;

use proptest::prelude::*;
use stewart_core::controller::adaptation::{Adaptation, AdaptationParams};
use stewart_core::controller::gate::{ContactGate, GateParams};
use stewart_core::{PerLeg, Wrench};

/// A deterministic noise in [-1, 1].
fn noise(k: usize, i: usize) -> f64 {
    let x = ((k * 7919 + i * 104729) % 10007) as f64 / 10007.0;
    2.0 * x - 1.0
}

/// The raw estimated leg force a machine with `dc`, `db`, `d_o` more friction and constant
/// force than the model makes, moving at `v`, with `sigma` of noise.
fn residual(v: f64, dc: f64, db: f64, d_o: f64, sigma: f64, k: usize, i: usize) -> f64 {
    -(dc * (v / 1e-3).tanh() + db * v + d_o) + sigma * noise(k, i)
}

#[test]
fn the_adaptation_recovers_friction_and_offset_from_noisy_free_motion() {
    let model = common::reference();
    let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
    let dt = 1e-3;
    let (dc, db, d_o) = (3.0, 40.0, -2.0);
    for k in 0..40_000 {
        let t = k as f64 * dt;
        // The paper's sine in z: each leg moves both ways, up to 0.16 m/s.
        let v = PerLeg::from_fn(|i, _| 0.15 * (0.785 * t + i as f64 * 0.3).cos());
        let r = PerLeg::from_fn(|i, _| residual(v[i], dc, db, d_o, 5.0, k, i));
        a.update(&r, &v, true, dt);
    }
    for c in a.corrections() {
        assert!((c.coulomb_n - dc).abs() < 0.1 * dc, "{c:?}");
        assert!((c.viscous_n_s_m - db).abs() < 0.05 * db, "{c:?}");
        assert!((c.offset_n - d_o).abs() < 0.15 * d_o.abs(), "{c:?}");
    }
    // And the correction cancels the residual it learnt (to the noise).
    let v = PerLeg::repeat(0.1);
    let r = PerLeg::from_fn(|i, _| residual(v[i], dc, db, d_o, 0.0, 0, i));
    assert!((r + a.correction(&v)).amax() < 0.3);
    assert!(!a.runaway());
}

#[test]
fn nothing_is_learnt_at_rest_in_contact_or_while_disabled() {
    let model = common::reference();
    let params = AdaptationParams::default();
    let mut a = Adaptation::new(params, &model).unwrap();
    let big = PerLeg::repeat(-50.0);
    // At rest (stiction makes the friction anything): nothing. Below a tenth of `min_speed`,
    // the slowest a leg is learnt even with `slow_motion` on (then a steady 1 mm/s, a fifth
    // of `min_speed`, is a slow motion, and is learnt).
    for _ in 0..5_000 {
        a.update(&big, &PerLeg::repeat(0.0004), true, 1e-3);
    }
    assert!(a.corrections().iter().all(|c| c.offset_n == 0.0));
    // Moving, but not free: nothing either.
    for _ in 0..5_000 {
        a.update(&big, &PerLeg::repeat(0.1), false, 1e-3);
    }
    assert!(a.corrections().iter().all(|c| c.offset_n == 0.0));
    // Free again: only after the settle time.
    let settle = (params.settle_s / 1e-3) as usize;
    for _ in 0..settle - 10 {
        a.update(&big, &PerLeg::repeat(0.1), true, 1e-3);
    }
    assert!(a.corrections().iter().all(|c| c.offset_n == 0.0));
    let mut off = Adaptation::new(AdaptationParams::off(), &model).unwrap();
    for _ in 0..5_000 {
        off.update(&big, &PerLeg::repeat(0.1), true, 1e-3);
    }
    assert_eq!(off.correction(&PerLeg::repeat(0.1)), PerLeg::zeros());
}

#[test]
fn a_parameter_the_motion_does_not_excite_is_not_moved() {
    // Moving one way only at one speed: Coulomb, viscous and offset cannot be told apart. The
    // sum is learnt (the correction is right for that motion); the parts stay near the prior's
    // split instead of running off.
    let model = common::reference();
    let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
    let v = PerLeg::repeat(0.1);
    for k in 0..20_000 {
        let r = PerLeg::from_fn(|i, _| residual(v[i], 2.0, 10.0, 1.0, 2.0, k, i));
        a.update(&r, &v, true, 1e-3);
    }
    for c in a.corrections() {
        assert!(c.coulomb_n.abs() < 10.0 && c.offset_n.abs() < 10.0, "{c:?}");
        let sum = c.coulomb_n + c.viscous_n_s_m * 0.1 + c.offset_n;
        assert!((sum - 4.0).abs() < 0.2, "{c:?}");
    }
}

#[test]
fn a_correction_is_bounded_and_its_bound_reported() {
    let model = common::reference();
    let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
    let v = PerLeg::from_fn(|i, _| if i % 2 == 0 { 0.1 } else { -0.1 });
    for _ in 0..20_000 {
        a.update(&PerLeg::repeat(-1e5), &v, true, 1e-3);
    }
    let max = AdaptationParams::default().max_offset_n;
    assert!(a.corrections().iter().all(|c| c.offset_n.abs() <= max));
    assert!(a.runaway());
}

#[test]
fn the_gate_passes_nothing_below_the_deadband_and_a_push_whole_after_opening() {
    let params = GateParams::default();
    let mut g = ContactGate::new(params);
    let small = Wrench::new(2.9, -2.9, 2.0, 0.4, -0.4, 0.0);
    for _ in 0..1000 {
        assert_eq!(g.update(&small, &Wrench::zeros(), 1e-3), Wrench::zeros());
    }
    let push = Wrench::new(100.0, 0.0, -50.0, 0.0, 0.0, 0.0);
    let mut out = Wrench::zeros();
    for _ in 0..1000 {
        out = g.update(&push, &Wrench::zeros(), 1e-3);
    }
    // After 20 time constants the push passes whole. It is a clear contact (above twice the
    // deadband): every axis is open.
    assert!((out - Wrench::new(100.0, 0.0, -50.0, 0.0, 0.0, 0.0)).amax() < 1e-6);
    assert_eq!(g.is_open(), [true; 6]);
    // With each axis on its own, the axes without a force stay closed.
    let mut each = ContactGate::new(GateParams {
        join: f64::INFINITY,
        ..params
    });
    for _ in 0..1000 {
        out = each.update(&push, &Wrench::zeros(), 1e-3);
    }
    assert!((out - Wrench::new(100.0, 0.0, -50.0, 0.0, 0.0, 0.0)).amax() < 1e-6);
    assert_eq!(each.is_open(), [true, false, true, false, false, false]);
}

/// Regression: a push's share on a noisier axis was never felt. With the deadband at three of
/// the estimate's deviations per axis, a push of 50 N along x and -25 N along z on a platform
/// whose fz is four times noisier than fx (steep legs: sigma 2.8 N and 11.7 N, measured on the
/// reference platform scaled by one half, at 50 Hz) moved the platform along x only: the z
/// share stayed below its 35 N deadband.
#[test]
fn a_clear_push_is_felt_along_all_of_its_direction_also_on_a_noisier_axis() {
    let sigma = Wrench::new(2.8, 2.8, 11.7, 0.5, 0.5, 0.5);
    let push = Wrench::new(50.0, 0.0, -25.0, 0.0, 0.0, 0.0);
    let run = |join: f64| {
        let mut g = ContactGate::new(GateParams {
            join,
            ..GateParams::default()
        });
        let mut out = Wrench::zeros();
        for _ in 0..100 {
            out = g.update(&push, &sigma, 0.02);
        }
        out
    };
    let joined = run(GateParams::default().join);
    assert!((joined - push).amax() < 1e-6, "{joined}");
    let each = run(f64::INFINITY);
    assert_eq!(each[2], 0.0, "{each}");
    assert!((each[0] - 50.0).abs() < 1e-6);
}

#[test]
fn a_noise_peak_on_one_axis_opens_only_that_axis_and_a_contact_closes_whole() {
    let params = GateParams::default();
    let d = params.deadband;
    let mut g = ContactGate::new(params);
    // Above its deadband, below twice it: that axis alone.
    let peak = Wrench::new(1.5 * d[0], 0.9 * d[1], -0.9 * d[2], 0.0, 0.0, 0.0);
    g.update(&peak, &Wrench::zeros(), 1e-3);
    assert_eq!(g.is_open(), [true, false, false, false, false, false]);
    // Above twice: every axis, and they stay open while any axis is above its closing level.
    let push = Wrench::new(2.5 * d[0], 0.9 * d[1], 0.0, 0.0, 0.0, 0.0);
    g.update(&push, &Wrench::zeros(), 1e-3);
    assert_eq!(g.is_open(), [true; 6]);
    let fading = Wrench::new(0.3 * d[0], 0.6 * d[1], 0.0, 0.0, 0.0, 0.0);
    g.update(&fading, &Wrench::zeros(), 1e-3);
    assert_eq!(g.is_open(), [true; 6]);
    let gone = Wrench::new(0.3 * d[0], 0.3 * d[1], 0.0, 0.0, 0.0, 0.0);
    g.update(&gone, &Wrench::zeros(), 1e-3);
    assert_eq!(g.is_open(), [false; 6]);
}

#[test]
fn a_join_below_one_is_refused_naming_the_field() {
    for join in [0.5, f64::NAN, -1.0] {
        let err = GateParams {
            join,
            ..GateParams::default()
        }
        .validate()
        .unwrap_err();
        assert!(err.to_string().contains("estimator.gate_join"), "{err}");
    }
    assert!(GateParams {
        join: f64::INFINITY,
        ..GateParams::default()
    }
    .validate()
    .is_ok());
}

#[test]
fn the_gate_closes_with_hysteresis() {
    let params = GateParams::default();
    let d = params.deadband[0];
    let mut g = ContactGate::new(params);
    let fx = |f: f64| Wrench::new(f, 0.0, 0.0, 0.0, 0.0, 0.0);
    g.update(&fx(d + 1.0), &Wrench::zeros(), 1e-3);
    assert!(g.is_open()[0]);
    // Between the close level and the deadband it stays open...
    g.update(&fx(0.6 * d), &Wrench::zeros(), 1e-3);
    assert!(g.is_open()[0]);
    // ...and closes below `close_fraction` of it; reopening needs the deadband again.
    g.update(&fx(0.4 * d), &Wrench::zeros(), 1e-3);
    assert!(!g.is_open()[0]);
    g.update(&fx(0.9 * d), &Wrench::zeros(), 1e-3);
    assert!(!g.is_open()[0]);
}

proptest! {
    /// No jump when contact begins or ends: from one sample to the next the gate's output moves
    /// by at most the estimate's change plus what the deadband eases in one sample.
    #[test]
    fn the_gate_output_never_jumps(
        steps in proptest::collection::vec(-2.0..2.0f64, 2000),
        dt in prop_oneof![Just(0.02), Just(1e-3), Just(1.25e-4)],
    ) {
        let params = GateParams::default();
        let mut g = ContactGate::new(params);
        let ease = 1.0 - (-dt / params.time_constant_s).exp();
        let mut w = Wrench::zeros();
        let mut last = g.update(&w, &Wrench::zeros(), dt);
        for s in steps {
            let before = w;
            // A random walk through the deadband on every axis (pushes starting and ending).
            w = Wrench::from_fn(|k, _| (w[k] + s * if k < 3 { 1.0 } else { 0.2 }).clamp(-20.0, 20.0));
            let out = g.update(&w, &Wrench::zeros(), dt);
            for k in 0..6 {
                let bound = (w[k] - before[k]).abs() + params.deadband[k] * ease + 1e-12;
                prop_assert!((out[k] - last[k]).abs() <= bound, "axis {k}: {} -> {}", last[k], out[k]);
            }
            last = out;
        }
    }
}

proptest! {
    /// The same with a deadband that follows a changing noise level (the estimate's sigma):
    /// the output moves by at most the estimate's change plus one sample's easing of the
    /// largest deadband, never by the deadband's own change.
    #[test]
    fn the_gate_output_never_jumps_when_the_noise_level_changes(
        steps in proptest::collection::vec((-2.0..2.0f64, -1.0..1.0f64), 2000),
        dt in prop_oneof![Just(0.02), Just(1e-3)],
    ) {
        let params = GateParams::default();
        let mut g = ContactGate::new(params);
        let ease = 1.0 - (-dt / params.time_constant_s).exp();
        let (mut w, mut sigma) = (Wrench::zeros(), Wrench::repeat(2.0));
        let mut last = g.update(&w, &sigma, dt);
        let mut largest = g.deadband(&sigma);
        for (s, ds) in steps {
            let before = w;
            w = Wrench::from_fn(|k, _| (w[k] + s).clamp(-60.0, 60.0));
            sigma = Wrench::from_fn(|k, _| (sigma[k] + ds).clamp(0.0, 15.0));
            let d = g.deadband(&sigma);
            for k in 0..6 {
                largest[k] = largest[k].max(d[k]);
            }
            let out = g.update(&w, &sigma, dt);
            for k in 0..6 {
                let bound = (w[k] - before[k]).abs() + largest[k] * ease + 1e-12;
                prop_assert!((out[k] - last[k]).abs() <= bound, "axis {k}: {} -> {}", last[k], out[k]);
            }
            last = out;
        }
    }
}

#[test]
fn the_gate_passes_nothing_the_estimate_cannot_tell_from_its_noise() {
    // A noisy estimate (sigma 10 N, e.g. at 50 Hz) at 2.9 sigma passes nothing, though it is
    // ten times the configured 3 N; at 3.1 sigma the axis opens. Without the noise rule the
    // configured deadband alone applies.
    let params = GateParams::default();
    let sigma = Wrench::new(10.0, 10.0, 10.0, 1.0, 1.0, 1.0);
    let mut g = ContactGate::new(params);
    let below = Wrench::new(29.0, -29.0, 29.0, 2.9, -2.9, 2.9);
    for _ in 0..200 {
        assert_eq!(g.update(&below, &sigma, 0.02), Wrench::zeros());
    }
    g.update(&(below * (31.0 / 29.0)), &sigma, 0.02);
    assert_eq!(g.is_open(), [true; 6]);
    let mut fixed = ContactGate::new(GateParams {
        noise_sigmas: 0.0,
        ..params
    });
    let out = fixed.update(&below, &sigma, 0.02);
    // Open at once, the 3 N deadband easing off over its 50 ms.
    assert_eq!(fixed.is_open(), [true; 6]);
    assert!(
        (out[0] - (29.0 - 3.0 * (-0.4f64).exp())).abs() < 1e-12,
        "{out}"
    );
}

#[test]
fn the_start_tare_zeroes_a_static_load_the_model_does_not_know_and_hides_nothing_after() {
    use stewart_core::controller::observer::{
        EstimatorInput, Method, ObserverParams, WrenchObserver,
    };
    // A machine at rest with 0.3 A more current in every drive than the model expects (an
    // unknown payload, say): the raw estimate reads it; with a start tare it reads zero after
    // the tare window, and a later push is seen whole.
    let model = common::reference();
    let mut data = model.data();
    let pose = model.home;
    stewart_core::kinematics::update_position(&model, &mut data, &pose);
    let legs = data.leg_lengths_m;
    let zero = stewart_core::Twist::zeros();
    let f = stewart_core::dynamics::inverse_dynamics(
        &model,
        &mut data,
        &pose,
        &zero,
        &zero,
        &Wrench::zeros(),
    )
    .unwrap();
    let rest = PerLeg::from_fn(|i, _| model.leg_motor_current(i, f[i], 0.0, 0.0) + 0.3);
    let mut run = |tare: f64, push_from: usize| {
        let params = ObserverParams {
            method: Method::Momentum {
                bandwidth_rad_s: 50.0,
            },
            current_noise_std_a: 0.03,
            contact_on_n: 10.0,
            contact_off_n: 10.0,
            contact_noise_sigmas: 0.0,
            contact_time_constant_s: 0.0,
            condition_limit: f64::INFINITY,
            use_drive_velocities: true,
            velocity_lag_s: None,
            current_lag_s: 0.0,
            adaptation: AdaptationParams::off(),
            start_tare_s: tare,
            tare_inertia: true,
            detect_changes: false,
        };
        let mut obs = WrenchObserver::new(params, 1e-3, &model).unwrap();
        let mut out = vec![];
        for k in 0..1000 {
            let extra = if k >= push_from { 0.2 } else { 0.0 };
            let input = EstimatorInput {
                pose,
                leg_lengths_m: legs,
                leg_rates_m_s: Some(PerLeg::zeros()),
                currents_a: rest + PerLeg::repeat(extra),
                dt_s: 1e-3,
                reference_twist_base: None,
            };
            out.push(obs.update(&model, &mut data, &input).unwrap());
        }
        out
    };
    let untared = run(0.0, usize::MAX);
    let tared = run(0.3, usize::MAX);
    assert!(
        untared[999].wrench_base.amax() > 50.0,
        "the offset reads as a load"
    );
    // (What is left is the observer's own rise within the window: 0.06 N of some 1000 N.)
    assert!(
        tared[999].wrench_base.amax() < 0.5,
        "{:?}",
        tared[999].wrench_base
    );
    // During the tare the estimate reads zero and is not valid.
    assert!(tared[100].wrench_base.amax() == 0.0 && !tared[100].valid);
    // A push after the tare: the same as without the tare, less its offset.
    let pushed = run(0.3, 600);
    let raw_push = run(0.0, 600)[999].wrench_base - untared[999].wrench_base;
    let seen = pushed[999].wrench_base - tared[999].wrench_base;
    assert!((seen - raw_push).amax() < 1e-6, "{seen:?} {raw_push:?}");
}

#[test]
fn calibrated_params_fold_the_corrections_into_the_platform_exactly() {
    use stewart_core::controller::adaptation::{calibrated_params, LegCorrection};
    use stewart_core::params::CalibrationParams;
    use stewart_core::Model;
    let corrections: [LegCorrection; 6] = core::array::from_fn(|i| LegCorrection {
        coulomb_n: 1.0 + 0.3 * i as f64,
        viscous_n_s_m: 10.0 - 4.0 * i as f64,
        offset_n: -5.0 + 2.5 * i as f64,
        stribeck_n: 2.0 - 0.9 * i as f64,
    });
    let reference = common::reference();
    // A file without a calibration (the actuator's drive on every leg) and one with its own
    // per-leg friction, offsets and torque-constant factors.
    let mut calibrated_file = reference.params.clone();
    calibrated_file.calibration = Some(CalibrationParams {
        coulomb_friction: core::array::from_fn(|i| 18.0 + i as f64),
        viscous_friction: core::array::from_fn(|i| 190.0 + 5.0 * i as f64),
        current_offset: core::array::from_fn(|i| 0.02 * i as f64 - 0.05),
        torque_constant_scale: core::array::from_fn(|i| 0.95 + 0.02 * i as f64),
        ..Default::default()
    });
    for nominal_params in [reference.params.clone(), calibrated_file] {
        let nominal = Model::new(nominal_params).unwrap();
        let model = Model::new(calibrated_params(&nominal.params, &corrections)).unwrap();
        let mut adaptation = Adaptation::new(AdaptationParams::default(), &nominal).unwrap();
        adaptation.start_from(&corrections, 1.0);
        // Unchanged: what the adaptation does not learn.
        assert_eq!(model.params.platform, nominal.params.platform);
        assert_eq!(model.params.actuator, nominal.params.actuator);
        for (i, (d, d0)) in model.leg_drives.iter().zip(&nominal.leg_drives).enumerate() {
            assert_eq!(d.force_per_amp_n_a, d0.force_per_amp_n_a, "leg {}", i + 1);
            assert_eq!(d.coulomb_n, d0.coulomb_n + corrections[i].coulomb_n);
            assert_eq!(
                d.viscous_n_s_m,
                d0.viscous_n_s_m + corrections[i].viscous_n_s_m
            );
            assert_eq!(d.stribeck_n, d0.stribeck_n + corrections[i].stribeck_n);
        }
        for (force, v, acc) in [
            (0.0, 0.0, 0.0),
            (350.0, 0.12, 0.5),
            (-120.0, -0.07, -2.0),
            (800.0, 4e-4, 0.0),
            (10.0, -2e-3, 1.0),
            // Within the Stribeck band (0.01 m/s).
            (60.0, 8e-3, 0.2),
            (-30.0, -0.015, 0.0),
        ] {
            let rates = PerLeg::repeat(v);
            // The force the machine's extra friction and offset make the raw estimate miss,
            // by the adaptation's own law (its sign included).
            let learnt = adaptation.correction(&rates);
            for i in 0..6 {
                let k = nominal.leg_drives[i].force_per_amp_n_a;
                let expected = nominal.leg_motor_current(i, force, v, acc) + learnt[i] / k;
                let got = model.leg_motor_current(i, force, v, acc);
                assert!(
                    (got - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
                    "leg {}: {got} vs {expected}",
                    i + 1
                );
            }
        }
    }
}
