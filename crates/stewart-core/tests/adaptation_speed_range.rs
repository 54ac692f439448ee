//! The adaptation's speed range (`AdaptationParams::speed_range`): the friction it learnt is
//! applied up to `speed_range` times the RMS leg speed of the samples learnt from, and fades as
//! `edge / |v|` beyond, so that a law fitted on slow motion is not extrapolated to a fast yield.
//! Checked against the same adaptation without the fade, on the same samples.

mod common;

use stewart_core::controller::adaptation::{Adaptation, AdaptationParams, LegCorrection};
use stewart_core::PerLeg;

#[test]
fn friction_learnt_on_slow_motion_fades_beyond_the_learnt_speeds() {
    // Free motion on a slow sine (10 mm/s peak, RMS 7.1 mm/s), 4 N more Coulomb friction than
    // the model along every leg, for 20 s.
    let faded = learnt_on(AdaptationParams::default(), 0.01, 20.0);
    let full = learnt_on(
        AdaptationParams {
            speed_range: 0.0,
            ..AdaptationParams::default()
        },
        0.01,
        20.0,
    );
    // The same fit either way: the fade is on what is applied, not on what is learnt.
    assert_eq!(faded.corrections(), full.corrections());
    let c = faded.corrections()[0];
    assert!((c.coulomb_n - 4.0).abs() < 0.3, "learnt {c:?}");
    // Within the learnt speeds the same correction; at 0.2 m/s, some 25 times the RMS speed
    // of the samples learnt from (those above the 5 mm/s `min_speed`: about 8 mm/s), the
    // learnt friction's share is edge / |v| of it.
    let slow = PerLeg::repeat(0.008);
    assert_eq!(faded.correction(&slow), full.correction(&slow));
    let fast = PerLeg::repeat(0.2);
    let (f, u) = (faded.correction(&fast)[0], full.correction(&fast)[0]);
    let g = faded.speed_fade(0, 0.2);
    assert!(g > 0.05 && g < 0.09, "fade {g}");
    let offset = faded.corrections()[0].offset_n;
    assert!(
        ((f - offset) - g * (u - offset)).abs() < 1e-9,
        "{f} against {u} x {g}"
    );
    assert!(
        f.abs() < 0.1 * u.abs(),
        "faded correction at 0.2 m/s: {f} N (unfaded {u} N)"
    );
    // Beyond the edge the correction never exceeds its value at the edge.
    let edge = faded.speed_fade(0, 0.0142) * 0.0142;
    for v in [0.02, 0.05, 0.1, 0.5, 2.0] {
        let at = faded.correction(&PerLeg::repeat(v))[0] - offset;
        let at_edge = faded.correction(&PerLeg::repeat(edge))[0] - offset;
        assert!(
            at.abs() <= at_edge.abs() + 1e-9,
            "v = {v}: {at} beyond {at_edge}"
        );
    }
}

#[test]
fn a_calibration_started_from_is_not_faded() {
    // Nothing learnt yet: the calibration's corrections hold at every speed.
    let model = common::reference();
    let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
    let cal = [LegCorrection {
        coulomb_n: 5.0,
        viscous_n_s_m: 30.0,
        offset_n: 1.0,
        stribeck_n: 0.0,
    }; 6];
    a.start_from(&cal, 10.0);
    for v in [0.001, 0.05, 0.3] {
        assert_eq!(a.speed_fade(0, v), 1.0);
        let expected = 5.0 * (v / 1e-3f64).tanh() + 30.0 * v + 1.0;
        assert!((a.correction(&PerLeg::repeat(v))[0] - expected).abs() < 1e-9);
    }
}

#[test]
fn a_speed_range_out_of_bounds_is_refused_naming_it() {
    for bad in [-1.0, 0.5, f64::NAN, f64::INFINITY, 2000.0] {
        let p = AdaptationParams {
            speed_range: bad,
            ..AdaptationParams::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("estimator.adaptation.speed_range"), "{e}");
    }
    for ok in [0.0, 1.0, 2.0, 1000.0] {
        AdaptationParams {
            speed_range: ok,
            ..AdaptationParams::default()
        }
        .validate()
        .unwrap();
    }
}

/// `seconds` of free motion of every leg on a sine of `peak_m_s`, the raw estimate reading
/// 4 N more Coulomb friction than the model.
fn learnt_on(params: AdaptationParams, peak_m_s: f64, seconds: f64) -> Adaptation {
    let model = common::reference();
    let mut a = Adaptation::new(params, &model).unwrap();
    let dt = 1e-3;
    for k in 0..(seconds / dt) as usize {
        let t = k as f64 * dt;
        let v = PerLeg::from_fn(|i, _| peak_m_s * (1.2 * t + i as f64 * 0.4).sin());
        let r = PerLeg::from_fn(|i, _| -4.0 * (v[i] / 1e-3).tanh());
        a.update(&r, &v, true, dt);
    }
    a
}

#[test]
fn a_leg_that_moves_slowly_throughout_is_learnt_below_min_speed() {
    let p = AdaptationParams {
        slow_motion: stewart_core::controller::adaptation::SLOW_MOTION,
        ..AdaptationParams::default()
    };
    let min = p.min_speed_m_s;
    // A fast motion (RMS 14 times min_speed, as the paper's reference): min_speed holds.
    let fast = learnt_on(p, 0.1, 10.0);
    assert_eq!(fast.min_speed_of(0), min);
    // A slow one (peak 6 mm/s, RMS 0.85 min_speed): down to the floor, a tenth.
    let slow = learnt_on(p, 0.006, 10.0);
    assert!((slow.min_speed_of(0) - 0.1 * min).abs() < 1e-12);
    // In between, continuous in the RMS speed: (u / (5 min))^2 of min_speed.
    let mid = learnt_on(p, 0.025, 20.0);
    let m = mid.min_speed_of(0) / min;
    assert!(m > 0.3 && m < 0.7, "{m}");
    // Off: min_speed for every motion; the slow sine then learns only its fastest samples.
    let off = learnt_on(
        AdaptationParams {
            slow_motion: 0.0,
            ..p
        },
        0.006,
        10.0,
    );
    assert_eq!(off.min_speed_of(0), min);
    // Learnt below min_speed, the slow sine's Coulomb error is found; off, only the samples
    // above 5 mm/s of a 6 mm/s peak teach it, and the prior holds it back.
    let (on_c, off_c) = (
        slow.corrections()[0].coulomb_n,
        off.corrections()[0].coulomb_n,
    );
    assert!((on_c - 4.0).abs() < 0.5, "with: {on_c}");
    assert!(
        (on_c - 4.0).abs() < (off_c - 4.0).abs(),
        "with {on_c}, without {off_c}"
    );
}

#[test]
fn a_slow_motion_setting_out_of_bounds_is_refused_naming_it() {
    for bad in [-1.0, 0.5, f64::NAN, f64::INFINITY, 101.0] {
        let e = AdaptationParams {
            slow_motion: bad,
            ..AdaptationParams::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("estimator.adaptation.slow_motion"), "{e}");
    }
}
