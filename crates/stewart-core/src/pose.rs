//! The pose of the platform and the six-vectors that go with it.

use crate::orientation::{euler_zxz_from_rotation, rotation_exp, rotation_from_euler_zxz};
use nalgebra::{Rotation3, Vector3, Vector6};

/// Platform twist `[v; omega]`: velocity of the platform origin (m/s) and angular velocity
/// (rad/s), both in the base frame B.
pub type Twist = Vector6<f64>;
/// Time derivative of a [`Twist`]: `[v_dot; alpha]`, m/s^2 and rad/s^2, base frame.
pub type TwistRate = Vector6<f64>;
/// Wrench `[force; moment]` on the platform, N and N m, base frame, moment about the platform
/// origin (the origin of frame P).
pub type Wrench = Vector6<f64>;
/// One value per leg, leg 1 first.
pub type PerLeg = Vector6<f64>;

/// Pose of the platform frame P in the base frame B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position of P's origin in B, m.
    pub position_base: Vector3<f64>,
    /// Rotation from P to B.
    pub rotation: Rotation3<f64>,
}

impl Pose {
    /// A pose from a position (m) and a rotation.
    pub fn new(position_base: Vector3<f64>, rotation: Rotation3<f64>) -> Self {
        Self {
            position_base,
            rotation,
        }
    }

    /// A pose from a position (m) and ZXZ Euler angles `(phi, theta, psi)` (rad).
    pub fn from_euler_zxz(position_base: [f64; 3], euler: [f64; 3]) -> Self {
        Self::new(
            Vector3::from(position_base),
            rotation_from_euler_zxz(euler[0], euler[1], euler[2]),
        )
    }

    /// ZXZ Euler angles of the orientation, rad (see [`euler_zxz_from_rotation`]).
    pub fn euler_zxz(&self) -> [f64; 3] {
        euler_zxz_from_rotation(&self.rotation)
    }

    /// The pose moved by a twist held for `dt` seconds (first order on SO(3): exact for a
    /// constant angular velocity): `p + v dt`, `exp(omega dt) R`.
    pub fn integrated(&self, twist: &Twist, dt: f64) -> Self {
        let v = Vector3::new(twist[0], twist[1], twist[2]);
        let w = Vector3::new(twist[3], twist[4], twist[5]);
        Self::new(
            self.position_base + v * dt,
            rotation_exp(&(w * dt)) * self.rotation,
        )
    }

    /// The constant twist (`[v; omega]`, base frame, m/s and rad/s) that moves this pose to
    /// `to` in `dt` seconds, [`Pose::integrated`]'s inverse: `(p1 - p0) / dt`,
    /// `log(R1 R0^T) / dt`. Zero where `dt` is not > 0.
    pub fn twist_to(&self, to: &Pose, dt: f64) -> Twist {
        if !(dt > 0.0) {
            return Twist::zeros();
        }
        let v = (to.position_base - self.position_base) / dt;
        let w = crate::orientation::rotation_log(&(to.rotation * self.rotation.transpose())) / dt;
        Twist::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        // Over the slices (nalgebra's iterators cost some 10 instructions an entry).
        self.position_base.as_slice().iter().all(|v| v.is_finite())
            && self
                .rotation
                .matrix()
                .as_slice()
                .iter()
                .all(|v| v.is_finite())
    }
}

/// The linear part (first three components) of a six-vector.
#[inline]
pub fn linear(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// The angular part (last three components) of a six-vector.
#[inline]
pub fn angular(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

/// A six-vector from its linear and angular parts.
#[inline]
pub fn six(lin: &Vector3<f64>, ang: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}
