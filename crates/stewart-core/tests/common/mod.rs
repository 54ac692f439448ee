//! Shared helpers of the integration tests: the reference platform and random states inside its
//! workspace.
#![allow(dead_code)]

use nalgebra::{Rotation3, Vector3, Vector6};
use proptest::prelude::*;
use stewart_core::kinematics::update_position;
use stewart_core::platform_file::model_from_toml;
use stewart_core::{Model, Pose};

pub const REFERENCE_TOML: &str = include_str!("../../../../presets/reference.toml");

pub fn reference() -> Model {
    model_from_toml(REFERENCE_TOML).expect("reference platform loads")
}

/// A pose near home: |x|, |y| <= 0.2 m, z in [1.4, 1.9] m, tilt up to 0.2 rad about any axis.
pub fn pose_strategy() -> impl Strategy<Value = Pose> {
    (
        -0.2..0.2f64,
        -0.2..0.2f64,
        1.4..1.9f64,
        -0.2..0.2f64,
        -0.2..0.2f64,
        -0.2..0.2f64,
    )
        .prop_map(|(x, y, z, a, b, c)| {
            Pose::new(Vector3::new(x, y, z), Rotation3::new(Vector3::new(a, b, c)))
        })
}

/// A six-vector with components in [-s, s].
pub fn six_strategy(s: f64) -> impl Strategy<Value = Vector6<f64>> {
    proptest::array::uniform6(-s..s).prop_map(Vector6::from)
}

/// Whether all legs of `pose` are within the stroke.
pub fn inside(model: &Model, pose: &Pose) -> bool {
    let mut data = model.data();
    update_position(model, &mut data, pose);
    data.leg_lengths_m
        .iter()
        .all(|&l| l >= model.min_length_m && l <= model.max_length_m)
}

/// Inputs of a machine following a sine in z, pushed by 100 N in x from 1/3 to 2/3 of the run:
/// encoders from inverse kinematics, currents from the inverse dynamics through the drive model,
/// drive velocities from the Jacobian. No allocation either.
pub fn moving_machine_inputs(
    model: &stewart_core::Model,
    data: &mut stewart_core::Data,
    k: usize,
    n: usize,
    period_s: f64,
) -> stewart_core::controller::ControllerInputs {
    let t = k as f64 * period_s;
    let w = 2.0 * std::f64::consts::PI * 0.125;
    let pose = stewart_core::Pose::from_euler_zxz([0.0, 0.0, 1.6 + 0.2 * (w * t).sin()], [0.0; 3]);
    let twist = stewart_core::Twist::new(0.0, 0.0, 0.2 * w * (w * t).cos(), 0.0, 0.0, 0.0);
    let accel = stewart_core::TwistRate::new(0.0, 0.0, -0.2 * w * w * (w * t).sin(), 0.0, 0.0, 0.0);
    let push = if 3 * k > n && 3 * k < 2 * n {
        100.0
    } else {
        0.0
    };
    let wrench = stewart_core::Wrench::new(push, 0.0, 0.0, 0.0, 0.0, 0.0);
    let f = stewart_core::dynamics::inverse_dynamics(model, data, &pose, &twist, &accel, &wrench)
        .unwrap();
    stewart_core::kinematics::update_velocity(model, data, &pose, &twist);
    let a = stewart_core::kinematics::leg_accelerations(data, &accel);
    let rates = data.leg_rates_m_s;
    let currents =
        stewart_core::PerLeg::from_fn(|i, _| model.leg_motor_current(i, f[i], rates[i], a[i]));
    stewart_core::controller::ControllerInputs {
        time_s: t,
        leg_lengths_m: data.leg_lengths_m,
        motor_currents_a: currents,
        leg_rates_m_s: rates,
        pose_ref: pose,
        twist_ref: twist,
        twist_rate_ref: accel,
    }
}

/// The three estimator methods with the settings the tests run them at (the latency
/// benchmark's).
pub fn every_method() -> [stewart_core::controller::observer::Method; 3] {
    use stewart_core::controller::observer::Method;
    [
        Method::Paper {
            current_process_noise_a2_per_s: 1e-3,
        },
        Method::Momentum {
            bandwidth_rad_s: 50.0,
        },
        Method::Kalman {
            force_noise_n2_per_s: 3e3,
        },
    ]
}

/// Observer settings for `method` with a current sensor of `std_a` (A rms): the reference
/// platform's contact levels, drive velocities used, the default adaptation, no tare.
pub fn observer_params(
    method: stewart_core::controller::observer::Method,
    std_a: f64,
) -> stewart_core::controller::observer::ObserverParams {
    stewart_core::controller::observer::ObserverParams {
        method,
        current_noise_std_a: std_a,
        contact_on_n: 10.0,
        contact_off_n: 5.0,
        contact_noise_sigmas: 3.0,
        contact_time_constant_s: 0.02,
        condition_limit: 1e3,
        use_drive_velocities: true,
        velocity_lag_s: None,
        current_lag_s: 0.0,
        adaptation: stewart_core::controller::adaptation::AdaptationParams::default(),
        start_tare_s: 0.0,
        tare_inertia: true,
        detect_changes: false,
    }
}
