//! The weight in a tare: a tared force along gravity is a load's weight, a force fixed in the
//! base's axes acting at a point fixed in the platform, so its moment about the platform origin
//! follows the platform's rotation. Held as a constant wrench (the tare as it is), a payload at
//! height `h` above the compliance centre reads, once the platform tilts by `theta`, as an
//! external moment `m g h theta` in the direction of the tilt: a negative rotational stiffness
//! added to the impedance's. Where it exceeds the impedance's rotational stiffness the tilt
//! diverges as soon as the gate lets the moments through (measured: a 1.2 t simulator carrying
//! 180 kg at 0.4 m, 706 N m/rad against the impedance's 250 N m/rad, tilted 0.4 rad and stopped
//! at its push; docs/estimation.md, "A payload's weight in the tare").
//!
//! One tare at one pose cannot tell the load's height along gravity (its moment does not depend
//! on it there); it is taken as the platform's own centre of mass height in the platform frame
//! (the platform file's `platform.com`, z), the lever's other components from the tared moment.

use crate::pose::Wrench;
use nalgebra::{Matrix3, Vector3};

/// A tare's weight and where it acts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TareWeight {
    /// The tared force's share along gravity, N, base frame.
    force_base_n: Vector3<f64>,
    /// Its point of action from the platform origin, m, platform frame.
    lever_platform_m: Vector3<f64>,
    /// The same at the tare's pose, m, base frame.
    lever_base0_m: Vector3<f64>,
}

impl TareWeight {
    /// No weight: the tare is a constant wrench.
    pub(crate) fn zero() -> Self {
        Self {
            force_base_n: Vector3::zeros(),
            lever_platform_m: Vector3::zeros(),
            lever_base0_m: Vector3::zeros(),
        }
    }

    /// The weight in `tare` (N and N m, base frame, about the platform origin) taken at the
    /// platform rotation `rotation0`, with gravity `gravity_base` (m/s^2) and the load's height
    /// `height_m` along the platform's z axis. The lever perpendicular to the weight reproduces
    /// the tare's moment across it; along gravity it is set by the height (none if the platform
    /// was tilted more than 84 degrees, or without gravity or weight).
    pub(crate) fn from_tare(
        tare: &Wrench,
        rotation0: &Matrix3<f64>,
        gravity_base: &Vector3<f64>,
        height_m: f64,
    ) -> Self {
        let g_norm = gravity_base.norm();
        if !(g_norm > 0.0 && height_m.is_finite()) {
            return Self::zero();
        }
        let down = gravity_base / g_norm;
        let force = down * crate::pose::linear(tare).dot(&down);
        let f2 = force.norm_squared();
        if !(f2 > 0.0 && f2.is_finite()) {
            return Self::zero();
        }
        let across = force.cross(&crate::pose::angular(tare)) / f2;
        // Along gravity: the share that puts the lever's platform-z component at the height.
        let down_p = rotation0.transpose() * down;
        let along = if down_p.z.abs() > 0.1 {
            (height_m - (rotation0.transpose() * across).z) / down_p.z
        } else {
            0.0
        };
        let lever0 = across + down * along;
        Self {
            force_base_n: force,
            lever_platform_m: rotation0.transpose() * lever0,
            lever_base0_m: lever0,
        }
    }

    /// Whether the tare held a weight (a force along gravity).
    pub(crate) fn holds_weight(&self) -> bool {
        self.force_base_n != Vector3::zeros()
    }

    /// The weight's point of action from the platform origin, m, platform frame.
    pub(crate) fn lever_platform_m(&self) -> &Vector3<f64> {
        &self.lever_platform_m
    }

    /// The change of the weight's moment since the tare at platform rotation `rotation`, N m,
    /// base frame, about the platform origin: `(R c - R0 c) x F_w`.
    pub(crate) fn moment_change(&self, rotation: &Matrix3<f64>) -> Vector3<f64> {
        (rotation * self.lever_platform_m - self.lever_base0_m).cross(&self.force_base_n)
    }
}

#[cfg(test)]
mod tests {
    use super::TareWeight;
    use crate::pose::Wrench;
    use nalgebra::{Matrix3, Rotation3, Vector3};

    /// The weight's moment at another rotation against the moment computed directly from a mass
    /// at a platform point: a payload's tare at a tilted pose, then the moment at other poses.
    #[test]
    fn a_tared_weight_moves_its_moment_as_a_mass_at_a_platform_point() {
        let g = Vector3::new(0.0, 0.0, -9.81);
        let mass = 12.0;
        let point_p = Vector3::new(0.03, -0.02, 0.15);
        let r0 = Rotation3::from_euler_angles(0.05, -0.03, 0.4).into_inner();
        let weight = g * mass;
        let moment = |r: &Matrix3<f64>| (r * point_p).cross(&weight);
        // A tare: the weight plus a force across gravity (not a weight) and a moment of its own.
        let extra_force = Vector3::new(3.0, -1.0, 0.0);
        let extra_moment = Vector3::new(0.0, 0.0, 0.7);
        let f = weight + extra_force;
        let m = moment(&r0) + extra_moment;
        let tare = Wrench::new(f.x, f.y, f.z, m.x, m.y, m.z);
        let w = TareWeight::from_tare(&tare, &r0, &g, point_p.z);
        assert!(w.moment_change(&r0).norm() < 1e-12);
        for (a, b, c) in [(0.2, 0.0, 0.0), (0.0, -0.3, 0.1), (0.1, 0.1, -0.5)] {
            let r = Rotation3::from_euler_angles(a, b, c).into_inner();
            let expected = moment(&r) - moment(&r0);
            let got = w.moment_change(&r);
            // The force across gravity and the moment about it are not the weight's and stay
            // as tared; the weight's lever is recovered whole.
            assert!(
                (got - expected).norm() < 1e-9,
                "{a} {b} {c}: {got} against {expected}"
            );
        }
    }

    /// Without gravity, or with a tare with no share along it, nothing changes.
    #[test]
    fn a_tare_without_weight_changes_nothing() {
        let r = Rotation3::from_euler_angles(0.3, 0.2, 0.1).into_inner();
        let tare = Wrench::new(5.0, 0.0, 0.0, 1.0, 2.0, 0.0);
        let g = Vector3::new(0.0, 0.0, -9.81);
        assert_eq!(
            TareWeight::from_tare(&tare, &Matrix3::identity(), &g, 0.1).moment_change(&r),
            Vector3::zeros()
        );
        let tare = Wrench::new(0.0, 0.0, -50.0, 1.0, 2.0, 0.0);
        assert_eq!(
            TareWeight::from_tare(&tare, &Matrix3::identity(), &Vector3::zeros(), 0.1)
                .moment_change(&r),
            Vector3::zeros()
        );
    }
}
