//! The adaptation's Stribeck term (`AdaptationParams::stribeck`): a machine whose friction
//! rises towards rest beyond the file's law is learnt along
//! `exp(-(v / v_st)^2) tanh(v / v_s)`, and a motion that cannot tell that rise from a Coulomb
//! change learns a Coulomb change (docs/estimation.md, "Stribeck friction in the adaptation").
//!
//! The machine's error here is not written with the adaptation's regressor: its breakaway is
//! `F_c (r - 1) exp(-|v / v_b|^1.6)`, another bell at another width than the file's 10 mm/s
//! (the bench's plant has the model's shape; a real screw has its own), with noise.

mod common;

use stewart_core::controller::adaptation::{Adaptation, AdaptationParams, Response};
use stewart_core::PerLeg;

/// The machine's Coulomb friction beyond the file's, N, and its breakaway beyond that, N.
const DC: f64 = 6.0;
const BREAKAWAY: f64 = 8.0;
/// The breakaway's width, m/s (the file's Stribeck velocity is 0.01 m/s).
const V_B: f64 = 0.012;

/// The friction error the raw estimate reads on a leg at rate `v` (m/s) of a machine with
/// this breakaway (N), N (the model's smoothing velocity 1 mm/s).
fn error_of(breakaway: f64, v: f64) -> f64 {
    let s = (v / 1e-3).tanh();
    -(DC * s + breakaway * (-(v / V_B).abs().powf(1.6)).exp() * s)
}

fn error(v: f64) -> f64 {
    error_of(BREAKAWAY, v)
}

/// A deterministic noise of about `amp` N RMS (a sum of incommensurate sines).
fn noise(t: f64, i: usize, amp: f64) -> f64 {
    let k = i as f64;
    amp * ((371.3 * t + k).sin() + (913.7 * t + 2.0 * k).sin()) * core::f64::consts::FRAC_1_SQRT_2
}

/// Free motion at `peak` m/s (a sine per leg, each its own phase) for `seconds`, at 1 kHz,
/// through a 30 ms first-order filter (the paper method's residual filter) as in the loop.
fn learnt(params: AdaptationParams, peak: f64, seconds: f64) -> Adaptation {
    learnt_on(params, BREAKAWAY, peak, seconds)
}

/// [`learnt`] on a machine with this breakaway, N.
fn learnt_on(params: AdaptationParams, breakaway: f64, peak: f64, seconds: f64) -> Adaptation {
    learnt_with(&common::reference(), params, breakaway, peak, seconds)
}

/// [`learnt_on`] for a controller on the platform file `model`.
fn learnt_with(
    model: &stewart_core::Model,
    params: AdaptationParams,
    breakaway: f64,
    peak: f64,
    seconds: f64,
) -> Adaptation {
    let mut a = Adaptation::new(params, model).unwrap();
    let dt = 1e-3;
    let g = 1.0 - (-dt / 0.03_f64).exp();
    let response = Response::FirstOrder {
        gain: PerLeg::repeat(g),
        midpoint: false,
    };
    let mut raw = PerLeg::zeros();
    for k in 0..(seconds / dt) as usize {
        let t = k as f64 * dt;
        let v = PerLeg::from_fn(|i, _| peak * (0.785 * t + 0.5 * i as f64).sin());
        for i in 0..6 {
            raw[i] += g * (error_of(breakaway, v[i]) - raw[i]);
        }
        let measured = PerLeg::from_fn(|i, _| raw[i] + noise(t, i, 0.5));
        a.follow(&v, Some(&response));
        a.update_filtered(&measured, &v, true, dt);
    }
    a
}

/// The largest |error + correction| of leg 0 over rates in the band `lo..hi` (m/s), each sign,
/// the correction of a constant rate (the filter settled), N.
fn worst_left(a: &Adaptation, lo: f64, hi: f64) -> f64 {
    let mut worst = 0.0f64;
    for k in 0..=40 {
        let v = lo + (hi - lo) * k as f64 / 40.0;
        for v in [v, -v] {
            let c = a.correction(&PerLeg::repeat(v))[0] - a.corrections()[0].offset_n;
            worst = worst.max((error(v) + c).abs());
        }
    }
    worst
}

/// The defaults with the Stribeck term off.
fn without_stribeck() -> AdaptationParams {
    AdaptationParams {
        stribeck: false,
        ..AdaptationParams::default()
    }
}

#[test]
fn a_breakaway_beyond_the_file_is_learnt_and_what_is_left_near_rest_falls() {
    // The paper's z sine as the legs see it (0.14 m/s at most), 20 s.
    let with = learnt(AdaptationParams::default(), 0.14, 20.0);
    let without = learnt(without_stribeck(), 0.14, 20.0);
    let (c, c0) = (with.corrections()[0], without.corrections()[0]);
    assert_eq!(c0.stribeck_n, 0.0);
    // The breakaway's amplitude found within its shape's difference (the file's bell is
    // narrower), the Coulomb change within 1 N.
    assert!(
        c.stribeck_n > 0.6 * BREAKAWAY && c.stribeck_n < 1.3 * BREAKAWAY,
        "learnt {c:?}"
    );
    assert!((c.coulomb_n - DC).abs() < 1.0, "learnt {c:?}");
    // Between the learning's slowest rate (5 mm/s) and 30 mm/s, where the breakaway is, the
    // error left: a third of what the three-term law leaves, or less.
    let (left, left0) = (
        worst_left(&with, 0.005, 0.03),
        worst_left(&without, 0.005, 0.03),
    );
    assert!(
        left < left0 / 3.0,
        "left {left} N with the term, {left0} N without"
    );
    // Fast, both laws agree with the machine within 1 N.
    let (fast, fast0) = (
        worst_left(&with, 0.05, 0.14),
        worst_left(&without, 0.05, 0.14),
    );
    assert!(fast < 1.0 && fast0 < 2.0, "{fast} {fast0}");
}

#[test]
fn a_coulomb_change_on_a_motion_within_the_stribeck_band_is_learnt_as_coulomb() {
    // A machine without a breakaway beyond the file, on a slow sine (10 mm/s at most, learnt
    // above 5 mm/s): there a Coulomb change and a Stribeck term are nearly one regressor. The
    // prior holds what the motion cannot tell apart at no Stribeck term, so the error is
    // learnt as the Coulomb change it is, not split into a law that is wrong at speed (with a
    // diagonal prior: 2.9 N Coulomb and 1.8 N Stribeck of a 4 N error).
    let a = learnt_on(AdaptationParams::default(), 0.0, 0.01, 30.0);
    let c = a.corrections()[0];
    assert!(c.stribeck_n.abs() < 0.5, "learnt {c:?}");
    assert!((c.coulomb_n - DC).abs() < 0.5, "learnt {c:?}");
    // And a machine with one, on the same motion: the band's own shape is learnt from
    // (5-10 mm/s), what is left there within 1 N.
    let b = learnt(AdaptationParams::default(), 0.01, 30.0);
    let left = worst_left(&b, 0.005, 0.01);
    assert!(left < 1.0, "left {left} N, learnt {:?}", b.corrections()[0]);
}

#[test]
fn with_the_term_off_the_stribeck_correction_is_zero_at_every_speed() {
    let off = without_stribeck();
    let a = learnt(off, 0.14, 10.0);
    for c in a.corrections() {
        assert_eq!(c.stribeck_n, 0.0);
    }
    assert_eq!(a.filtered_regressor(0)[3], 0.0);
}

/// [`learnt`] for a momentum-type estimate at period `dt` (s): the estimate takes the machine's
/// error over each interval (its mean over ten sub-steps) through a first order at the
/// interval's middle, and the adaptation is told the interval's mean rate and Coulomb
/// direction (computed here over the same sub-steps, not by the core's quadrature).
fn learnt_over_intervals(params: AdaptationParams, dt: f64, seconds: f64) -> Adaptation {
    let model = common::reference();
    let mut a = Adaptation::new(params, &model).unwrap();
    let g = 1.0 - (-dt / 0.03_f64).exp();
    let response = Response::FirstOrder {
        gain: PerLeg::repeat(g),
        midpoint: true,
    };
    let rate = |t: f64, i: usize| 0.14 * (0.785 * t + 0.5 * i as f64).sin();
    let mut raw = PerLeg::zeros();
    for k in 1..(seconds / dt) as usize {
        let t = k as f64 * dt;
        let (mut travel, mut direction, mut err) = (PerLeg::zeros(), PerLeg::zeros(), [0.0; 6]);
        for i in 0..6 {
            for j in 0..10 {
                let v = rate(t - dt + (j as f64 + 0.5) * dt / 10.0, i);
                travel[i] += v / 10.0;
                direction[i] += (v / 1e-3).tanh() / 10.0;
                err[i] += error(v) / 10.0;
            }
            raw[i] += g * (err[i] - raw[i]);
        }
        let v = PerLeg::from_fn(|i, _| rate(t, i));
        let measured = PerLeg::from_fn(|i, _| raw[i] + noise(t, i, 0.5));
        a.follow_interval(&v, Some((&travel, &direction)), Some(&response));
        a.update_filtered(&measured, &v, true, dt);
    }
    a
}

#[test]
fn a_momentum_type_estimate_learns_the_breakaway_over_its_intervals_at_1_khz_and_50_hz() {
    // The interval's Stribeck regressor is the Coulomb direction's mean times the bell at the
    // mean rate: at 50 Hz the rate moves 2 mm/s a sample, against the 12 mm/s bell. The
    // amplitude found on the file's narrower bell: 9.9-10.2 N of the machine's 8 N (its
    // error left a quarter of the three-term law's).
    for dt in [1e-3, 0.02] {
        let with = learnt_over_intervals(AdaptationParams::default(), dt, 20.0);
        let without = learnt_over_intervals(without_stribeck(), dt, 20.0);
        let c = with.corrections()[0];
        assert!(
            c.stribeck_n > 0.6 * BREAKAWAY && c.stribeck_n < 1.5 * BREAKAWAY,
            "dt {dt}: learnt {c:?}"
        );
        let (left, left0) = (
            worst_left(&with, 0.005, 0.03),
            worst_left(&without, 0.005, 0.03),
        );
        assert!(
            left < left0 / 2.5,
            "dt {dt}: left {left} N, {left0} N without"
        );
    }
}

#[test]
fn regression_the_learnt_law_went_negative_near_rest_on_a_file_with_little_coulomb_friction() {
    // A file with 2 N of Coulomb friction and a machine whose friction near rest is 5 N below
    // the file's bell (a breakaway of -5 N, beyond the 2 N): the fit's Stribeck change went
    // below -(F_c + dc), a negative friction at rest, which the platform reader refuses in a
    // calibrated file (`--save-calibration` failed on every such run: a hostile review found
    // it from noise alone). Now held at the bound, and the calibrated file is read.
    use stewart_core::controller::adaptation::calibrated_params;
    let reference = common::reference();
    let mut params = reference.params.clone();
    params.actuator.coulomb_friction = 2.0;
    let model = stewart_core::Model::new(params).unwrap();
    let a = learnt_with(
        &model,
        AdaptationParams::default(),
        -(DC + 2.0 + 5.0),
        0.14,
        20.0,
    );
    for (i, c) in a.corrections().iter().enumerate() {
        let rest = model.leg_drives[i].coulomb_n + c.coulomb_n + c.stribeck_n;
        assert!(
            rest >= -1e-9,
            "leg {}: friction at rest {rest} N, {c:?}",
            i + 1
        );
    }
    stewart_core::Model::new(calibrated_params(&model.params, &a.corrections())).unwrap();
    // Off, the same machine leaves the term at zero.
    let off = without_stribeck();
    let b = learnt_with(&model, off, -(DC + 2.0 + 5.0), 0.14, 20.0);
    assert!(b.corrections().iter().all(|c| c.stribeck_n == 0.0));
}

#[test]
fn a_calibration_started_from_with_the_term_off_has_no_stribeck_term() {
    // The controller restarts its adaptation from what it learnt when its settings are swapped
    // (Controller::set_params): a Stribeck term learnt with the term on must not be reported
    // (nor saved) once it is off, where its regressor is zero.
    use stewart_core::controller::adaptation::LegCorrection;
    let model = common::reference();
    let learnt = [LegCorrection {
        coulomb_n: 3.0,
        viscous_n_s_m: 20.0,
        offset_n: 1.0,
        stribeck_n: 6.0,
    }; 6];
    for (on, expected) in [(true, 6.0), (false, 0.0)] {
        let params = AdaptationParams {
            stribeck: on,
            ..AdaptationParams::default()
        };
        let mut a = Adaptation::new(params, &model).unwrap();
        a.start_from(&learnt, 10.0);
        let c = a.corrections()[0];
        assert_eq!((c.coulomb_n, c.stribeck_n), (3.0, expected), "on: {on}");
    }
}
