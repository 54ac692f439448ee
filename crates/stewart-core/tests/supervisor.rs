//! Fault injection at the supervised controller, sample by sample, in simulated time: each
//! fault gives its defined reaction, commands never exceed the rate limits, stops complete in
//! time, and every transition is recorded.

mod common;

use proptest::prelude::*;
use stewart_core::controller::rate_limit::{RateLimiter, RateLimits};
use stewart_core::controller::supervisor::{
    Cause, SupervisedController, SupervisedOutputs, SupervisorParams, SupervisorState,
};
use stewart_core::controller::{Controller, ControllerInputs, ControllerParams};
use stewart_core::dynamics::inverse_dynamics;
use stewart_core::kinematics::update_position;
use stewart_core::{Model, PerLeg, Pose, Twist, TwistRate, Wrench};

const T: f64 = 0.001;

/// A machine at rest at home: encoders and the currents that hold it (no external load).
struct Rest {
    inputs: ControllerInputs,
}

impl Rest {
    fn new(model: &Model) -> Self {
        let mut data = model.data();
        let home = model.home;
        let f = inverse_dynamics(
            model,
            &mut data,
            &home,
            &Twist::zeros(),
            &TwistRate::zeros(),
            &Wrench::zeros(),
        )
        .unwrap();
        update_position(model, &mut data, &home);
        let currents = PerLeg::from_fn(|i, _| model.leg_motor_current(i, f[i], 0.0, 0.0));
        Self {
            inputs: ControllerInputs {
                time_s: 0.0,
                leg_lengths_m: data.leg_lengths_m,
                motor_currents_a: currents,
                leg_rates_m_s: PerLeg::zeros(),
                pose_ref: home,
                twist_ref: Twist::zeros(),
                twist_rate_ref: TwistRate::zeros(),
            },
        }
    }

    fn at(&self, k: usize) -> ControllerInputs {
        ControllerInputs {
            time_s: k as f64 * T,
            ..self.inputs
        }
    }
}

fn supervised(model: &Model) -> SupervisedController {
    let ctl = Controller::new(model.clone(), ControllerParams::paper(T)).unwrap();
    SupervisedController::new(ctl, SupervisorParams::default()).unwrap()
}

/// Checks the velocity, acceleration and jerk limits on the differences of consecutive
/// commands.
fn within_limits(outs: &[SupervisedOutputs], limits: &RateLimits) {
    let commands: Vec<PerLeg> = outs.iter().map(|o| o.leg_position_cmd_m).collect();
    commands_within_limits(&commands, limits);
}

#[allow(clippy::needless_range_loop)] // i indexes the legs of every window row
fn commands_within_limits(commands: &[PerLeg], limits: &RateLimits) {
    for w in commands.windows(4) {
        for i in 0..6 {
            let v: Vec<f64> = (0..3).map(|k| (w[k + 1][i] - w[k][i]) / T).collect();
            let (a1, a2) = ((v[1] - v[0]) / T, (v[2] - v[1]) / T);
            assert!(
                v[2].abs() <= limits.velocity_m_s * (1.0 + 1e-9),
                "speed {}",
                v[2]
            );
            assert!(
                a2.abs() <= limits.acceleration_m_s2 * (1.0 + 1e-6) + 1e-6,
                "accel {a2}"
            );
            // Rounding of positions near 1.7 m: 1e-16 m / T^3 is 1e-7 m/s^3 a sample.
            assert!(
                ((a2 - a1) / T).abs() <= limits.jerk_m_s3 * (1.0 + 1e-6) + 1e-3,
                "jerk {}",
                (a2 - a1) / T
            );
        }
    }
}

#[test]
fn starts_from_the_measured_legs_without_a_jump_and_runs() {
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    assert_eq!(sc.state(), SupervisorState::Ready);
    let first = sc.update(&rest.at(0), false);
    assert_eq!(first.state, SupervisorState::Running);
    assert!((first.leg_position_cmd_m - rest.inputs.leg_lengths_m).amax() < 1e-12);
    let mut last = first;
    for k in 1..500 {
        last = sc.update(&rest.at(k), false);
    }
    assert_eq!(last.state, SupervisorState::Running);
    assert!((last.leg_position_cmd_m - rest.inputs.leg_lengths_m).amax() < 1e-3);
}

#[test]
fn a_nan_current_holds_the_last_command_then_recovers() {
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..100 {
        sc.update(&rest.at(k), false);
    }
    let before = sc.update(&rest.at(100), false);
    let mut bad = rest.at(101);
    bad.motor_currents_a[2] = f64::NAN;
    let held = sc.update(&bad, false);
    assert_eq!(held.state, SupervisorState::Holding);
    // At rest, coasting on the last motion is standing still.
    assert!((held.leg_position_cmd_m - before.leg_position_cmd_m).amax() < 1e-9);
    assert!(held.leg_velocity_cmd_m_s.amax() < 1e-6);
    let back = sc.update(&rest.at(102), false);
    assert_eq!(back.state, SupervisorState::Running);
    assert!(sc
        .events()
        .any(|e| e.cause == Cause::NonFiniteInput && (e.time_s - 0.101).abs() < 1e-12));
}

#[test]
fn regression_a_nan_current_from_the_first_sample_kept_the_machine_ready_silently() {
    // A drive reporting NaN current from the start: the machine is not enabled (nothing to
    // start the estimate from), and now says why, once; a finite sample then enables it.
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..5 {
        let mut bad = rest.at(k);
        bad.motor_currents_a[0] = f64::NAN;
        let out = sc.update(&bad, false);
        assert!(!out.commanding && out.state == SupervisorState::Ready);
    }
    let causes: Vec<Cause> = sc.events().map(|e| e.cause).collect();
    assert_eq!(causes, vec![Cause::NonFiniteInput]);
    assert_eq!(
        sc.update(&rest.at(5), false).state,
        SupervisorState::Running
    );
}

#[test]
fn regression_a_drive_at_its_current_limit_was_not_seen_by_the_supervisor() {
    // A saturated drive's current is its limit, not the force the motion needed: recorded
    // with the legs, and a saturation that lasts stops the platform. Before, nothing reacted:
    // at 50 Hz the estimate read the saturation as a moment and the platform stopped on the
    // moment limit instead. The sample itself still runs (a hold coasted the command and
    // resumed it with a step that kicked the drives to their limit again).
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..50 {
        sc.update(&rest.at(k), false);
    }
    sc.report_current_limit(0b0000_0100);
    let limited = sc.update(&rest.at(50), false);
    assert_eq!(limited.state, SupervisorState::Running);
    assert!(limited.controller.is_some());
    let event = sc.events().last().copied().unwrap();
    assert_eq!(
        (event.cause, event.detail),
        (Cause::CurrentLimit, 0b100),
        "{event:?}"
    );
    // For one sample only: the next is clean, and the count starts again.
    assert_eq!(
        sc.update(&rest.at(51), false).state,
        SupervisorState::Running
    );
    let mut states = vec![];
    for k in 52..58 {
        sc.report_current_limit(0b1000_0001);
        states.push(sc.update(&rest.at(k), false).state);
    }
    assert_eq!(states[..4], [SupervisorState::Running; 4]);
    assert!(matches!(
        states[4],
        SupervisorState::Stopping | SupervisorState::Stopped
    ));
    assert!(sc.events().any(|e| e.cause == Cause::PersistentFault));
    // One event for the run of them, not one a sample (one clean sample between does not end
    // the run: the count leaks a quarter a sample, `LIMIT_LEAK`).
    let limits = sc
        .events()
        .filter(|e| e.cause == Cause::CurrentLimit)
        .count();
    assert_eq!(limits, 1);
}

/// The sample (1-based) at which a drive at its current limit in the pattern `limited`
/// (repeated) stops the platform, if within 400 samples.
fn stop_sample(limited: &[bool]) -> Option<usize> {
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..50 {
        sc.update(&rest.at(k), false);
    }
    for n in 0..400 {
        if limited[n % limited.len()] {
            sc.report_current_limit(0b10);
        }
        let state = sc.update(&rest.at(50 + n), false).state;
        if state != SupervisorState::Running {
            return Some(n + 1);
        }
    }
    None
}

#[test]
fn regression_a_drive_chattering_at_its_current_limit_ran_for_good() {
    // Fifth hostile review: limited on every other sample, or on four of five, for 2 s, the
    // state stayed Running ("in a row" was never five) and each run of them filled the event
    // log. The count now leaks a quarter a clean sample: a drive at its limit in more than a
    // fifth of the samples stops the platform; five in a row as before.
    let (l, c) = (true, false);
    assert_eq!(stop_sample(&[l]), Some(5));
    assert_eq!(stop_sample(&[l, l, l, l, c]), Some(7));
    assert_eq!(stop_sample(&[l, c]), Some(13));
    assert_eq!(stop_sample(&[l, c, c, c]), Some(65));
    assert_eq!(stop_sample(&[l, c, c, c, c]), None);
    assert_eq!(stop_sample(&[c]), None);
}

#[test]
fn a_current_stuck_at_nan_stops_after_five_samples() {
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..50 {
        sc.update(&rest.at(k), false);
    }
    let mut states = vec![];
    for k in 50..60 {
        let mut bad = rest.at(k);
        bad.leg_lengths_m[0] = f64::INFINITY;
        states.push(sc.update(&bad, false).state);
    }
    assert_eq!(states[..4], [SupervisorState::Holding; 4]);
    assert!(matches!(
        states[4],
        SupervisorState::Stopping | SupervisorState::Stopped
    ));
    assert!(sc.events().any(|e| e.cause == Cause::PersistentFault));
}

#[test]
fn a_measurement_that_stops_arriving_gives_a_controlled_stop() {
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..50 {
        sc.update(&rest.at(k), false);
    }
    // Next sample arrives 10 periods late.
    let out = sc.update(&rest.at(60), false);
    assert!(
        matches!(
            out.state,
            SupervisorState::Stopping | SupervisorState::Stopped
        ),
        "{:?}",
        out.state
    );
    assert!(sc.events().any(|e| e.cause == Cause::StaleMeasurement));
}

#[test]
fn a_drive_fault_faults_at_once_and_needs_an_explicit_reset() {
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..20 {
        sc.update(&rest.at(k), false);
    }
    let out = sc.update(&rest.at(20), true);
    assert_eq!(out.state, SupervisorState::Fault);
    assert_eq!(out.leg_velocity_cmd_m_s, PerLeg::zeros());
    // No automatic re-enable, even with clean samples.
    for k in 21..40 {
        assert_eq!(sc.update(&rest.at(k), false).state, SupervisorState::Fault);
    }
    sc.reset(0.040).unwrap();
    let out = sc.update(&rest.at(41), false);
    assert_eq!(out.state, SupervisorState::Running);
    assert!((out.leg_position_cmd_m - rest.inputs.leg_lengths_m).amax() < 1e-12);
}

#[test]
fn a_contact_force_above_the_limit_stops_the_platform() {
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..50 {
        sc.update(&rest.at(k), false);
    }
    // A push ten times the normal range: +1 A on every leg is ~500 N per leg.
    let mut state = SupervisorState::Running;
    for k in 50..300 {
        let mut push = rest.at(k);
        push.motor_currents_a += PerLeg::repeat(1.0);
        state = sc.update(&push, false).state;
    }
    assert!(matches!(state, SupervisorState::Stopped), "{state:?}");
    assert!(sc.events().any(|e| e.cause == Cause::ContactForceLimit));
}

#[test]
fn invalid_gains_while_running_are_refused_and_the_old_ones_kept() {
    let model = common::reference();
    let mut sc = supervised(&model);
    let mut bad = ControllerParams::paper(T);
    bad.impedance.mass[0] = -1.0;
    assert!(sc.set_controller_params(bad).is_err());
    assert_eq!(sc.controller().params().impedance.mass[0], 20.0);
    let bad = SupervisorParams {
        stop_time_s: 0.0,
        ..SupervisorParams::default()
    };
    assert!(SupervisedController::new(
        Controller::new(model.clone(), ControllerParams::paper(T)).unwrap(),
        bad
    )
    .is_err());
}

#[test]
fn without_a_jerk_stage_the_rate_limiter_passes_smooth_targets_and_limits_steps() {
    let limits = RateLimits {
        jerk_m_s3: f64::INFINITY,
        ..RateLimits::default()
    };
    let start = PerLeg::repeat(1.7);
    let mut lim = RateLimiter::new(limits, T).unwrap();
    assert_eq!(lim.taps(), 1);
    lim.reset_at(&start);
    // A smooth target within the limits passes unchanged.
    for k in 1..1000 {
        let t = k as f64 * T;
        // Starts at rest (a velocity step is not within the limits).
        let target = start + PerLeg::repeat(0.01 * (1.0 - (2.0 * t).cos()));
        let (p, _) = lim.step(&target);
        assert!((p - target).amax() < 1e-12);
    }
    // A 0.1 m step is followed within the limits and reached.
    lim.reset_at(&start);
    let target = start + PerLeg::repeat(0.1);
    let (mut prev_p, mut prev_v) = (start, PerLeg::zeros());
    for _ in 0..2000 {
        let (p, v) = lim.step(&target);
        assert!(v.amax() <= limits.velocity_m_s + 1e-12);
        assert!(((v - prev_v) / T).amax() <= limits.acceleration_m_s2 + 1e-6);
        // Discrete braking leaves an overshoot of order a T^2 (measured 0.25 mm).
        assert!(p[0] <= target[0] + 5e-4, "overshoot {}", p[0] - target[0]);
        prev_p = p;
        prev_v = v;
    }
    assert!((prev_p - target).amax() < 1e-9);
}

#[test]
fn the_jerk_stage_delays_smooth_targets_by_half_its_length() {
    let limits = RateLimits {
        jerk_m_s3: 4000.0,
        ..RateLimits::default()
    };
    let mut lim = RateLimiter::new(limits, T).unwrap();
    assert_eq!(lim.taps(), 10);
    let delay = limits.delay_s(T);
    assert!((delay - 4.5 * T).abs() < 1e-15);
    let start = PerLeg::repeat(1.7);
    lim.reset_at(&start);
    let target = |t: f64| start + PerLeg::repeat(0.01 * (1.0 - (2.0 * t.max(0.0)).cos()));
    for k in 1..1000 {
        let t = k as f64 * T;
        let (p, _) = lim.step(&target(t));
        // The moving average of a smooth signal is the signal half its length back, to
        // second order: (N^2 - 1) T^2 / 24 times the second derivative, 2e-7 m here.
        assert!((p - target(t - delay)).amax() < 3e-7, "at {t}");
    }
}

#[test]
fn a_jerk_limit_the_period_cannot_hold_is_refused() {
    let limits = RateLimits {
        jerk_m_s3: 100.0,
        ..RateLimits::default()
    };
    // 2 A / (J T) = 400 samples: more than the stage holds.
    let err = RateLimiter::new(limits, T).unwrap_err();
    assert!(format!("{err}").contains("supervisor.jerk_limit"), "{err}");
    let err = SupervisorParams {
        rate: limits,
        ..SupervisorParams::default()
    }
    .validate(T)
    .unwrap_err();
    assert!(format!("{err}").contains("jerk"), "{err}");
    // A stop time shorter than the limits allow is refused too.
    let err = SupervisorParams {
        stop_time_s: 0.01,
        ..SupervisorParams::default()
    }
    .validate(T)
    .unwrap_err();
    assert!(format!("{err}").contains("supervisor.stop_time"), "{err}");
}

/// A target that jumps, ramps, and jitters: what a noisy wrench estimate could ask for.
fn wild_target(seed: u64, k: usize) -> f64 {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(k as u64 / 37);
    x ^= x >> 29;
    x = x.wrapping_mul(0xbf58476d1ce4e5b9);
    x ^= x >> 32;
    let jump = (x % 1000) as f64 * 1e-4; // 0 to 0.1 m, a new level every 37 samples
    let jitter = ((k as u64).wrapping_mul(2654435761) % 997) as f64 * 2e-6;
    1.7 + jump + jitter
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn commands_stay_within_velocity_acceleration_and_jerk_limits_and_settle(
        seed in 0u64..1_000_000,
        jerk in 500.0..1e6f64,
        hold in 0usize..4000,
    ) {
        let limits = RateLimits { jerk_m_s3: jerk, ..RateLimits::default() };
        let mut lim = RateLimiter::new(limits, T).unwrap();
        let start = PerLeg::repeat(1.7);
        lim.reset_at(&start);
        let mut commands = vec![start];
        for k in 0..hold {
            let target = PerLeg::from_fn(|i, _| wild_target(seed + i as u64, k));
            commands.push(lim.step(&target).0);
        }
        // Then a steady target: reached and held, without ringing.
        let goal = PerLeg::repeat(1.75);
        for _ in 0..1500 {
            commands.push(lim.step(&goal).0);
        }
        commands_within_limits(&commands, &limits);
        let tail = &commands[commands.len() - 200..];
        prop_assert!(tail.iter().all(|c| (c - goal).amax() < 1e-9));
        prop_assert!(lim.at_rest());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn a_stop_request_at_any_moment_stops_within_the_stop_time(at in 5usize..400, amplitude in 0.0..0.15f64) {
        let model = common::reference();
        let rest = Rest::new(&model);
        let mut sc = supervised(&model);
        let params = SupervisorParams::default();
        let mut outs = vec![];
        let mut stopped_at = None;
        for k in 0..800 {
            let t = k as f64 * T;
            // A moving reference: the platform commands follow it until the stop.
            let mut inputs = rest.at(k);
            inputs.pose_ref = Pose::from_euler_zxz([amplitude * (3.0 * t).sin(), 0.0, 1.6], [0.0; 3]);
            inputs.twist_ref = Twist::new(3.0 * amplitude * (3.0 * t).cos(), 0.0, 0.0, 0.0, 0.0, 0.0);
            if k == at {
                sc.request_stop(t);
            }
            let out = sc.update(&inputs, false);
            if out.state == SupervisorState::Stopped && stopped_at.is_none() {
                stopped_at = Some(k);
            }
            outs.push(out);
        }
        within_limits(&outs, &params.rate);
        let stopped_at = stopped_at.expect("the stop completes");
        prop_assert!((stopped_at - at) as f64 * T <= params.stop_time_s + 3.0 * T);
        // At rest afterwards: the commands no longer move.
        let last = outs.last().unwrap();
        prop_assert!(last.leg_velocity_cmd_m_s.amax() == 0.0);
        prop_assert!(sc.events().any(|e| e.cause == Cause::StopRequest));
        prop_assert!(sc.events().any(|e| e.cause == Cause::StopComplete));
    }
}

#[test]
fn overruns_are_recorded_and_five_in_a_row_stop_the_platform() {
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut sc = supervised(&model);
    for k in 0..20 {
        sc.update(&rest.at(k), false);
    }
    // One overrun: recorded, the platform runs on.
    sc.report_overrun(0.020);
    assert_eq!(
        sc.update(&rest.at(21), false).state,
        SupervisorState::Running
    );
    assert!(sc.events().any(|e| e.cause == Cause::Overrun));
    for k in 22..30 {
        sc.update(&rest.at(k), false);
    }
    // Five in a row: a controlled stop.
    for k in 30..35 {
        sc.report_overrun(k as f64 * T);
        sc.update(&rest.at(k), false);
    }
    assert!(matches!(
        sc.state(),
        SupervisorState::Stopping | SupervisorState::Stopped
    ));
    assert!(sc.events().any(|e| e.cause == Cause::PersistentFault));
}

#[test]
fn changing_the_impedance_while_yielding_causes_no_jump() {
    // A steady push (+0.5 A on every leg reads as a push) yields the platform; halving the
    // stiffness mid-way changes where it goes, not where it is.
    let model = common::reference();
    let rest = Rest::new(&model);
    let mut ctl = Controller::new(model.clone(), ControllerParams::paper(T)).unwrap();
    let mut push = rest.at(0);
    push.motor_currents_a += PerLeg::repeat(0.2);
    let mut last = ctl.update(&push).unwrap().leg_position_cmd_m;
    let mut biggest_step: f64 = 0.0;
    for k in 1..600 {
        if k == 300 {
            let mut p = ControllerParams::paper(T);
            p.impedance.stiffness = [250.0; 6];
            ctl.set_params(p).unwrap();
        }
        let out = ctl
            .update(&ControllerInputs {
                time_s: k as f64 * T,
                ..push
            })
            .unwrap();
        let step = (out.leg_position_cmd_m - last).amax();
        if k == 300 {
            // The change itself: no larger than the steps just before it.
            assert!(
                step <= 1.5 * biggest_step + 1e-9,
                "jump {step} vs {biggest_step}"
            );
        } else if k > 250 && k < 300 {
            biggest_step = biggest_step.max(step);
        }
        last = out.leg_position_cmd_m;
    }
}

/// A machine moving at constant leg speed along z (no load): encoders, rates and currents.
fn moving(model: &Model, k: usize) -> ControllerInputs {
    let t = k as f64 * T;
    let twist = Twist::new(0.0, 0.0, 0.1, 0.0, 0.0, 0.0);
    let pose = Pose::from_euler_zxz([0.0, 0.0, 1.55 + 0.1 * t], [0.0; 3]);
    let mut data = model.data();
    let f = inverse_dynamics(
        model,
        &mut data,
        &pose,
        &twist,
        &TwistRate::zeros(),
        &Wrench::zeros(),
    )
    .unwrap();
    stewart_core::kinematics::update_velocity(model, &mut data, &pose, &twist);
    let rates = data.leg_rates_m_s;
    ControllerInputs {
        time_s: t,
        leg_lengths_m: data.leg_lengths_m,
        motor_currents_a: PerLeg::from_fn(|i, _| model.leg_motor_current(i, f[i], rates[i], 0.0)),
        leg_rates_m_s: rates,
        pose_ref: pose,
        twist_ref: twist,
        twist_rate_ref: TwistRate::zeros(),
    }
}

#[test]
fn an_encoder_glitch_while_moving_is_held_back_and_the_command_coasts_through_it() {
    let model = common::reference();
    let mut sc = supervised(&model);
    let mut outs = vec![];
    for k in 0..400 {
        let mut inputs = moving(&model, k);
        if k == 200 {
            inputs.leg_lengths_m[3] += 1e-4; // 0.1 mm for one sample: 100 m/s^2 at 1 kHz
        }
        outs.push(sc.update(&inputs, false));
    }
    assert_eq!(outs[200].state, SupervisorState::Holding);
    assert!(outs[201..]
        .iter()
        .all(|o| o.state == SupervisorState::Running));
    assert!(sc
        .events()
        .any(|e| e.cause == Cause::ImplausibleMeasurement));
    // The commands went on moving through the held sample, within the limits.
    let step = |k: usize| (outs[k].leg_position_cmd_m - outs[k - 1].leg_position_cmd_m).amax();
    assert!(step(200) > 0.5 * step(199));
    within_limits(&outs[150..], &SupervisorParams::default().rate);
}

#[test]
fn a_lasting_encoder_jump_is_a_persistent_fault_and_stops() {
    let model = common::reference();
    let mut sc = supervised(&model);
    let mut states = vec![];
    for k in 0..300 {
        let mut inputs = moving(&model, k);
        if k >= 200 {
            inputs.leg_lengths_m[0] += 2e-3; // a 2 mm step that stays (a slipped encoder)
        }
        states.push(sc.update(&inputs, false).state);
    }
    assert_eq!(states[200..204], [SupervisorState::Holding; 4]);
    assert!(matches!(
        states[204],
        SupervisorState::Stopping | SupervisorState::Stopped
    ));
    assert!(sc.events().any(|e| e.cause == Cause::PersistentFault));
}

/// What a sample's measurements may be made of in [`garbage_never_reaches_the_drives`].
#[derive(Debug, Clone, Copy)]
enum Corruption {
    None,
    NanCurrent(usize),
    InfiniteLength(usize),
    HugeCurrent(usize, f64),
    LengthJump(usize, f64),
    NegativeLength(usize),
    TimeBackwards,
    Skipped,
}

fn corruption() -> impl Strategy<Value = Corruption> {
    prop_oneof![
        8 => Just(Corruption::None),
        1 => (0usize..6).prop_map(Corruption::NanCurrent),
        1 => (0usize..6).prop_map(Corruption::InfiniteLength),
        1 => ((0usize..6), -1e6..1e6f64).prop_map(|(i, v)| Corruption::HugeCurrent(i, v)),
        1 => ((0usize..6), -0.5..0.5f64).prop_map(|(i, v)| Corruption::LengthJump(i, v)),
        1 => (0usize..6).prop_map(Corruption::NegativeLength),
        1 => Just(Corruption::TimeBackwards),
        1 => Just(Corruption::Skipped),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Whatever the measurements are made of, the commands stay finite, inside the stroke less
    /// the margin, and within the velocity and acceleration limits; the supervisor ends in a
    /// defined state and every sample gives an output.
    #[test]
    fn garbage_never_reaches_the_drives(
        plan in proptest::collection::vec(corruption(), 600),
        jerk in prop_oneof![Just(f64::INFINITY), 2000.0..1e5f64],
    ) {
        let model = common::reference();
        let params = SupervisorParams {
            rate: RateLimits { jerk_m_s3: jerk, ..RateLimits::default() },
            ..SupervisorParams::default()
        };
        let mut sc = SupervisedController::new(
            Controller::new(model.clone(), ControllerParams::paper(T)).unwrap(),
            params,
        )
        .unwrap();
        let lo = model.min_length_m + 0.01 - 1e-12;
        let hi = model.max_length_m - 0.01 + 1e-12;
        let mut outs = vec![];
        let mut runs: Vec<Vec<SupervisedOutputs>> = vec![];
        let mut after_backwards = false;
        for (k, c) in plan.iter().enumerate() {
            let mut inputs = moving(&model, k);
            if after_backwards {
                // After a clock that went backwards the next accepted time is far from the
                // last: the drives have been on their own and the command may start again from
                // the measured legs (these measurements do not follow the commands; a
                // machine's would). A new run for the checks.
                runs.push(core::mem::take(&mut outs));
                after_backwards = false;
            }
            match *c {
                Corruption::None => {}
                Corruption::NanCurrent(i) => inputs.motor_currents_a[i] = f64::NAN,
                Corruption::InfiniteLength(i) => inputs.leg_lengths_m[i] = f64::INFINITY,
                Corruption::HugeCurrent(i, v) => inputs.motor_currents_a[i] = v,
                Corruption::LengthJump(i, v) => inputs.leg_lengths_m[i] += v,
                Corruption::NegativeLength(i) => inputs.leg_lengths_m[i] = -1.0,
                Corruption::TimeBackwards => {
                    inputs.time_s -= 0.5;
                    after_backwards = true;
                }
                Corruption::Skipped => {
                    // A cycle that sent nothing: the differences are checked within runs of
                    // consecutive cycles (across a gap the drives extrapolated on their own).
                    runs.push(core::mem::take(&mut outs));
                    continue;
                }
            }
            let out = sc.update(&inputs, false);
            if !out.commanding {
                // Only before the first valid measurement, and then nothing to send.
                prop_assert!(
                    outs.is_empty()
                        && runs.iter().all(|r| r.is_empty())
                        && out.state == SupervisorState::Ready
                );
                prop_assert!(out.leg_position_cmd_m.iter().all(|l| l.is_nan()));
                continue;
            }
            prop_assert!(out.leg_position_cmd_m.iter().all(|l| l.is_finite() && *l >= lo && *l <= hi),
                "sample {k}: {:?}", out.leg_position_cmd_m);
            prop_assert!(out.leg_velocity_cmd_m_s.iter().all(|v| v.is_finite()));
            outs.push(out);
        }
        // Rate limits between consecutive outputs (the jerk stage's bound is checked where it
        // is set; here velocity and acceleration).
        let loose = RateLimits { jerk_m_s3: f64::INFINITY, ..params.rate };
        runs.push(outs);
        for run in &runs {
            let commands: Vec<PerLeg> = run.iter().map(|o| o.leg_position_cmd_m).collect();
            commands_within_limits(&commands, &loose);
        }
        prop_assert!(matches!(
            sc.state(),
            SupervisorState::Running | SupervisorState::Holding | SupervisorState::Stopping | SupervisorState::Stopped
        ));
    }
}

#[test]
fn regression_enabling_a_moving_machine_with_the_jerk_stage_keeps_its_history_in_ring_order() {
    // The history was laid newest-first from index 0 while the ring writes the next sample at
    // head + 1, which must hold the oldest: the first commands after enabling a moving machine
    // jumped by twice the acceleration limit (found by `garbage_never_reaches_the_drives`).
    let model = common::reference();
    let params = SupervisorParams {
        rate: RateLimits {
            jerk_m_s3: 15_000.0, // a 3-sample average at 1 kHz
            ..RateLimits::default()
        },
        ..SupervisorParams::default()
    };
    let mut sc = SupervisedController::new(
        Controller::new(model.clone(), ControllerParams::paper(T)).unwrap(),
        params,
    )
    .unwrap();
    let outs: Vec<SupervisedOutputs> = (0..50)
        .map(|k| sc.update(&moving(&model, k), false))
        .collect();
    let first = moving(&model, 0).leg_lengths_m;
    assert!((outs[0].leg_position_cmd_m - first).amax() < 1e-5);
    within_limits(&outs, &params.rate);
}

#[test]
fn with_the_feedforward_the_jerk_stage_lands_on_smooth_targets_without_delay() {
    let limits = RateLimits {
        jerk_m_s3: 4000.0,
        ..RateLimits::default()
    };
    let mut lim = RateLimiter::new(limits, T).unwrap();
    let start = PerLeg::repeat(1.7);
    lim.reset_at(&start);
    let w = 2.0;
    let target = |t: f64| start + PerLeg::repeat(0.01 * (1.0 - (w * t).cos()));
    let mut worst: f64 = 0.0;
    for k in 1..2000 {
        let t = k as f64 * T;
        let v = PerLeg::repeat(0.01 * w * (w * t).sin());
        let a = PerLeg::repeat(0.01 * w * w * (w * t).cos());
        let (p, _) = lim.step_ahead(&target(t), &v, &a);
        if k > 50 {
            worst = worst.max((p - target(t)).amax());
        }
    }
    // Residual of the average's curvature term, a (N^2 - 1) T^2 / 24 with a <= 0.04 m/s^2:
    // 1.7e-7 m; without the feedforward the lag is v D, up to 9e-5 m.
    assert!(worst < 3e-7, "worst {worst}");
}
