//! The per-sample model functions allocate nothing: counted by a global allocator over many
//! calls (this test binary only).

mod alloc_count;
mod common;

use alloc_count::{allocations, COUNTING};

use stewart_core::dynamics::{energy, forward_dynamics, inverse_dynamics, joint_space_terms};
use stewart_core::forward_kinematics::{forward_kinematics, FkSettings};
use stewart_core::kinematics::{
    condition_bound, condition_estimate, condition_number, leg_accelerations, update_position,
    update_velocity, wrench_to_leg_forces,
};
use stewart_core::{PerLeg, Pose, Twist, TwistRate, Wrench};

#[test]
fn model_functions_do_not_allocate() {
    let model = common::reference();
    let mut data = model.data();
    let twist = Twist::new(0.1, -0.05, 0.2, 0.05, -0.1, 0.08);
    let accel = TwistRate::new(0.5, 0.2, -0.4, 0.3, 0.1, -0.2);
    let wrench = Wrench::new(100.0, 0.0, -50.0, 5.0, -3.0, 1.0);
    let settings = FkSettings::default();
    let reach = stewart_core::workspace::Reach::new(&model);
    let mut clearance = stewart_core::workspace::Clearance::new();
    let mut clear = 0usize;
    COUNTING.with(|c| c.set(true));
    let before = allocations();
    let mut last = model.home;
    let mut checksum = 0.0;
    for k in 0..2_000 {
        let t = k as f64 * 1e-3;
        let pose = Pose::from_euler_zxz(
            [0.1 * t.sin(), 0.05 * t.cos(), 1.6 + 0.2 * (0.8 * t).sin()],
            [0.3 * t, 0.1, -0.3 * t],
        );
        update_position(&model, &mut data, &pose);
        let lengths = data.leg_lengths_m;
        last = forward_kinematics(&model, &mut data, &lengths, &last, &settings)
            .unwrap()
            .pose;
        checksum += condition_number(&model, &data);
        checksum += condition_bound(&model, &data) + condition_estimate(&model, &data);
        clear += usize::from(stewart_core::workspace::joints_and_legs_clear_remembered(
            &model,
            &reach,
            &data,
            &mut clearance,
        ));
        update_velocity(&model, &mut data, &pose, &twist);
        checksum += leg_accelerations(&data, &accel).sum();
        checksum += wrench_to_leg_forces(&data, &wrench).unwrap().sum();
        let f = inverse_dynamics(&model, &mut data, &pose, &twist, &accel, &wrench).unwrap();
        let a = forward_dynamics(
            &model,
            &mut data,
            &pose,
            &twist,
            &f,
            &wrench,
            &PerLeg::repeat(70.0),
        )
        .unwrap();
        checksum += a.sum();
        checksum += joint_space_terms(&model, &mut data, &pose, &twist)
            .unwrap()
            .gravity_n
            .sum();
        checksum += energy(&model, &mut data, &pose, &twist).kinetic_j;
        checksum += model.leg_motor_current(0, f[0], 0.01, 0.1);
    }
    let after = allocations();
    COUNTING.with(|c| c.set(false));
    assert!(checksum.is_finite());
    assert!(clear > 0);
    assert_eq!(after - before, 0, "allocations in per-sample functions");
}

#[test]
fn controller_update_does_not_allocate() {
    use stewart_core::controller::{Controller, ControllerInputs, ControllerParams};
    let model = common::reference();
    let mut ctl = Controller::new(model.clone(), ControllerParams::paper(0.001)).unwrap();
    let mut data = model.data();
    let mut inputs = ControllerInputs {
        time_s: 0.0,
        leg_lengths_m: PerLeg::zeros(),
        motor_currents_a: PerLeg::repeat(0.5),
        leg_rates_m_s: PerLeg::zeros(),
        pose_ref: model.home,
        twist_ref: Twist::zeros(),
        twist_rate_ref: TwistRate::zeros(),
    };
    COUNTING.with(|c| c.set(true));
    let before = allocations();
    let mut sum = 0.0;
    for k in 0..2_000 {
        let t = k as f64 * 1e-3;
        let pose = Pose::from_euler_zxz([0.0, 0.0, 1.6 + 0.2 * (0.785 * t).sin()], [0.0; 3]);
        update_position(&model, &mut data, &pose);
        inputs.time_s = t;
        inputs.leg_lengths_m = data.leg_lengths_m;
        inputs.pose_ref = pose;
        let out = ctl.update(&inputs).unwrap();
        sum += out.leg_position_cmd_m.sum();
    }
    let after = allocations();
    COUNTING.with(|c| c.set(false));
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "allocations in Controller::update");
}

#[test]
fn wrench_observers_do_not_allocate() {
    use stewart_core::controller::adaptation::AdaptationParams;
    use stewart_core::controller::observer::{
        EstimatorInput, Method, ObserverParams, WrenchObserver,
    };
    let model = common::reference();
    let mut data = model.data();
    for (method, static_split) in [
        Method::Paper {
            current_process_noise_a2_per_s: 1e-3,
        },
        Method::Momentum {
            bandwidth_rad_s: 100.0,
        },
        Method::Kalman {
            force_noise_n2_per_s: 3e3,
        },
    ]
    .into_iter()
    .flat_map(|m| [(m, false), (m, true)])
    {
        let params = ObserverParams {
            method,
            current_noise_std_a: 0.03,
            contact_on_n: 10.0,
            contact_off_n: 5.0,
            contact_noise_sigmas: 0.0,
            contact_time_constant_s: 0.02,
            condition_limit: 1e3,
            use_drive_velocities: false,
            velocity_lag_s: None,
            current_lag_s: 0.0,
            // Adapting from the first second on.
            // With the static split: learning on the start tare's split (no tare by hand).
            adaptation: AdaptationParams {
                static_split,
                ..AdaptationParams::default()
            },
            start_tare_s: 0.3,
            tare_inertia: true,
            detect_changes: true,
        };
        let mut obs = WrenchObserver::new(params, 1e-3, &model).unwrap();
        COUNTING.with(|c| c.set(true));
        let before = allocations();
        let mut sum = 0.0;
        for k in 0..3_000 {
            let t = k as f64 * 1e-3;
            let pose = Pose::from_euler_zxz([0.0, 0.0, 1.6 + 0.2 * (0.785 * t).sin()], [0.0; 3]);
            update_position(&model, &mut data, &pose);
            let lengths = data.leg_lengths_m;
            let input = EstimatorInput {
                pose,
                leg_lengths_m: lengths,
                leg_rates_m_s: None,
                currents_a: PerLeg::repeat(0.5),
                dt_s: 1e-3,
                reference_twist_base: None,
            };
            let out = obs.update(&model, &mut data, &input).unwrap();
            if k == 500 && !static_split {
                obs.tare();
            }
            sum += out.wrench_base.sum();
        }
        let after = allocations();
        COUNTING.with(|c| c.set(false));
        assert!(sum.is_finite());
        assert_eq!(
            after - before,
            0,
            "allocations in WrenchObserver::update ({method:?}, split {static_split})"
        );
        // The split's path ran.
        assert_eq!(obs.static_split().amax() > 0.0, static_split);
    }
}

#[test]
fn the_counter_sees_an_allocation() {
    // The check above must be able to fail.
    COUNTING.with(|c| c.set(true));
    let before = allocations();
    let v: Vec<f64> = std::hint::black_box(vec![1.0; 16]);
    let after = allocations();
    COUNTING.with(|c| c.set(false));
    assert_eq!(v.len(), 16);
    assert!(after > before);
}

#[test]
fn supervised_controller_with_every_estimator_does_not_allocate_in_100k_updates() {
    use stewart_core::controller::rate_limit::RateLimits;
    use stewart_core::controller::supervisor::{
        SupervisedController, SupervisorParams, SupervisorState,
    };
    use stewart_core::controller::{Controller, ControllerParams};
    let model = common::reference();
    let mut data = model.data();
    let period = 1e-3;
    let n = 100_000;
    for method in common::every_method() {
        for drive_velocities in [false, true] {
            // Adaptation (on by default) and the contact gate run too.
            let mut params = ControllerParams::paper(period);
            params.estimator.method = method;
            params.estimator.use_drive_velocities = drive_velocities;
            // With the drives' velocities, a known lag: the currents' filter runs every update.
            params.estimator.velocity_lag_s = drive_velocities.then_some(5e-4);
            // And a known current lag: its inversion runs every update.
            params.estimator.current_lag_s = 5e-4;
            // The jerk stage on as well, with a 10-sample average.
            let supervisor = SupervisorParams {
                rate: RateLimits {
                    jerk_m_s3: 4000.0,
                    ..RateLimits::default()
                },
                ..SupervisorParams::default()
            };
            let mut sc = SupervisedController::new(
                Controller::new(model.clone(), params).unwrap(),
                supervisor,
            )
            .unwrap();
            let mut running = 0usize;
            let mut sum = 0.0;
            COUNTING.with(|c| c.set(true));
            let before = allocations();
            for k in 0..n {
                let inputs = common::moving_machine_inputs(&model, &mut data, k, n, period);
                if k % 997 == 0 {
                    sc.report_overrun(inputs.time_s);
                }
                let out = sc.update(&inputs, false);
                running += usize::from(out.state == SupervisorState::Running);
                sum += out.leg_position_cmd_m.sum();
            }
            let after = allocations();
            COUNTING.with(|c| c.set(false));
            assert!(sum.is_finite());
            // The controller ran (the supervisor did not stop it early, which would skip the
            // estimator and the admittance).
            assert!(
                running > n - 10,
                "{method:?} drive velocities {drive_velocities}: running {running} of {n}"
            );
            assert_eq!(
                after - before,
                0,
                "allocations in SupervisedController::update ({method:?}, drive velocities {drive_velocities})"
            );
        }
    }
}
