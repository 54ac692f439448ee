//! The adaptation's look-back (`AdaptationParams::lookback_s`): a contact undoes what the last
//! look-back's samples taught, so the first samples of a push (the estimate still rising
//! through its filter towards the freeze level while the legs begin to yield) are not learnt.
//! Checked against the same adaptation without a look-back: it learns the push's onset, and in
//! free motion both learn exactly the same.

mod common;

use stewart_core::controller::adaptation::{Adaptation, AdaptationParams, LOOKBACK_PERIODS};
use stewart_core::controller::observer::Method;
use stewart_core::PerLeg;

/// A machine at rest for 3 s, then a push: over its first 40 ms the estimate rises to 30 N
/// along every leg (still below the freeze level as the low-pass sees it) while the legs start
/// to yield at 20 mm/s; then 2 s frozen in contact. Returns the largest learnt correction, N.
fn push_on_a_machine_at_rest(params: AdaptationParams) -> f64 {
    let model = common::reference();
    let mut a = Adaptation::new(params, &model).unwrap();
    let dt = 1e-3;
    for _ in 0..3000 {
        a.update(&PerLeg::repeat(0.5), &PerLeg::zeros(), true, dt);
    }
    for k in 0..40 {
        let push = 30.0 * (k + 1) as f64 / 40.0;
        a.update(&PerLeg::repeat(push), &PerLeg::repeat(0.02), true, dt);
    }
    for _ in 0..2000 {
        a.update(&PerLeg::repeat(100.0), &PerLeg::repeat(0.01), false, dt);
    }
    a.corrections()
        .iter()
        .map(|c| c.coulomb_n.abs().max(c.offset_n.abs()))
        .fold(0.0, f64::max)
}

#[test]
fn regression_a_push_on_a_machine_at_rest_was_learnt_before_the_freeze_saw_it() {
    let with = push_on_a_machine_at_rest(AdaptationParams::default());
    let without = push_on_a_machine_at_rest(AdaptationParams {
        lookback_s: 0.0,
        ..AdaptationParams::default()
    });
    // Without the look-back the onset's 40 ms, the only excited samples, are learnt.
    assert!(without > 1.0, "without the look-back: {without} N");
    assert_eq!(with, 0.0, "with the look-back: {with} N");
}

/// Free motion both ways with a constant friction error for `seconds`; then, if `onset`, the
/// first 40 ms of a push (30 N more along every leg, still below the freeze) and the push
/// frozen for 2 s. The corrections of leg 0.
fn free_motion(params: AdaptationParams, seconds: f64, onset: bool) -> [f64; 3] {
    let model = common::reference();
    let mut a = Adaptation::new(params, &model).unwrap();
    let dt = 1e-3;
    let (dc, db, d_o) = (3.0, 40.0, -2.0);
    let rates = |t: f64| PerLeg::from_fn(|i, _| 0.15 * (0.785 * t + i as f64 * 0.3).cos());
    let residual =
        |v: &PerLeg| PerLeg::from_fn(|i, _| -(dc * (v[i] / 1e-3).tanh() + db * v[i] + d_o));
    let n = (seconds / dt) as usize;
    for k in 0..n {
        let v = rates(k as f64 * dt);
        a.update(&residual(&v), &v, true, dt);
    }
    if onset {
        for k in n..n + 40 {
            let v = rates(k as f64 * dt);
            let push = 30.0 * (k - n + 1) as f64 / 40.0;
            a.update(&(residual(&v) + PerLeg::repeat(push)), &v, true, dt);
        }
        for k in n + 40..n + 2040 {
            let v = rates(k as f64 * dt);
            a.update(&(residual(&v) + PerLeg::repeat(100.0)), &v, false, dt);
        }
    }
    let c = a.corrections()[0];
    [c.coulomb_n, c.viscous_n_s_m, c.offset_n]
}

#[test]
fn free_motion_is_learnt_at_once_exactly_as_without_the_lookback() {
    let none = AdaptationParams {
        lookback_s: 0.0,
        ..AdaptationParams::default()
    };
    for seconds in [0.2, 1.0, 10.0] {
        assert_eq!(
            free_motion(AdaptationParams::default(), seconds, false),
            free_motion(none, seconds, false)
        );
    }
}

#[test]
fn a_contact_undoes_the_onset_of_a_push_in_free_motion() {
    let none = AdaptationParams {
        lookback_s: 0.0,
        ..AdaptationParams::default()
    };
    let truth = free_motion(none, 12.0, false);
    let distance = |c: [f64; 3]| (0..3).map(|k| (c[k] - truth[k]).abs()).fold(0.0, f64::max);
    let with = distance(free_motion(AdaptationParams::default(), 12.0, true));
    let without = distance(free_motion(none, 12.0, true));
    // Without the look-back the onset stays learnt; with it, only the 0.1-0.2 s of free motion
    // before it are lost with it.
    assert!(without > 0.05, "without: {without}");
    assert!(with < 0.2 * without, "with: {with}, without: {without}");
}

#[test]
fn in_a_loop_the_lookback_is_at_least_twenty_periods_unless_off() {
    let model = common::reference();
    let params = |lookback_s: f64| {
        let mut p = common::observer_params(
            Method::Paper {
                current_process_noise_a2_per_s: 1e-3,
            },
            0.03,
        );
        p.adaptation.lookback_s = lookback_s;
        p
    };
    let at = |lookback_s: f64, period_s: f64| {
        params(lookback_s)
            .in_loop(period_s, &model)
            .adaptation
            .lookback_s
    };
    assert_eq!(at(0.3, 1e-3), 0.3);
    assert!((at(0.3, 0.05) - LOOKBACK_PERIODS * 0.05).abs() < 1e-12);
    assert_eq!(at(0.0, 0.05), 0.0);
    assert!(AdaptationParams {
        lookback_s: -1.0,
        ..AdaptationParams::default()
    }
    .validate()
    .is_err());
}

#[test]
fn regression_a_tap_shorter_than_the_lookback_was_learnt_from_its_tail() {
    // 50 Hz, a look-back of 0.4 s (its floor there): a machine at rest, a 0.2 s tap (frozen),
    // then the platform's return with the estimate's tail still decaying through its filter.
    // A freeze shorter than the look-back counted as a noise peak: no settle time, and the
    // tail was learnt (hostile review: 33-93 N s/m per leg on 0.2 s taps at 50 Hz).
    let model = common::reference();
    let params = AdaptationParams {
        lookback_s: 0.4,
        ..AdaptationParams::default()
    };
    let mut a = Adaptation::new(params, &model).unwrap();
    let dt = 0.02;
    for _ in 0..150 {
        a.update(&PerLeg::repeat(0.5), &PerLeg::zeros(), true, dt);
    }
    for _ in 0..10 {
        a.update(&PerLeg::repeat(100.0), &PerLeg::repeat(0.02), false, dt);
    }
    for k in 0..25 {
        let tail = 60.0 * (-(k as f64) * dt / 0.13).exp();
        a.update(&PerLeg::repeat(tail), &PerLeg::repeat(-0.02), true, dt);
    }
    assert!(a
        .corrections()
        .iter()
        .all(|c| c.coulomb_n == 0.0 && c.viscous_n_s_m == 0.0 && c.offset_n == 0.0));
}

#[test]
fn settings_that_are_no_value_here_are_refused_naming_the_field() {
    let d = AdaptationParams::default();
    // "No limit" in a scenario arrives as the largest float.
    for (p, field) in [
        (
            AdaptationParams {
                reference_speed_m_s: f64::MAX,
                ..d
            },
            "reference_speed",
        ),
        (
            AdaptationParams {
                warmup_s: f64::MAX,
                ..d
            },
            "warmup",
        ),
        (
            AdaptationParams {
                settle_s: f64::MAX,
                ..d
            },
            "settle",
        ),
        (
            AdaptationParams {
                prior_s: f64::MAX,
                ..d
            },
            "prior",
        ),
        (
            AdaptationParams {
                time_constant_s: f64::MAX,
                ..d
            },
            "time_constant",
        ),
        (
            AdaptationParams {
                min_speed_m_s: 20.0,
                ..d
            },
            "min_speed",
        ),
        // A contact undoes up to twice the look-back: at most a tenth of the window.
        (
            AdaptationParams {
                lookback_s: 6.0,
                ..d
            },
            "lookback",
        ),
    ] {
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
    assert!(AdaptationParams {
        lookback_s: 1.0,
        ..d
    }
    .validate()
    .is_ok());
    // The 20-period floor stays within a tenth of the window at any rate.
    let slow = d.at_period(1.0);
    assert!((slow.lookback_s - 1.0).abs() < 1e-12 && slow.validate().is_ok());
}

#[test]
fn regression_a_contact_right_after_the_warmup_undid_what_the_warmup_taught() {
    // The warm-up is free by the user's word (nothing freezes it). A push soon after it undid
    // its last look-back's samples: offline at 50 Hz the estimate's bias after free motion
    // both ways went from 1.1-3.6 to 1.8-8.2 N (benches/bench_offline_adaptation.py).
    let model = common::reference();
    let params = AdaptationParams {
        warmup_s: 2.0,
        lookback_s: 0.4,
        ..AdaptationParams::default()
    };
    let mut a = Adaptation::new(params, &model).unwrap();
    let dt = 0.02;
    let mut k = 0;
    while a.warming_up() {
        let v = PerLeg::repeat(0.15 * (0.785 * k as f64 * dt).cos());
        let r = PerLeg::from_fn(|_, _| -(3.0 * (v[0] / 1e-3).tanh() + 40.0 * v[0] - 2.0));
        a.update(&r, &v, false, dt);
        k += 1;
    }
    let learnt = a.corrections();
    for _ in 0..50 {
        a.update(&PerLeg::repeat(100.0), &PerLeg::repeat(0.02), false, dt);
    }
    assert_eq!(a.corrections(), learnt);
}
