//! The mechanism's integrator, and a leg-servoed mechanism for comparison with other engines.
//!
//! [`rkmk4_step`] is the fixed-step fourth-order Runge-Kutta Munthe-Kaas scheme the plant uses:
//! RK4 in the rotation vector relative to the step's start, with the inverse of the exponential
//! map's differential to third order (enough for fourth order), and the position and twist in
//! the base frame.
//!
//! [`ServoMechanism`] is the bare mechanism (with the drives' reflected inertia, without their
//! electrics or friction) driven by axial leg forces from a PD law on the leg lengths computed at
//! the start of each step and held over it: the same structure as the plant with its current
//! held, simple enough to rebuild exactly in another engine. `stewart.validation` runs it side
//! by side with MuJoCo's `mj_step` (docs/validation.md).

use std::vec::Vec;

use crate::data::Data;
use crate::dynamics::forward_dynamics;
use crate::error::{Error, Result};
use crate::kinematics::update_velocity;
use crate::model::Model;
use crate::orientation::rotation_exp;
use crate::pose::{angular, linear, PerLeg, Pose, Twist, TwistRate, Wrench};
use nalgebra::Vector3;

/// `dexp^-1` of the rotation vector `phi` applied to `w` (third order).
fn dexp_inv(phi: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    let c = phi.cross(w);
    w - c * 0.5 + phi.cross(&c) / 12.0
}

/// One RKMK4 step of `dt` (s) from `pose` and `twist` (base frame) with the twist rate given by
/// `rate(pose, twist)`; returns the new pose (rotation re-orthonormalized) and twist.
pub fn rkmk4_step<F>(pose: &Pose, twist: &Twist, dt: f64, mut rate: F) -> Result<(Pose, Twist)>
where
    F: FnMut(&Pose, &Twist) -> Result<TwistRate>,
{
    let p0 = *pose;
    let t0 = *twist;
    let at = |phi: &Vector3<f64>, p: &Vector3<f64>| Pose::new(*p, rotation_exp(phi) * p0.rotation);
    let mut deriv = |phi: &Vector3<f64>,
                     p: &Vector3<f64>,
                     t: &Twist|
     -> Result<(Vector3<f64>, Vector3<f64>, TwistRate)> {
        let a = rate(&at(phi, p), t)?;
        Ok((dexp_inv(phi, &angular(t)), linear(t), a))
    };
    let z = Vector3::zeros();
    let (f1, v1, a1) = deriv(&z, &p0.position_base, &t0)?;
    let (phi2, p2, t2) = (
        f1 * (dt / 2.0),
        p0.position_base + v1 * (dt / 2.0),
        t0 + a1 * (dt / 2.0),
    );
    let (f2, v2, a2) = deriv(&phi2, &p2, &t2)?;
    let (phi3, p3, t3) = (
        f2 * (dt / 2.0),
        p0.position_base + v2 * (dt / 2.0),
        t0 + a2 * (dt / 2.0),
    );
    let (f3, v3, a3) = deriv(&phi3, &p3, &t3)?;
    let (phi4, p4, t4) = (f3 * dt, p0.position_base + v3 * dt, t0 + a3 * dt);
    let (f4, v4, a4) = deriv(&phi4, &p4, &t4)?;
    let phi = (f1 + f2 * 2.0 + f3 * 2.0 + f4) * (dt / 6.0);
    let p = p0.position_base + (v1 + v2 * 2.0 + v3 * 2.0 + v4) * (dt / 6.0);
    let twist = t0 + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (dt / 6.0);
    let mut pose = at(&phi, &p);
    pose.rotation.renormalize();
    Ok((pose, twist))
}

/// Per-step inputs of [`ServoMechanism::run`]: references and feedforward at each step's
/// start.
#[derive(Debug, Clone, Copy)]
pub struct ServoInputs<'a> {
    /// Leg length references, m, one per step.
    pub leg_lengths_m: &'a [PerLeg],
    /// Leg rate references, m/s.
    pub leg_rates_m_s: &'a [PerLeg],
    /// Feedforward leg forces, N (beyond the reflected inertia's own).
    pub leg_forces_n: &'a [PerLeg],
    /// External wrench on the platform, base frame, about the platform origin, N and N m.
    pub wrench_base: &'a [Wrench],
}

/// The mechanism with reflected leg inertia, driven by PD-servoed axial leg forces.
#[derive(Debug, Clone)]
pub struct ServoMechanism {
    model: Model,
    data: Data,
    reflected_kg: PerLeg,
    pose: Pose,
    twist: Twist,
}

impl ServoMechanism {
    /// At `pose` moving with `twist` (base frame); `reflected_kg` per leg (the drives' motor and
    /// screw seen at the leg).
    pub fn new(model: Model, pose: Pose, twist: Twist, reflected_kg: PerLeg) -> Self {
        Self {
            data: model.data(),
            model,
            reflected_kg,
            pose,
            twist,
        }
    }

    /// The pose now.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// Leg lengths (m) and rates (m/s) now.
    pub fn legs(&mut self) -> (PerLeg, PerLeg) {
        update_velocity(&self.model, &mut self.data, &self.pose, &self.twist);
        (self.data.leg_lengths_m, self.data.leg_rates_m_s)
    }

    /// One step of `dt` (s) with the leg forces (N) and external wrench held.
    pub fn step(&mut self, dt: f64, leg_forces_n: &PerLeg, wrench_base: &Wrench) -> Result<()> {
        let (model, data, reflected) = (&self.model, &mut self.data, &self.reflected_kg);
        let (pose, twist) = rkmk4_step(&self.pose, &self.twist, dt, |p, t| {
            forward_dynamics(model, data, p, t, leg_forces_n, wrench_base, reflected)
        })?;
        self.pose = pose;
        self.twist = twist;
        Ok(())
    }

    /// Runs one step per input row with `f = f_ff + kp (l_ref - l) + kd (l_dot_ref - l_dot)`
    /// (gains in N/m and N s/m) from the state at each step's start; returns the pose before
    /// each step and after the last (one more than the rows).
    pub fn run(
        &mut self,
        dt: f64,
        inputs: &ServoInputs<'_>,
        kp: f64,
        kd: f64,
    ) -> Result<Vec<Pose>> {
        let n = inputs.leg_lengths_m.len();
        if inputs.leg_rates_m_s.len() != n
            || inputs.leg_forces_n.len() != n
            || inputs.wrench_base.len() != n
        {
            return Err(Error::InvalidInput {
                what: "servo inputs",
                rule: "need the same number of rows in every input",
            });
        }
        let mut poses = Vec::with_capacity(n + 1);
        for k in 0..n {
            poses.push(self.pose);
            let (l, l_dot) = self.legs();
            let f = inputs.leg_forces_n[k]
                + (inputs.leg_lengths_m[k] - l) * kp
                + (inputs.leg_rates_m_s[k] - l_dot) * kd;
            self.step(dt, &f, &inputs.wrench_base[k])?;
        }
        poses.push(self.pose);
        Ok(poses)
    }
}
