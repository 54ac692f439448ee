//! The current that accelerates the motor and screw, from the rotor's own equation of motion.

mod common;

use core::f64::consts::PI;
use stewart_core::Model;

/// The rotor's torque `(J_m + J_L) theta_ddot` is produced by the motor itself, before the
/// screw, so its current is `(J_m + J_L) (2 pi / P) l_ddot / K_t` whatever the screw's
/// efficiency: the efficiency divides only the force the screw passes on (equation 30). Taken
/// at rest (no friction) and without a leg force, the acceleration's share of the model current
/// must be exactly that, for an ideal screw and a lossy one alike. Kills `reflected_inertia_kg`
/// with `/ efficiency` for `* efficiency`: the estimator and the simulated plant share that
/// function, so every closed-loop test stayed consistent with it, but against a real drive it
/// reads 1/eta^2 - 1 of the rotor inertia (23 % at eta = 0.9) as an external force at every
/// acceleration.
#[test]
fn the_rotor_current_is_its_inertia_torque_over_the_torque_constant() {
    let reference = common::reference();
    for efficiency in [1.0, 0.9, 0.5] {
        let mut params = reference.params.clone();
        params.calibration = None;
        params.actuator.efficiency = efficiency;
        let model = Model::new(params).unwrap();
        let a = &model.params.actuator;
        let j = a.motor_inertia + a.screw_inertia;
        for (leg, l_ddot) in [(0, 3.0), (3, -7.5), (5, 0.4)] {
            let force = 250.0;
            let di = model.leg_motor_current(leg, force, 0.0, l_ddot)
                - model.leg_motor_current(leg, force, 0.0, 0.0);
            let theta_ddot = 2.0 * PI / a.lead * l_ddot;
            let expected = j * theta_ddot / a.torque_constant;
            assert!(
                (di - expected).abs() <= 1e-12 * expected.abs().max(1e-3),
                "eta {efficiency}, leg {leg}: {di} A against {expected} A"
            );
        }
    }
}
