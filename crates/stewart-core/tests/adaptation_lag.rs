//! The online adaptation against an estimate that lags (issue 11, the harder machine): the
//! raw estimate of every method reaches the model's friction error through a filter, and the
//! adaptation must fit and correct through the same filter; its prior must pull Coulomb and
//! viscous friction alike; and what a tare taken while moving holds is not pulled back
//! (docs/estimation.md, "A harder machine").

mod common;

use stewart_core::controller::adaptation::{Adaptation, AdaptationParams, LegCorrection, Response};
use stewart_core::PerLeg;

/// The friction error beyond the model a leg of the harder machine reads (friction x1.5 and
/// K_t -3 %: 10.9 N Coulomb, 109 N s/m viscous) and a constant, N.
const DC: f64 = 10.9;
const DB: f64 = 109.0;
const DO: f64 = -25.0;

fn error(v: f64) -> f64 {
    -(DC * (v / 1e-3).tanh() + DB * v + DO)
}

/// The paper's sine in z seen by the legs: 0.14 m/s at most, a reversal every 4 s (at 2 s).
fn rates(t: f64) -> PerLeg {
    PerLeg::from_fn(|i, _| 0.14 * (0.785 * t + 0.02 * i as f64).cos())
}

/// A first-order filter of time constant `tau` (s): what the paper method's residual filter and
/// the momentum observer do to a leg-force error.
fn gain(tau: f64, dt: f64) -> f64 {
    1.0 - (-dt / tau).exp()
}

#[test]
fn regression_the_correction_did_not_lag_like_the_estimate_and_swung_at_each_reversal() {
    // The raw estimate is the friction error through a 30 ms filter. The adaptation used to fit
    // it against the regressor at the sample's own rates and add its correction unfiltered: at a
    // reversal the correction flipped at once and the raw estimate over tens of ms, a swing of
    // up to twice the Coulomb error per leg (-70 to +110 N in fz at friction x1.5 in the loop).
    let model = common::reference();
    let (dt, tau) = (1e-3, 0.03);
    let mut lagged = Adaptation::new(AdaptationParams::default(), &model).unwrap();
    let mut plain = Adaptation::new(AdaptationParams::default(), &model).unwrap();
    let mut raw = PerLeg::zeros();
    let (mut worst_lagged, mut worst_plain) = (0.0f64, 0.0f64);
    for k in 0..30_000 {
        let t = 0.4 + k as f64 * dt;
        let v = rates(t);
        let g = gain(tau, dt);
        raw += (PerLeg::from_fn(|i, _| error(v[i])) - raw) * g;
        lagged.follow(
            &v,
            Some(&Response::FirstOrder {
                gain: PerLeg::repeat(g),
                midpoint: false,
            }),
        );
        // After 20 s of learning, the corrected estimate through the reversals that follow.
        if t > 20.0 {
            worst_lagged = worst_lagged.max((raw + lagged.filtered_correction()).amax());
            worst_plain = worst_plain.max((raw + plain.correction(&v)).amax());
        }
        lagged.update_filtered(&raw, &v, true, dt);
        plain.update(&raw, &v, true, dt);
    }
    // Through the same filter: the correction cancels the lagged error, reversals included.
    assert!(worst_lagged < 1.5, "{worst_lagged}");
    for c in lagged.corrections() {
        assert!((c.coulomb_n - DC).abs() < 0.02 * DC, "{c:?}");
        assert!((c.viscous_n_s_m - DB).abs() < 0.02 * DB, "{c:?}");
    }
    // Unfiltered, as before: the reversals leave most of two Coulomb errors.
    assert!(worst_plain > DC, "{worst_plain}");
}

#[test]
fn regression_the_prior_pulled_coulomb_harder_than_viscous_and_split_them_wrong_at_the_warmup_end()
{
    // The harder machine's 5 s warm-up: one reversal (at 2 s) in the data. The prior used to be
    // 0.2 s of excitation at a fixed 0.05 m/s: against a motion at 0.14 m/s it held Coulomb
    // 4-8 times harder than viscous, and the fit moved Coulomb's share into the viscous term
    // (Coulomb 8.4 N of 10.9, viscous 138 N s/m of 109). Scaled by each parameter's own
    // excitation the pull is the same share for each: within 5 %.
    let model = common::reference();
    let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
    let dt = 1e-3;
    for k in 0..4_900 {
        let v = rates(0.4 + k as f64 * dt);
        let r = PerLeg::from_fn(|i, _| error(v[i]));
        a.update(&r, &v, true, dt);
    }
    for c in a.corrections() {
        assert!((c.coulomb_n - DC).abs() < 0.05 * DC, "{c:?}");
        assert!((c.viscous_n_s_m - DB).abs() < 0.05 * DB, "{c:?}");
    }
}

#[test]
fn regression_the_prior_pulled_the_friction_share_of_a_moving_tare_towards_zero() {
    // A tare taken at 0.14 m/s holds the friction error of that motion, 26 N per leg here; the
    // observer carries it with the legs, and what the adaptation learns from is the estimate
    // less the tare: the friction error less that constant. The prior held the constant term
    // at zero as `do`, which must be -26 N here: its pull left the learnt correction 1 N per
    // leg off (3-4 N in fz on the paper's platform, measured in the loop). Held at zero beyond
    // the tare's share (Adaptation::set_tare), 0.3 N is left: the prior's own share (2 % of
    // the data at the 10 s window) of the friction terms themselves.
    let model = common::reference();
    let (s0, v0) = (1.0, 0.14);
    let taken = DC * s0 + DB * v0;
    let worst = |told: bool| {
        let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
        if told {
            a.set_tare(&[nalgebra::Vector4::new(s0, v0, 0.0, 0.0); 6]);
        }
        let dt = 1e-3;
        let mut worst = 0.0f64;
        for k in 0..20_000 {
            let v = rates(0.4 + k as f64 * dt);
            // Friction alone (no offset): the estimate less the tare's share.
            let r = PerLeg::from_fn(|i, _| -(DC * (v[i] / 1e-3).tanh() + DB * v[i]) + taken);
            // Away from the reversals (at 14 s and 18 s), where the prior's bias is the error.
            let t = 0.4 + k as f64 * dt;
            if t > 15.0 && (t - 18.0).abs() > 1.0 {
                worst = worst.max((r + a.correction(&v)).amax());
            }
            a.update(&r, &v, true, dt);
        }
        worst
    };
    let (told, untold) = (worst(true), worst(false));
    assert!(told < 0.5 && untold > 0.8, "{told} {untold}");
}

#[test]
fn a_kalman_type_response_passes_a_constant_whole_and_a_start_from_is_kept() {
    // The kalman method's filter of the momentum: a constant error reaches its estimate whole
    // (unit gain at rest), so the filtered constant regressor tends to 1; and an adaptation
    // started from a calibration reads it back with no data.
    let model = common::reference();
    let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
    let response = Response::Momentum {
        momentum_gain: PerLeg::repeat(0.5),
        force_gain: PerLeg::repeat(100.0),
        dt_s: 1e-3,
    };
    for _ in 0..2_000 {
        a.follow(&PerLeg::repeat(0.1), Some(&response));
    }
    let psi = a.filtered_regressor(0);
    assert!(
        (psi[2] - 1.0).abs() < 1e-6 && (psi[1] - 0.1).abs() < 1e-6,
        "{psi}"
    );
    let learnt = [stewart_core::controller::adaptation::LegCorrection {
        coulomb_n: 3.0,
        viscous_n_s_m: 30.0,
        offset_n: -2.0,
        stribeck_n: 0.0,
    }; 6];
    a.start_from(&learnt, 10.0);
    assert_eq!(a.corrections(), learnt);
}

#[test]
fn regression_a_yield_the_reference_did_not_command_was_learnt_as_friction() {
    // scenarios/push.toml: the platform held at home, pushed along x; the legs moved only by the
    // admittance's yield, and the adaptation (with nothing in its window yet) fitted the push
    // as friction and offsets within a fraction of a second, until the estimate no longer
    // reached the freeze level: the platform yielded 0.035 m where the admittance says 0.10 m.
    // In a loop a leg is learnt only while the reference commands its motion too.
    let model = common::reference();
    let dt = 1e-3;
    let run = |commanded: Option<PerLeg>| {
        let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
        for k in 0..2000 {
            // A yield at 0.03 m/s, with a 20 N force read along every leg.
            let v = PerLeg::repeat(0.03 * (1.0 - (-(k as f64) * dt / 0.2).exp()));
            let raw = PerLeg::repeat(20.0);
            a.follow(
                &v,
                Some(&Response::FirstOrder {
                    gain: PerLeg::repeat(gain(0.03, dt)),
                    midpoint: false,
                }),
            );
            a.update_with_split(&raw, &v, true, dt, None, commanded.as_ref());
        }
        a.corrections()
    };
    // The reference still: nothing learnt.
    for c in run(Some(PerLeg::zeros())) {
        assert_eq!(
            (c.coulomb_n, c.viscous_n_s_m, c.offset_n),
            (0.0, 0.0, 0.0),
            "{c:?}"
        );
    }
    // The reference moving the legs as fast: learnt (the machine is free by the freeze's word),
    // as without a reference (offline).
    let moving = run(Some(PerLeg::repeat(0.03)));
    let offline = run(None);
    assert_eq!(moving, offline);
    let learnt =
        moving[0].coulomb_n.abs() + moving[0].viscous_n_s_m.abs() * 0.03 + moving[0].offset_n.abs();
    assert!(learnt > 5.0, "{:?}", moving[0]);
    // Below `min_speed` (5 mm/s) the reference does not count as moving the leg.
    for c in run(Some(PerLeg::repeat(0.004))) {
        assert_eq!(
            (c.coulomb_n, c.viscous_n_s_m, c.offset_n),
            (0.0, 0.0, 0.0),
            "{c:?}"
        );
    }
}

#[test]
fn regression_the_interval_regressor_took_the_viscous_term_at_the_ends_average_rate() {
    // The momentum-type observers take a period's viscous friction at the legs' travel over it
    // (`momentum::interval_friction`); the drives' rates at the two ends are no ramp between
    // them at 50 Hz (here the ends' rates 30 ms ahead of the travel's). The adaptation's
    // interval regressor must take the same mean rate: at the true correction, its filtered
    // correction then cancels the estimate's viscous error; at the ends' average it leaves
    // the difference times the viscous error (here 109 N s/m times up to 2.2 mm/s, 0.24 N).
    let model = common::reference();
    let dt = 0.02;
    let g = gain(0.13, dt);
    let response = Response::FirstOrder {
        gain: PerLeg::repeat(g),
        midpoint: true,
    };
    let truth = LegCorrection {
        coulomb_n: 0.0,
        viscous_n_s_m: DB,
        offset_n: DO,
        stribeck_n: 0.0,
    };
    let worst = |travel_given: bool| {
        let mut a = Adaptation::new(AdaptationParams::default(), &model).unwrap();
        a.start_from(&[truth; 6], 10.0);
        let mut raw = PerLeg::zeros();
        let mut worst = 0.0f64;
        for k in 0..1_000 {
            let t = 0.4 + k as f64 * dt;
            let travel = rates(t);
            let ends = rates(t + 0.03);
            raw += (PerLeg::from_fn(|i, _| -DB * travel[i] - DO) - raw) * g;
            if travel_given {
                let direction = travel.map(|v| (v / 1e-3).tanh());
                a.follow_interval(&ends, Some((&travel, &direction)), Some(&response));
            } else {
                a.follow(&ends, Some(&response));
            }
            if t > 2.0 {
                worst = worst.max((raw + a.filtered_correction()).amax());
            }
        }
        worst
    };
    let (with, without) = (worst(true), worst(false));
    assert!(with < 1e-3, "{with}");
    assert!(without > 0.15, "{without}");
}
