//! The controller's commit-on-success, state by state: an update refused after the estimator
//! ran (a reference that gives non-finite leg commands) leaves every part of the state as it
//! was. Checked at every sample of runs through the tare, the adaptation's warm-up, its
//! learning with and without the static split, a push (the look-back's freeze and undo) and
//! samples held back (a resync), by the whole state's `Debug` text before and after (NaN as
//! NaN). `tests/controller_commit.rs` checks the same from outside, by the outputs that follow.

use super::observer::Method;
use super::{Controller, ControllerInputs, ControllerParams};
use crate::pose::{PerLeg, Pose, Twist, TwistRate, Wrench};

fn reference() -> crate::Model {
    crate::platform_file::model_from_toml(include_str!("../../../../presets/reference.toml"))
        .unwrap()
}

/// The state an update may change (not the workspaces: the data stages, the limit check's
/// memo and the estimator's save, whose values between updates mean nothing).
fn state(ctl: &Controller) -> String {
    format!(
        "{:?} {:?} {:?} {:?} {:?} {:?} {}",
        ctl.estimator,
        ctl.gate,
        ctl.admittance,
        ctl.last_pose,
        ctl.last_motion,
        ctl.last_time_s,
        ctl.current
    )
}

/// A machine on a z sine pushed along x (100 N) in the middle third of `n` samples at 1 kHz:
/// the inputs of sample `k`, currents from the model.
fn inputs(model: &crate::Model, data: &mut crate::Data, k: usize, n: usize) -> ControllerInputs {
    let t = k as f64 * 0.001;
    let w = 2.0 * core::f64::consts::PI * 0.25;
    let pose = Pose::from_euler_zxz([0.0, 0.0, 1.6 + 0.2 * (w * t).sin()], [0.0; 3]);
    let twist = Twist::new(0.0, 0.0, 0.2 * w * (w * t).cos(), 0.0, 0.0, 0.0);
    let accel = TwistRate::new(0.0, 0.0, -0.2 * w * w * (w * t).sin(), 0.0, 0.0, 0.0);
    let push = if 3 * k > n && 3 * k < 2 * n {
        100.0
    } else {
        0.0
    };
    let wrench = Wrench::new(push, 0.0, 0.0, 0.0, 0.0, 0.0);
    let f = crate::dynamics::inverse_dynamics(model, data, &pose, &twist, &accel, &wrench).unwrap();
    crate::kinematics::update_velocity(model, data, &pose, &twist);
    let a = crate::kinematics::leg_accelerations(data, &accel);
    let rates = data.leg_rates_m_s;
    ControllerInputs {
        time_s: t,
        leg_lengths_m: data.leg_lengths_m,
        motor_currents_a: PerLeg::from_fn(|i, _| model.leg_motor_current(i, f[i], rates[i], a[i])),
        leg_rates_m_s: rates,
        pose_ref: pose,
        twist_ref: twist,
        twist_rate_ref: accel,
    }
}

/// Runs `n` samples; before each, an update with a NaN reference (at the sample's time, or
/// every ninth a period later: a sample held back, the estimator resynced first), which must
/// be refused for the reference and change nothing. Every third sample is skipped outright
/// in a stretch of the push (held back, accepted later), so the resyncs happen in the run too.
fn run(params: ControllerParams, n: usize) {
    let model = reference();
    let mut data = model.data();
    let mut ctl = Controller::new(model.clone(), params).unwrap();
    for k in 0..n {
        let good = inputs(&model, &mut data, k, n);
        if k > n / 2 && k < n / 2 + 60 && k % 3 == 0 {
            continue;
        }
        let mut bad = good;
        bad.pose_ref.position_base.x = f64::NAN;
        if k % 9 == 0 {
            bad.time_s += 0.001;
        }
        let before = state(&ctl);
        let err = ctl.update(&bad).expect_err("a NaN reference is refused");
        assert!(format!("{err}").contains("pose_ref"), "sample {k}: {err}");
        assert_eq!(
            before,
            state(&ctl),
            "sample {k}: the refused update changed the state"
        );
        ctl.update(&good).unwrap();
    }
}

fn methods() -> [Method; 3] {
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

#[test]
fn a_refused_update_changes_no_state_with_the_look_back() {
    for method in methods() {
        let mut params = ControllerParams::paper(0.001);
        params.estimator.method = method;
        run(params, 4500);
    }
}

#[test]
fn a_refused_update_changes_no_state_with_a_tare_and_the_static_split() {
    for method in methods() {
        let mut params = ControllerParams::paper(0.001);
        params.estimator.method = method;
        params.estimator.start_tare_s = 0.2;
        params.estimator.adaptation.static_split = true;
        params.estimator.adaptation.warmup_s = 0.5;
        run(params, 4500);
    }
}
