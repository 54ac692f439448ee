//! Dynamics checked by independent means: the power balance of the whole mechanism along smooth
//! trajectories (energy from velocities only, forces from the inverse dynamics), and round trips
//! between inverse, forward and joint-space dynamics.

mod common;

use common::{inside, pose_strategy, reference, six_strategy};
use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;
use stewart_core::dynamics::{energy, forward_dynamics, inverse_dynamics, joint_space_terms};
use stewart_core::kinematics::leg_accelerations;
use stewart_core::pose::six;
use stewart_core::{PerLeg, Pose, Twist, TwistRate};

/// A smooth trajectory: position and Z-Y-X angles as sums of sines, with exact derivatives.
#[derive(Debug, Clone)]
struct Trajectory {
    amp: [f64; 6],
    freq: [f64; 6],
    phase: [f64; 6],
    centre: [f64; 3],
}

impl Trajectory {
    /// Value, rate and second rate of coordinate k at t.
    fn coord(&self, k: usize, t: f64) -> (f64, f64, f64) {
        let (a, w, p) = (self.amp[k], self.freq[k], self.phase[k]);
        let s = (w * t + p).sin();
        let c = (w * t + p).cos();
        let base = if k < 3 { self.centre[k] } else { 0.0 };
        (base + a * s, a * w * c, -a * w * w * s)
    }

    /// Pose, twist `[v; omega]` and twist rate `[v_dot; alpha]` at t (R = Rz(a) Ry(b) Rx(c)).
    fn state(&self, t: f64) -> (Pose, Twist, TwistRate) {
        let c: Vec<(f64, f64, f64)> = (0..6).map(|k| self.coord(k, t)).collect();
        let pos = Vector3::new(c[0].0, c[1].0, c[2].0);
        let vel = Vector3::new(c[0].1, c[1].1, c[2].1);
        let acc = Vector3::new(c[0].2, c[1].2, c[2].2);
        let (a, b, cc) = (c[3], c[4], c[5]);
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), a.0);
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), b.0);
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), cc.0);
        let z = Vector3::z();
        let y1 = rz * Vector3::y();
        let x2 = rz * ry * Vector3::x();
        let w1 = z * a.1;
        let w2 = w1 + y1 * b.1;
        let w = w2 + x2 * cc.1;
        let alpha = z * a.2 + y1 * b.2 + w1.cross(&y1) * b.1 + x2 * cc.2 + w2.cross(&x2) * cc.1;
        (
            Pose::new(pos, rz * ry * rx),
            six(&vel, &w),
            six(&acc, &alpha),
        )
    }
}

fn trajectory_strategy() -> impl Strategy<Value = Trajectory> {
    (
        proptest::array::uniform6(0.0..0.08f64),
        proptest::array::uniform6(0.5..6.0f64),
        proptest::array::uniform6(0.0..std::f64::consts::TAU),
        (-0.05..0.05f64, -0.05..0.05f64, 1.5..1.8f64),
    )
        .prop_map(|(amp, freq, phase, (x, y, z))| Trajectory {
            amp,
            freq,
            phase,
            centre: [x, y, z],
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn power_of_drive_and_external_forces_equals_rate_of_energy(traj in trajectory_strategy(), t in 0.0..3.0f64, w_ext in six_strategy(100.0)) {
        let model = reference();
        let mut data = model.data();
        let (pose, twist, accel) = traj.state(t);
        let f = inverse_dynamics(&model, &mut data, &pose, &twist, &accel, &w_ext).unwrap();
        let power = f.dot(&data.leg_rates_m_s) + w_ext.dot(&twist);
        let h = 1e-5;
        let e = |t: f64| {
            let (p, tw, _) = traj.state(t);
            let en = energy(&model, &mut model.data(), &p, &tw);
            en.kinetic_j + en.potential_j
        };
        let de_dt = (e(t + h) - e(t - h)) / (2.0 * h);
        // Scale: the gravity power alone is ~ 200 kg * 9.81 * |v|.
        let scale = 1.0 + f.abs().dot(&data.leg_rates_m_s.abs());
        prop_assert!((power - de_dt).abs() < 1e-6 * scale, "power {power} dE/dt {de_dt}");
    }

    #[test]
    fn forward_dynamics_inverts_inverse_dynamics(pose in pose_strategy(), twist in six_strategy(0.5), accel in six_strategy(3.0), w_ext in six_strategy(100.0), m_r in proptest::array::uniform6(0.0..100.0f64)) {
        let model = reference();
        prop_assume!(inside(&model, &pose));
        let mut data = model.data();
        let f = inverse_dynamics(&model, &mut data, &pose, &twist, &accel, &w_ext).unwrap();
        let m_r = PerLeg::from(m_r);
        // With reflected inertia the drives must also accelerate it: add m_r l_ddot.
        let l_ddot = leg_accelerations(&data, &accel);
        let f_total = f + m_r.component_mul(&l_ddot);
        let back = forward_dynamics(&model, &mut data, &pose, &twist, &f_total, &w_ext, &m_r).unwrap();
        prop_assert!((back - accel).amax() < 1e-8 * (1.0 + accel.amax()), "{back} vs {accel}");
    }

    #[test]
    fn joint_space_terms_reproduce_inverse_dynamics(pose in pose_strategy(), twist in six_strategy(0.5), accel in six_strategy(3.0)) {
        let model = reference();
        prop_assume!(inside(&model, &pose));
        let mut data = model.data();
        let f = inverse_dynamics(&model, &mut data, &pose, &twist, &accel, &Twist::zeros()).unwrap();
        let l_ddot = leg_accelerations(&data, &accel);
        let terms = joint_space_terms(&model, &mut data, &pose, &twist).unwrap();
        let f2 = terms.mass_kg * l_ddot + terms.velocity_n + terms.gravity_n;
        prop_assert!((f2 - f).amax() < 1e-7 * (1.0 + f.amax()), "{f2} vs {f}");
        prop_assert!(terms.mass_kg.cholesky().is_some(), "M_l positive definite");
        // Velocity terms are quadratic in the twist.
        let t2 = joint_space_terms(&model, &mut data, &pose, &(twist * 2.0)).unwrap();
        prop_assert!((t2.velocity_n - terms.velocity_n * 4.0).amax() < 1e-7 * (1.0 + terms.velocity_n.amax()));
    }
}

#[test]
fn at_rest_the_legs_carry_the_whole_weight() {
    let model = reference();
    let mut data = model.data();
    let f = inverse_dynamics(
        &model,
        &mut data,
        &model.home,
        &Twist::zeros(),
        &TwistRate::zeros(),
        &Twist::zeros(),
    )
    .unwrap();
    let w = stewart_core::kinematics::leg_forces_to_wrench(&data, &f);
    // Legs are symmetric at home, so every leg carries the same force.
    assert!((f.max() - f.min()).abs() < 1e-9 * f.max().abs(), "{f}");
    // The legs carry the platform's weight and part of their own: between the two.
    let g = 9.81;
    let legs_total = 6.0 * (model.rod.mass_kg + model.cylinder.mass_kg) * g;
    let plat = model.platform_mass_kg * g;
    assert!(
        w[2] > plat && w[2] < plat + legs_total,
        "fz {} platform {plat}",
        w[2]
    );
    // No net horizontal force or moment at a symmetric rest.
    assert!(
        w[0].abs() < 1e-9 && w[1].abs() < 1e-9 && w[5].abs() < 1e-9,
        "{w}"
    );
}
