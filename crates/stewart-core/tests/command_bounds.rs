//! The command guarantee, for every input: whatever the reference, the initial motion, the
//! feedforward, the currents or a stop, every command the supervised controller sends is finite,
//! inside the stroke less the margin, within the velocity and acceleration limits, and moves
//! between samples no faster than those limits allow (docs/safety.md, "Guarantees").

mod common;

use proptest::prelude::*;
use stewart_core::controller::rate_limit::{braking_speed, RateLimits};
use stewart_core::controller::supervisor::{
    Cause, SupervisedController, SupervisedOutputs, SupervisorParams, SupervisorState,
};
use stewart_core::controller::{Controller, ControllerInputs, ControllerParams};
use stewart_core::dynamics::inverse_dynamics;
use stewart_core::forward_kinematics::{forward_kinematics, FkSettings};
use stewart_core::sim::{log_columns, Scenario, Simulation};
use stewart_core::{Model, PerLeg, Pose, Twist, TwistRate, Wrench};

/// One segment of a hostile reference: a pose (possibly far outside the workspace), held for a
/// number of samples, with a feedforward that may have nothing to do with it.
#[derive(Debug, Clone)]
struct Segment {
    position: [f64; 3],
    euler: [f64; 3],
    twist: [f64; 6],
    twist_rate: [f64; 6],
    samples: usize,
    current_push_a: [f64; 6],
    stop: bool,
}

fn segment() -> impl Strategy<Value = Segment> {
    let near = (-0.3..0.3f64, -0.3..0.3f64, 1.3..1.9f64);
    let far = (-3.0..3.0f64, -3.0..3.0f64, -1.0..6.0f64);
    let position = prop_oneof![3 => near, 1 => far].prop_map(|(x, y, z)| [x, y, z]);
    let euler = prop_oneof![
        3 => Just([0.0; 3]),
        1 => (-0.5..0.5f64, -0.5..0.5f64, -0.5..0.5f64).prop_map(|(a, b, c)| [a, b, c]),
        1 => (-3.0..3.0f64, -1.5..1.5f64, -3.0..3.0f64).prop_map(|(a, b, c)| [a, b, c]),
    ];
    let rate = |s: f64| {
        prop_oneof![
            2 => Just([0.0; 6]),
            1 => proptest::array::uniform6(-1.0..1.0f64),
            1 => proptest::array::uniform6(-s..s),
        ]
    };
    let push = prop_oneof![
        4 => Just([0.0; 6]),
        1 => proptest::array::uniform6(-3.0..3.0f64),
        1 => proptest::array::uniform6(-40.0..40.0f64),
    ];
    (
        position,
        euler,
        rate(1e6),
        rate(1e9),
        1usize..400,
        push,
        proptest::bool::weighted(0.1),
    )
        .prop_map(
            |(position, euler, twist, twist_rate, samples, current_push_a, stop)| Segment {
                position,
                euler,
                twist,
                twist_rate,
                samples,
                current_push_a,
                stop,
            },
        )
}

/// The machine as ideal drives make it: its legs are where they were commanded, moving at the
/// commanded rate; before it is enabled (or when it is not) it coasts and slows down.
struct IdealMachine {
    legs_m: PerLeg,
    rates_m_s: PerLeg,
}

/// Drive currents of the machine at rest at its legs' pose (FK), plus `push` (A): what the
/// estimator should read as no contact, or as a push.
fn currents(model: &Model, legs: &PerLeg, guess: &Pose, push: &[f64; 6]) -> (PerLeg, Pose) {
    let mut data = model.data();
    let settings = FkSettings {
        condition_limit: f64::INFINITY,
        ..FkSettings::default()
    };
    let Ok(fk) = forward_kinematics(model, &mut data, legs, guess, &settings) else {
        return (PerLeg::from_column_slice(push), *guess);
    };
    let zero = Twist::zeros();
    let f = inverse_dynamics(
        model,
        &mut data,
        &fk.pose,
        &zero,
        &TwistRate::zeros(),
        &Wrench::zeros(),
    )
    .unwrap_or_else(|_| PerLeg::zeros());
    let i = PerLeg::from_fn(|k, _| model.leg_motor_current(k, f[k], 0.0, 0.0) + push[k]);
    (i, fk.pose)
}

/// A machine at rest at home, as its sensors report it, with the reference there: t = 0.
fn at_home(model: &Model) -> ControllerInputs {
    let home = Pose::from_euler_zxz([0.0, 0.0, 1.6], [0.0; 3]);
    let mut data = model.data();
    stewart_core::kinematics::update_position(model, &mut data, &home);
    let (i, _) = currents(model, &data.leg_lengths_m, &home, &[0.0; 6]);
    ControllerInputs {
        time_s: 0.0,
        leg_lengths_m: data.leg_lengths_m,
        motor_currents_a: i,
        leg_rates_m_s: PerLeg::zeros(),
        pose_ref: home,
        twist_ref: Twist::zeros(),
        twist_rate_ref: TwistRate::zeros(),
    }
}

/// One sample of a run: its index, the supervised outputs and the legs' lengths (m) and rates
/// (m/s) the controller was given.
type Sample = (usize, SupervisedOutputs, (PerLeg, PerLeg));

/// Asserts the guarantee on one run of outputs (`t` the period, s).
fn check(outs: &[Sample], sc: &SupervisedController, t: f64) {
    let b = sc.command_bounds();
    let tol = 1e-9;
    let mut prev: Option<(usize, PerLeg, PerLeg)> = None;
    for (k, out, (legs_m, rates_m_s)) in outs {
        if !out.commanding {
            continue;
        }
        let (p, v, a) = (
            out.leg_position_cmd_m,
            out.leg_velocity_cmd_m_s,
            out.leg_acceleration_cmd_m_s2,
        );
        assert!(
            p.iter()
                .all(|&l| l >= b.min_length_m - 1e-12 && l <= b.max_length_m + 1e-12),
            "sample {k}: position {p:?} outside [{}, {}]",
            b.min_length_m,
            b.max_length_m
        );
        assert!(
            v.amax() <= b.velocity_m_s * (1.0 + 1e-12),
            "sample {k}: velocity {v:?}"
        );
        assert!(
            a.amax() <= b.acceleration_m_s2 * (1.0 + 1e-12),
            "sample {k}: acceleration {a:?}"
        );
        // The last stage is a backstop: the stages before it keep every command inside.
        assert!(
            !out.limited.guarded(),
            "sample {k}: the last stage had to act: {:?}",
            out.limited
        );
        // Differences of consecutive commands, while the machine stays enabled.
        let enabled = matches!(
            out.state,
            SupervisorState::Running | SupervisorState::Holding | SupervisorState::Stopping
        );
        match prev {
            Some((j, p1, p2)) if j + 1 == *k && enabled => {
                let dv = (p - p1) / t;
                assert!(
                    dv.amax() <= b.velocity_m_s * (1.0 + tol) + 1e-12 / t,
                    "sample {k}: speed {dv:?}"
                );
                let da = (p - 2.0 * p1 + p2) / (t * t);
                let amax = if out.limited.emergency_brake {
                    SupervisorParams::default().emergency_deceleration_m_s2
                } else {
                    b.acceleration_m_s2
                };
                assert!(
                    da.amax() <= amax * (1.0 + 1e-6) + 1e-12 / (t * t),
                    "sample {k}: acceleration {da:?} ({:?})",
                    out.state
                );
            }
            _ => {}
        }
        prev = match prev {
            Some((j, p1, _)) if j + 1 == *k && enabled => Some((*k, p, p1)),
            // Enabled here: the motion taken on is the legs' as measured, the last command
            // laid one period back along it (`RateLimiter::reset_moving`); the first command
            // may differ from the legs by what the limits allow in one period.
            _ if enabled => {
                let v0 = rates_m_s.map(|r| r.clamp(-b.velocity_m_s, b.velocity_m_s));
                let last = legs_m - v0 * t;
                let da = (p - 2.0 * last + (last - v0 * t)) / (t * t);
                assert!(
                    da.amax() <= b.acceleration_m_s2 * (1.0 + 1e-6) + 1e-12 / (t * t),
                    "sample {k}: acceleration at enable {da:?}"
                );
                Some((*k, p, last))
            }
            _ => None,
        };
    }
}

/// Runs a hostile reference through the supervised controller in a loop with ideal drives.
fn run(
    period_s: f64,
    jerk: f64,
    contact_limits: bool,
    start_pose: [f64; 3],
    start_rates: [f64; 6],
    plan: &[Segment],
) -> (Vec<Sample>, SupervisedController) {
    let model = common::reference();
    let params = SupervisorParams {
        rate: RateLimits {
            jerk_m_s3: jerk,
            ..RateLimits::default()
        },
        ..SupervisorParams::default()
    };
    // The ideal machine's currents know no inertia: without the contact limits its
    // accelerations are no contact, and the runs stay Running longer.
    let params = if contact_limits {
        params
    } else {
        SupervisorParams {
            contact_force_limit_n: 1e12,
            wrench_component_limits: [f64::INFINITY; 6],
            ..params
        }
    };
    let mut sc = SupervisedController::new(
        Controller::new(model.clone(), ControllerParams::paper(period_s)).unwrap(),
        params,
    )
    .unwrap();
    let pose0 = Pose::from_euler_zxz(start_pose, [0.0; 3]);
    let mut data = model.data();
    stewart_core::kinematics::update_position(&model, &mut data, &pose0);
    let mut machine = IdealMachine {
        legs_m: data.leg_lengths_m,
        rates_m_s: PerLeg::from_column_slice(&start_rates),
    };
    let mut guess = pose0;
    let mut outs = vec![];
    let mut k = 0usize;
    for seg in plan {
        if seg.stop {
            sc.request_stop(k as f64 * period_s);
        }
        for _ in 0..seg.samples {
            let (i, pose) = currents(&model, &machine.legs_m, &guess, &seg.current_push_a);
            guess = pose;
            let inputs = ControllerInputs {
                time_s: k as f64 * period_s,
                leg_lengths_m: machine.legs_m,
                motor_currents_a: i,
                leg_rates_m_s: machine.rates_m_s,
                pose_ref: Pose::from_euler_zxz(seg.position, seg.euler),
                twist_ref: Twist::from_column_slice(&seg.twist),
                twist_rate_ref: TwistRate::from_column_slice(&seg.twist_rate),
            };
            let out = sc.update(&inputs, false);
            let measured = (machine.legs_m, machine.rates_m_s);
            if out.commanding {
                machine.legs_m = out.leg_position_cmd_m;
                machine.rates_m_s = out.leg_velocity_cmd_m_s;
            } else {
                machine.legs_m += machine.rates_m_s * period_s;
                machine.rates_m_s *= 0.9;
            }
            if matches!(out.state, SupervisorState::Stopped | SupervisorState::Fault) {
                sc.reset(k as f64 * period_s).unwrap();
            }
            outs.push((k, out, measured));
            k += 1;
        }
    }
    (outs, sc)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Steps, jumps and far targets, random feedforward up to 1e6 m/s and 1e9 m/s^2, random
    /// initial motion (up to twice the velocity limit), pushes and stops, at 50 Hz, 1 kHz and
    /// 8 kHz, with and without the jerk stage: the bounds hold on every sample.
    #[test]
    fn commands_stay_in_bounds_for_any_reference_motion_and_feedforward(
        period in prop_oneof![Just(0.02), Just(0.001), Just(0.000125)],
        jerk in prop_oneof![3 => Just(f64::INFINITY), 1 => Just(4000.0)],
        contact_limits in proptest::bool::ANY,
        start in (-0.1..0.1f64, -0.1..0.1f64, 1.4..1.8f64).prop_map(|(x, y, z)| [x, y, z]),
        rates in prop_oneof![
            Just([0.0; 6]),
            proptest::array::uniform6(-0.4..0.4f64),
            proptest::array::uniform6(-1.0..1.0f64),
        ],
        plan in proptest::collection::vec(segment(), 1..8),
    ) {
        let (outs, sc) = run(period, jerk, contact_limits, start, rates, &plan);
        check(&outs, &sc, period);
    }
}

#[test]
fn regression_a_far_reference_after_a_fast_enable_kept_the_commands_in_the_stroke() {
    // Issue 10: a ramp to z = 5 m and a machine enabled while moving made the stop decelerate
    // at the acceleration limit past the stroke: leg commands reached 15 m, 31 m/s.
    let far = Segment {
        position: [0.0, 0.0, 5.0],
        euler: [0.0; 3],
        twist: [0.0, 0.0, 34.0, 0.0, 0.0, 0.0],
        twist_rate: [0.0; 6],
        samples: 3000,
        current_push_a: [0.0; 6],
        stop: false,
    };
    for period in [0.02, 0.001, 0.000125] {
        let (outs, sc) = run(
            period,
            f64::INFINITY,
            false,
            [0.0, 0.0, 1.6],
            [0.45; 6],
            std::slice::from_ref(&far),
        );
        check(&outs, &sc, period);
        // The unreachable reference is held at the bound, with its event.
        assert!(sc.events().any(|e| e.cause == Cause::ReferenceUnreachable));
        assert!(sc.limit_counts().reference_unreachable > 0);
    }
}

#[test]
fn regression_the_feedforward_bypassed_the_limiter() {
    // Issue 10: `twist = 1e6` gave 8.5e5 m/s, `twist_rate = 1e9` 9.3e8 m/s^2 commands.
    let crazy = Segment {
        position: [0.0, 0.0, 1.6],
        euler: [0.0; 3],
        twist: [0.0, 0.0, 1e6, 0.0, 0.0, 0.0],
        twist_rate: [0.0, 0.0, 1e9, 0.0, 0.0, 0.0],
        samples: 200,
        current_push_a: [0.0; 6],
        stop: false,
    };
    let (outs, sc) = run(
        0.001,
        f64::INFINITY,
        true,
        [0.0, 0.0, 1.6],
        [0.0; 6],
        &[crazy],
    );
    check(&outs, &sc, 0.001);
    assert!(outs.iter().any(|(_, o, _)| o.limited.rate));
}

#[test]
fn a_machine_outside_the_margin_or_too_fast_is_not_enabled_and_says_why() {
    let model = common::reference();
    let mut sc = SupervisedController::new(
        Controller::new(model.clone(), ControllerParams::paper(0.001)).unwrap(),
        SupervisorParams::default(),
    )
    .unwrap();
    let mut inputs = at_home(&model);
    let home_legs = inputs.leg_lengths_m;
    // Inside the stroke but within the margin (5 mm from the end, margin 10 mm).
    inputs.leg_lengths_m[2] = model.max_length_m - 0.005;
    for k in 0..5 {
        inputs.time_s = k as f64 * 0.001;
        let out = sc.update(&inputs, false);
        assert!(!out.commanding && out.state == SupervisorState::Ready);
    }
    // Faster than the velocity limit.
    inputs.leg_lengths_m = home_legs;
    inputs.leg_rates_m_s[4] = 0.8;
    let out = sc.update(&inputs, false);
    assert!(!out.commanding);
    // Towards a bound too fast to stop before it at the acceleration limit.
    inputs.leg_rates_m_s = PerLeg::zeros();
    inputs.leg_lengths_m[1] = model.max_length_m - 0.0115;
    inputs.leg_rates_m_s[1] = 0.4; // needs 4 mm, 1.5 mm are left
    let out = sc.update(&inputs, false);
    assert!(!out.commanding);
    let causes: Vec<Cause> = sc.events().map(|e| e.cause).collect();
    assert_eq!(causes, vec![Cause::OutsideStroke, Cause::MovingTooFast]);
    // At rest at home it enables.
    inputs.leg_lengths_m = home_legs;
    inputs.leg_rates_m_s = PerLeg::zeros();
    assert!(sc.update(&inputs, false).commanding);
}

#[test]
fn tightened_bounds_while_moving_brake_at_most_at_the_emergency_deceleration_and_say_so() {
    // A margin raised while a leg moves fast near the end of its stroke: braking at the
    // acceleration limit would pass the new bound; the limiter brakes harder, the supervisor
    // records it and stops, and the command never leaves the new bound.
    let model = common::reference();
    let t = 0.001;
    let mut sc = SupervisedController::new(
        Controller::new(model.clone(), ControllerParams::paper(t)).unwrap(),
        SupervisorParams {
            contact_force_limit_n: 1e12,
            wrench_component_limits: [f64::INFINITY; 6],
            // Without the jerk stage (the default, said here): its delay leaves a leg no room
            // to brake on a bound tightened 3 mm ahead of it at 0.45 m/s (the first stage runs
            // 9 mm ahead of the command at 1000 m/s^3); the last stage then holds it there,
            // reported (docs/safety.md, "The jerk limit").
            rate: RateLimits {
                jerk_m_s3: f64::INFINITY,
                ..RateLimits::default()
            },
            ..SupervisorParams::default()
        },
    )
    .unwrap();
    let mut outs = vec![];
    // Drive the legs up at full speed towards the top with ideal drives.
    let home = Pose::from_euler_zxz([0.0, 0.0, 1.6], [0.0; 3]);
    let mut data = model.data();
    stewart_core::kinematics::update_position(&model, &mut data, &home);
    let mut legs = data.leg_lengths_m;
    let mut rates = PerLeg::zeros();
    let mut guess = home;
    let top = Pose::from_euler_zxz([0.0, 0.0, 2.2], [0.0; 3]);
    let mut tightened = false;
    for k in 0..3000 {
        let (i, pose) = currents(&model, &legs, &guess, &[0.0; 6]);
        guess = pose;
        let inputs = ControllerInputs {
            time_s: k as f64 * t,
            leg_lengths_m: legs,
            motor_currents_a: i,
            leg_rates_m_s: rates,
            pose_ref: top,
            twist_ref: Twist::zeros(),
            twist_rate_ref: TwistRate::zeros(),
        };
        let out = sc.update(&inputs, false);
        let measured = (legs, rates);
        legs = out.leg_position_cmd_m;
        rates = out.leg_velocity_cmd_m_s;
        if !tightened && rates.amax() > 0.45 {
            // The new bound 3 mm ahead of the leading leg: braking from 0.45 m/s at 20 m/s^2
            // needs 5 mm.
            let hi = model.max_length_m - 0.01;
            let left = hi - legs.max();
            let mut params = *sc.controller().params();
            params.leg_margin_m = 0.01 + left - 0.003;
            sc.set_controller_params(params).unwrap();
            tightened = true;
        }
        outs.push((k, out, measured));
        if out.state == SupervisorState::Stopped {
            break;
        }
    }
    assert!(tightened);
    let emergencies = outs
        .iter()
        .filter(|(_, o, _)| o.limited.emergency_brake)
        .count();
    assert!(emergencies > 0, "no emergency braking");
    assert!(sc.events().any(|e| e.cause == Cause::EmergencyBrake));
    check(&outs, &sc, t);
    assert!(sc.limit_counts().emergency_brake as usize == emergencies);
}

#[test]
fn braking_speed_stops_exactly_on_the_bound_at_the_limit() {
    // Cross-check of the closed form against a simulation of the braking it promises: from
    // the speed it gives, braking by `a T` a sample ends within the distance, and a speed 1 %
    // higher does not.
    let braking_distance = |v0: f64, a: f64, t: f64| {
        let (mut v, mut d) = (v0, 0.0);
        while v > 0.0 {
            d += v * t;
            v -= a * t;
        }
        d
    };
    for &(d, a, t) in &[
        (0.01, 20.0, 0.001),
        (0.0001, 20.0, 0.001),
        (0.2, 20.0, 0.02),
        (0.003, 100.0, 0.000125),
        (1e-7, 20.0, 0.001),
    ] {
        let v = braking_speed(d, a, t);
        assert!(braking_distance(v, a, t) <= d * (1.0 + 1e-9), "{d} {a} {t}");
        assert!(
            braking_distance(v * 1.01 + 1e-12, a, t) > d,
            "{d} {a} {t}: not the largest"
        );
    }
    assert_eq!(braking_speed(0.0, 20.0, 0.001), 0.0);
    assert_eq!(braking_speed(-1.0, 20.0, 0.001), 0.0);
    assert_eq!(braking_speed(f64::INFINITY, 20.0, 0.001), f64::INFINITY);
}

fn scenario(reference: &str, period: f64) -> String {
    format!(
        r#"{{
  "duration": 1.0,
  "controller": {{"period": {period}}},
  "plant": {{"step": {step}, "seed": 3}},
  "reference": {reference},
  "impedance": {{"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300], "stiffness": [500,500,500,500,500,500]}},
  "estimator": {{"current_process_noise": 1e-3, "accelerations": "drive_velocities"}},
  "mismatch": {{"friction_scale": 1.05}}
}}"#,
        step = period.min(1.25e-4),
    )
}

/// Runs a scenario with the real plant and checks every logged command and flag.
fn simulate_and_check(json: &str) -> (Vec<f64>, usize) {
    let model = common::reference();
    let mut sim = Simulation::new(&model, Scenario::from_json(json).unwrap()).unwrap();
    sim.advance_to(f64::INFINITY).unwrap();
    let cols = log_columns();
    let n = sim.columns();
    let log = sim.log().to_vec();
    let b = sim.supervisor().command_bounds();
    let c = |name: &str| cols.iter().position(|x| x == name).unwrap();
    for row in log.chunks(n) {
        for i in 1..=6 {
            let p = row[c(&format!("leg_cmd_{i}_m"))];
            let v = row[c(&format!("leg_vel_cmd_{i}_m_s"))];
            let a = row[c(&format!("leg_acc_cmd_{i}_m_s2"))];
            assert!(
                p >= b.min_length_m - 1e-12 && p <= b.max_length_m + 1e-12,
                "{p}"
            );
            assert!(v.abs() <= b.velocity_m_s * (1.0 + 1e-12), "{v}");
            assert!(a.abs() <= b.acceleration_m_s2 * (1.0 + 1e-12), "{a}");
        }
        assert_eq!(row[c("cmd_limited")], 0.0);
    }
    (log, n)
}

#[test]
fn regression_a_reference_step_inside_the_stroke_sent_278_m_s() {
    // Issue 10: `ramps = [[0, 1.6], [0.2, 1.6], [0.201, 1.9]]` gave a 278 m/s velocity command
    // while the position command moved at 0.5 m/s.
    let reference = r#"{"z": {"kind": "ramps", "points": [[0, 1.6], [0.2, 1.6], [0.201, 1.9]]}}"#;
    for period in [0.02, 0.001, 0.000125] {
        let (log, n) = simulate_and_check(&scenario(reference, period));
        let cols = log_columns();
        let rl = cols.iter().position(|x| x == "rate_limited").unwrap();
        assert!(
            log.chunks(n).any(|r| r[rl] == 1.0),
            "the limiter never acted"
        );
    }
}

#[test]
fn regression_a_ramp_far_out_of_the_workspace_is_held_at_the_stroke() {
    // Issue 10: a ramp from z = 1.6 to 5 m in 0.1 s drove the leg commands to 15 m.
    let reference = r#"{"z": {"kind": "ramps", "points": [[0, 1.6], [0.1, 5.0]]}}"#;
    for period in [0.02, 0.001] {
        let (log, n) = simulate_and_check(&scenario(reference, period));
        let cols = log_columns();
        let ru = cols
            .iter()
            .position(|x| x == "reference_unreachable")
            .unwrap();
        assert!(log.chunks(n).any(|r| r[ru] == 1.0));
    }
}

#[test]
fn regression_a_reference_outside_the_stroke_at_the_start_is_refused() {
    // Issue 10: a constant z = 5 m started the simulated machine with 5 m legs, exit 0.
    let model = common::reference();
    let json = scenario(r#"{"z": {"kind": "constant", "value": 5.0}}"#, 0.001);
    let err = Simulation::new(&model, Scenario::from_json(&json).unwrap()).unwrap_err();
    assert!(format!("{err}").contains("reference"), "{err}");
}

#[test]
fn the_last_stage_clamps_anything_and_reports_what_it_changed() {
    use stewart_core::controller::command_guard::{guard, CommandBounds};
    let b = CommandBounds {
        min_length_m: 1.21,
        max_length_m: 2.19,
        velocity_m_s: 0.5,
        acceleration_m_s2: 20.0,
    };
    let last = PerLeg::repeat(1.6);
    let p = PerLeg::from_column_slice(&[1.6, 15.0, -1.0, f64::NAN, f64::INFINITY, 2.19]);
    let v = PerLeg::from_column_slice(&[0.1, 0.1, 0.1, 0.1, 8.5e5, f64::NAN]);
    let a = PerLeg::from_column_slice(&[9.3e8, 0.0, 0.0, 0.0, 0.0, f64::NEG_INFINITY]);
    let (p2, v2, a2, l) = guard(&b, &last, &p, &v, &a);
    assert_eq!(p2.as_slice(), &[1.6, 2.19, 1.21, 1.6, 1.6, 2.19]);
    // Non-finite positions keep the last command; legs moved are at rest; the rest clamped.
    assert_eq!(v2.as_slice(), &[0.1, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(a2.as_slice(), &[20.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(l.position && l.velocity && l.acceleration && l.guarded());
    // Inside: unchanged, nothing reported.
    let ok = PerLeg::repeat(1.7);
    let (p3, v3, a3, l3) = guard(&b, &last, &ok, &PerLeg::repeat(0.5), &PerLeg::repeat(-20.0));
    assert_eq!(
        (p3, v3, a3),
        (ok, PerLeg::repeat(0.5), PerLeg::repeat(-20.0))
    );
    assert!(!l3.guarded());
}

#[test]
fn regression_a_reset_while_moving_made_the_command_jump() {
    // Hostile test: reset() during Running or Stopping re-enabled from the measured legs and
    // the command's acceleration jumped 12-110 times the limit. Now refused while commanded.
    let model = common::reference();
    let mut sc = SupervisedController::new(
        Controller::new(model.clone(), ControllerParams::paper(0.001)).unwrap(),
        SupervisorParams::default(),
    )
    .unwrap();
    let inputs = at_home(&model);
    assert_eq!(sc.update(&inputs, false).state, SupervisorState::Running);
    let err = sc.reset(0.001).unwrap_err();
    assert!(format!("{err}").contains("reset"), "{err}");
    sc.request_stop(0.001);
    assert!(sc.reset(0.001).is_err());
    // Stopped: allowed.
    for k in 1..400 {
        let mut later = inputs;
        later.time_s = k as f64 * 0.001;
        sc.update(&later, false);
    }
    assert_eq!(sc.state(), SupervisorState::Stopped);
    sc.reset(0.4).unwrap();
}

#[test]
fn regression_commands_resumed_at_the_old_speed_after_an_overrun_window() {
    // Hostile test: after a 50 ms overrun window the drives had held while the supervisor's
    // plan had not moved; the next command stepped back to the old speed (134 m/s^2).
    let json = scenario(
        r#"{"z": {"kind": "sine", "offset": 1.6, "amplitude": 0.2, "frequency_hz": 0.125}}"#,
        0.001,
    )
    .replace(
        r#""mismatch""#,
        r#""faults": [{"kind": "overrun", "start": 0.6, "end": 0.65}, {"kind": "overrun", "start": 0.8, "end": 0.802}], "mismatch""#,
    );
    let (log, n) = simulate_and_check(&json);
    let cols = log_columns();
    let c = |name: &str| cols.iter().position(|x| x == name).unwrap();
    let (t, state) = (c("time_s"), c("supervisor_state"));
    let rows: Vec<&[f64]> = log.chunks(n).collect();
    let b = SupervisorParams::default().rate;
    let mut worst: f64 = 0.0;
    // Rows whose command the supervisor sent (outside the windows, where the drives got none).
    let sent = |r: &[f64]| !((0.6..0.6505).contains(&r[t]) || (0.8..0.8025).contains(&r[t]));
    for w in rows.windows(3) {
        if !w.iter().all(|r| (1.0..=3.0).contains(&r[state])) || !sent(w[2]) {
            continue;
        }
        for i in 1..=6 {
            let p: Vec<f64> = w.iter().map(|r| r[c(&format!("leg_cmd_{i}_m"))]).collect();
            let acc = (p[2] - 2.0 * p[1] + p[0]) / (1e-3 * 1e-3);
            worst = worst.max(acc.abs());
        }
    }
    // The drives' own extrapolation and hold within the windows are theirs; what the
    // supervisor sends, from the first command after them on, stays within the acceleration
    // limit (servo lag aside: 5 %).
    assert!(worst <= b.acceleration_m_s2 * 1.05, "worst {worst} m/s^2");
}

#[test]
fn regression_enabling_near_a_bound_ignored_the_jerk_stage_delay() {
    // Hostile test: at 50 Hz with a 100 m/s^3 jerk limit (about 0.19 s of delay), legs 20 mm
    // from their bound at 0.49 m/s were enabled; the first stage then braked in an emergency
    // and the last stage had to clamp a position. Such a motion is refused now.
    let model = common::reference();
    let t = 0.02;
    let params = SupervisorParams {
        rate: RateLimits {
            jerk_m_s3: 100.0,
            ..RateLimits::default()
        },
        stop_time_s: 1.0,
        ..SupervisorParams::default()
    };
    let mut sc = SupervisedController::new(
        Controller::new(model.clone(), ControllerParams::paper(t)).unwrap(),
        params,
    )
    .unwrap();
    let mut inputs = at_home(&model);
    inputs.leg_lengths_m[0] = model.max_length_m - 0.03;
    inputs.leg_rates_m_s[0] = 0.49;
    let out = sc.update(&inputs, false);
    assert!(!out.commanding);
    assert!(sc.events().any(|e| e.cause == Cause::MovingTooFast));
}

#[test]
fn regression_a_gap_of_a_few_samples_while_moving_made_the_stop_jump() {
    // Second hostile test: 2 or 3 missing samples while the legs moved at 0.24 m/s; the sample
    // after the gap began the stop (stale) having coasted the missed cycles, and the next one
    // coasted them again: 236 m/s^2 back and forth, or a dead stop. The drives here extrapolate
    // the last command over up to three missing periods, then hold (as the simulated ones).
    let model = common::reference();
    let t = 0.001;
    for gap in 1..=8usize {
        let mut sc = SupervisedController::new(
            Controller::new(
                model.clone(),
                ControllerParams {
                    compliance_enabled: false,
                    ..ControllerParams::paper(t)
                },
            )
            .unwrap(),
            SupervisorParams {
                contact_force_limit_n: 1e12,
                wrench_component_limits: [f64::INFINITY; 6],
                ..SupervisorParams::default()
            },
        )
        .unwrap();
        let mut data = model.data();
        let (mut legs, mut rates) = (PerLeg::zeros(), PerLeg::zeros());
        let mut sent: Vec<(usize, PerLeg, bool)> = vec![];
        let mut guess = Pose::from_euler_zxz([0.0, 0.0, 1.6], [0.0; 3]);
        let mut held = 0;
        for k in 0..1500 {
            let z = 1.6 + 0.2 * (k as f64 * t * 1.2).sin();
            let pose_ref = Pose::from_euler_zxz([0.0, 0.0, z], [0.0; 3]);
            if k == 0 {
                stewart_core::kinematics::update_position(&model, &mut data, &pose_ref);
                legs = data.leg_lengths_m;
            }
            if (600..600 + gap).contains(&k) {
                // Nothing reaches the drives: they extrapolate, then hold.
                held += 1;
                if held <= 3 {
                    legs += rates * t;
                } else {
                    rates = PerLeg::zeros();
                }
                sent.push((k, legs, false));
                continue;
            }
            held = 0;
            let (i, pose) = currents(&model, &legs, &guess, &[0.0; 6]);
            guess = pose;
            let inputs = ControllerInputs {
                time_s: k as f64 * t,
                leg_lengths_m: legs,
                motor_currents_a: i,
                leg_rates_m_s: rates,
                pose_ref,
                twist_ref: Twist::new(0.0, 0.0, 0.24 * (k as f64 * t * 1.2).cos(), 0.0, 0.0, 0.0),
                twist_rate_ref: TwistRate::zeros(),
            };
            let out = sc.update(&inputs, false);
            assert!(out.commanding);
            legs = out.leg_position_cmd_m;
            rates = out.leg_velocity_cmd_m_s;
            let moving = matches!(
                out.state,
                SupervisorState::Running | SupervisorState::Holding | SupervisorState::Stopping
            );
            sent.push((k, legs, moving));
        }
        let a_max = SupervisorParams::default().rate.acceleration_m_s2;
        for w in sent.windows(3) {
            // Windows the supervisor sent the last command of (the drives' own extrapolation
            // and hold within the gap are theirs).
            if !w[2].2 {
                continue;
            }
            let acc = (w[2].1 - 2.0 * w[1].1 + w[0].1) / (t * t);
            assert!(
                acc.amax() <= a_max * 1.05,
                "gap {gap}: sample {}: {} m/s^2",
                w[2].0,
                acc.amax()
            );
        }
    }
}

#[test]
fn regression_enabled_at_rest_under_a_moving_reference_the_velocity_feedforward_stepped() {
    // An outside plant at rest at home, the paper's reference moving up at 0.3 m/s from there:
    // the first command sent the reference's leg velocity (0.28 m/s) from legs measured at
    // rest, and the next one 0.02 m/s: a step of 280 m/s^2 against the 20 m/s^2 limit, which
    // the drives' velocity loops took at once (7 A). Every velocity command now continues the
    // last one (at enable: the measured rates) within the acceleration limit.
    let model = common::reference();
    let t = 0.001;
    let mut sc = SupervisedController::new(
        Controller::new(model.clone(), ControllerParams::paper(t)).unwrap(),
        SupervisorParams::default(),
    )
    .unwrap();
    let amax = SupervisorParams::default().rate.acceleration_m_s2;
    let mut inputs = at_home(&model);
    let home = inputs.pose_ref;
    let mut last = inputs.leg_rates_m_s;
    for k in 0..50 {
        inputs.time_s = k as f64 * t;
        inputs.pose_ref = Pose::new(
            home.position_base + nalgebra::Vector3::new(0.0, 0.0, 0.3 * inputs.time_s),
            home.rotation,
        );
        inputs.twist_ref = Twist::new(0.0, 0.0, 0.3, 0.0, 0.0, 0.0);
        let out = sc.update(&inputs, false);
        assert!(out.commanding, "sample {k}");
        let step = (out.leg_velocity_cmd_m_s - last).amax() / t;
        assert!(step <= amax * (1.0 + 1e-6), "sample {k}: {step} m/s^2");
        last = out.leg_velocity_cmd_m_s;
    }
    // It does reach the reference's motion, through the limiter.
    assert!(last.amax() > 0.2);
}

#[test]
fn regression_the_check_took_the_motion_at_enable_from_the_first_command() {
    // Found by the property test above (2026-12-25): after a stop and a reset at 50 Hz, the
    // first command under an unreachable reference was 59 um from the stopped legs (within the
    // limits), its velocity zero; the check took it for a machine at rest there and read the
    // next command's -20.0 m/s^2 (the limiter's, from the legs) as -20.15. The commands were
    // inside; the check now starts from the measured legs, as the limiter does.
    let plan = vec![
        Segment {
            position: [0.00909217179232798, 0.2670075938187551, 1.6762643510178363],
            euler: [0.037087409963359984, 0.043773626993687614, 0.0],
            twist: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            twist_rate: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            samples: 162,
            current_push_a: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            stop: false,
        },
        Segment {
            position: [
                -0.14073623016764406,
                -0.2618389040073585,
                1.3538654531904986,
            ],
            euler: [-2.499966891184416, 0.1988808735529782, 0.1293347520311],
            twist: [
                259239.99822852737,
                -453999.67442496907,
                639737.9969439938,
                -783759.0199839663,
                737724.6264784674,
                -192611.57744834223,
            ],
            twist_rate: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            samples: 80,
            current_push_a: [
                -15.297738233162242,
                -20.367445641903924,
                20.640335289683737,
                5.969260894945701,
                1.6968325154295276,
                -9.921480027852368,
            ],
            stop: false,
        },
        Segment {
            position: [
                -0.027475973344759083,
                0.2804721901279036,
                1.4400504532400327,
            ],
            euler: [0.0, 0.0, 0.0],
            twist: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            twist_rate: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            samples: 109,
            current_push_a: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            stop: false,
        },
        Segment {
            position: [
                -0.24699763306036812,
                0.06362745782040091,
                1.6179886261641878,
            ],
            euler: [0.8826100618473147, -0.3800901243893806, -2.6733033193707216],
            twist: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            twist_rate: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            samples: 143,
            current_push_a: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            stop: false,
        },
        Segment {
            position: [-0.2196844947269515, 0.1604249402035403, 1.620122170693176],
            euler: [0.0, 0.0, 0.0],
            twist: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            twist_rate: [
                -0.6671554941443634,
                -0.7467929130347892,
                0.5514588991761115,
                0.4399376462100078,
                -0.3212683593733054,
                0.5318716068976884,
            ],
            samples: 329,
            current_push_a: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            stop: false,
        },
    ];
    let (outs, sc) = run(
        0.02,
        f64::INFINITY,
        true,
        [0.021371870294273513, 0.0, 1.5153443315334003],
        [0.0, -0.2494584992257261, 0.0, 0.0, -0.903491970218118, 0.0],
        &plan,
    );
    check(&outs, &sc, 0.02);
}
