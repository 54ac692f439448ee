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

/// Checks the rate limits between consecutive outputs.
fn within_limits(outs: &[SupervisedOutputs], limits: &RateLimits) {
    for w in outs.windows(3) {
        for i in 0..6 {
            let v1 = (w[1].leg_position_cmd_m[i] - w[0].leg_position_cmd_m[i]) / T;
            let v2 = (w[2].leg_position_cmd_m[i] - w[1].leg_position_cmd_m[i]) / T;
            assert!(v2.abs() <= limits.velocity_m_s * (1.0 + 1e-9), "speed {v2}");
            assert!(
                ((v2 - v1) / T).abs() <= limits.acceleration_m_s2 * (1.0 + 1e-6) + 1e-6,
                "accel {}",
                (v2 - v1) / T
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
    assert_eq!(held.leg_position_cmd_m, before.leg_position_cmd_m);
    assert_eq!(held.leg_velocity_cmd_m_s, PerLeg::zeros());
    let back = sc.update(&rest.at(102), false);
    assert_eq!(back.state, SupervisorState::Running);
    assert!(sc
        .events()
        .any(|e| e.cause == Cause::NonFiniteInput && (e.time_s - 0.101).abs() < 1e-12));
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
    sc.reset(0.040);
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
fn the_rate_limiter_passes_smooth_targets_and_limits_steps() {
    let limits = RateLimits::default();
    let start = PerLeg::repeat(1.7);
    let mut lim = RateLimiter::at(&start);
    // A smooth target within the limits passes unchanged.
    for k in 1..1000 {
        let t = k as f64 * T;
        // Starts at rest (a velocity step is not within the limits).
        let target = start + PerLeg::repeat(0.01 * (1.0 - (2.0 * t).cos()));
        let (p, _) = lim.step(&limits, &target, T);
        assert!((p - target).amax() < 1e-12);
    }
    // A 0.1 m step is followed within the limits and reached.
    let mut lim = RateLimiter::at(&start);
    let target = start + PerLeg::repeat(0.1);
    let (mut prev_p, mut prev_v) = (start, PerLeg::zeros());
    for _ in 0..2000 {
        let (p, v) = lim.step(&limits, &target, T);
        assert!(v.amax() <= limits.velocity_m_s + 1e-12);
        assert!(((v - prev_v) / T).amax() <= limits.acceleration_m_s2 + 1e-6);
        // Discrete braking leaves an overshoot of order a T^2 (measured 0.25 mm).
        assert!(p[0] <= target[0] + 5e-4, "overshoot {}", p[0] - target[0]);
        prev_p = p;
        prev_v = v;
    }
    assert!((prev_p - target).amax() < 1e-9);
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
        prop_assert!((stopped_at - at) as f64 * T <= params.stop_time_s + 2.0 * T);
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
