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
