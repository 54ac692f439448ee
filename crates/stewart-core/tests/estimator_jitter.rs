//! The paper estimator's windows when the sample intervals differ (controller jitter, samples
//! held back, recordings), against closed forms.

mod common;

use nalgebra::{Rotation3, Vector3};
use stewart_core::controller::estimator::PaperEstimator;
use stewart_core::controller::observer::EstimatorInput;
use stewart_core::controller::AccelerationSource;
use stewart_core::kinematics::update_position;
use stewart_core::{PerLeg, Pose};

/// Alternating intervals, s.
const INTERVALS: [f64; 2] = [1.0e-3, 1.6e-3];

fn input(pose: Pose, lengths: PerLeg, currents: PerLeg, dt_s: f64) -> EstimatorInput {
    EstimatorInput {
        pose,
        leg_lengths_m: lengths,
        leg_rates_m_s: None,
        currents_a: currents,
        dt_s,
        reference_twist_base: None,
    }
}

fn home() -> (stewart_core::Model, Pose, PerLeg) {
    let model = common::reference();
    let pose = Pose::new(Vector3::new(0.01, -0.02, 1.6), Rotation3::identity());
    let mut data = model.data();
    update_position(&model, &mut data, &pose);
    let lengths = data.leg_lengths_m;
    (model, pose, lengths)
}

/// Leg lengths quadratic in time, `l = l0 + v t + a t^2 / 2`, sampled at uneven intervals: the
/// three-point second difference over intervals `h1`, `h2` is exact on a quadratic, so the
/// estimator must report `a` at every sample. Kills swapping `h1` and `h2` in the second
/// difference (the same at even intervals, so no test at a fixed rate saw it): with 1 and
/// 1.6 ms it reads the acceleration 30 % high or low at every jittered sample, and that
/// acceleration times the machine's inertia as an external force.
#[test]
fn uneven_intervals_give_a_quadratic_motions_acceleration_exactly() {
    let (model, pose, l0) = home();
    let mut data = model.data();
    let v = PerLeg::from_fn(|i, _| 0.01 * (i as f64 - 2.5));
    let a = PerLeg::from_fn(|i, _| 0.5 - 0.2 * i as f64);
    let mut est = PaperEstimator::new(1e-2, 1e-4, 1e-3, AccelerationSource::Positions);
    let mut t = 0.0;
    for k in 0..12 {
        let dt = INTERVALS[k % 2];
        t += dt;
        let l = l0 + v * t + a * (0.5 * t * t);
        let out = est
            .update(&model, &mut data, &input(pose, l, PerLeg::zeros(), dt))
            .unwrap();
        if k >= 2 {
            for i in 0..6 {
                let got = out.leg_accelerations_m_s2[i];
                assert!(
                    (got - a[i]).abs() <= 1e-6 * a[i].abs().max(0.1),
                    "sample {k}, leg {i}: {got} m/s^2 against {}",
                    a[i]
                );
            }
        }
    }
}

/// At rest, a current ramping in time `i0 + s t`, reported as each interval's mean (the value
/// at its middle). The estimator compares the motion with the mean current over its two-interval
/// window, `(c_k h2 + c_{k-1} h1) / (h1 + h2)`: for a ramp, the ramp's value at the window's
/// middle. With the residual filter made transparent (a huge random walk, a tiny measurement
/// noise), the estimated leg force of the ramp minus that of the constant `i0` is
/// `-k_i s (t_{k-2} + t_k) / 2`. Kills weighting each report with the other's interval (the
/// same at even intervals): the window's mean then leans towards the shorter interval.
#[test]
fn uneven_intervals_weigh_each_current_report_by_its_own_interval() {
    let (model, pose, l0) = home();
    let mut data = model.data();
    let slope = PerLeg::from_fn(|i, _| 200.0 + 50.0 * i as f64);
    let i0 = PerLeg::repeat(1.5);
    let new = || PaperEstimator::new(1e8, 1e-10, 1e-3, AccelerationSource::Positions);
    let (mut ramp, mut flat) = (new(), new());
    let mut times = vec![0.0];
    for k in 0..12 {
        let dt = INTERVALS[k % 2];
        let (t0, t1) = (*times.last().unwrap(), times.last().unwrap() + dt);
        times.push(t1);
        let mean = i0 + slope * (0.5 * (t0 + t1));
        let got = ramp
            .update(&model, &mut data, &input(pose, l0, mean, dt))
            .unwrap();
        let base = flat
            .update(&model, &mut data, &input(pose, l0, i0, dt))
            .unwrap();
        if k >= 2 {
            let n = times.len();
            let middle = 0.5 * (times[n - 3] + times[n - 1]);
            for i in 0..6 {
                let fpa = model.leg_drives[i].force_per_amp_n_a;
                let expected = -fpa * slope[i] * middle;
                let diff = got.leg_forces_n[i] - base.leg_forces_n[i];
                assert!(
                    (diff - expected).abs() <= 1e-6 * expected.abs(),
                    "sample {k}, leg {i}: {diff} N against {expected} N"
                );
            }
        }
    }
}
