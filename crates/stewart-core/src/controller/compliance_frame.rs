//! Where the platform complies: the compliance centre, the axes of the impedance, and the axes
//! that comply at all.
//!
//! The admittance (equation 38) acts on a six-vector offset `e = [d; phi]` of the compliance
//! centre `c` (a point fixed in the platform, m in the platform frame P): `d` its displacement
//! (m) and `phi` a rotation vector (rad) about it, both in the compliance axes: the base
//! frame's, the work frame's (fixed in B), or the platform's at the reference pose (tool axes,
//! which turn with the reference).
//! Its input is the estimated wrench moved to the centre and turned into those axes: the force
//! unchanged, the moment about the centre `M_c = M_o - (R c) x F` (the moment of the force about
//! the centre, not the origin). So M, C and K are the impedance at the centre: a pure moment
//! turns the platform about the centre and leaves the centre in place, and a force through the
//! centre moves it without turning. An axis that is not selected has no input: it is held
//! stiff (position control) whatever force acts on it.
//!
//! With the centre at the origin and base axes (the defaults) every map is the identity, and
//! the controller is the paper's.

use crate::error::{Error, Result};
use crate::orientation::rotation_exp;
use crate::pose::{angular, linear, six, Pose, Twist, TwistRate, Wrench};
use nalgebra::{Matrix3, Vector3};

/// The axes the impedance's six components are in.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ComplianceAxes {
    /// The base frame's axes (the paper's).
    #[default]
    Base,
    /// The work frame W's axes: the rotation from W's axes to B's (the platform file's
    /// `[frames] work`; fixed, they do not turn with the platform).
    Work(Matrix3<f64>),
    /// The platform's axes at the reference pose (tool axes: they turn with the reference).
    Platform,
}

/// Settings: the centre, the axes, the selected axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComplianceFrame {
    /// The compliance centre, m, in the platform frame P (a tool tip, say).
    pub center_platform_m: [f64; 3],
    /// The axes of the impedance.
    pub axes: ComplianceAxes,
    /// Which of `[x, y, z, rx, ry, rz]` (in the compliance axes, about the centre) comply; the
    /// others are held stiff.
    pub selected: [bool; 6],
}

impl Default for ComplianceFrame {
    /// The paper's: the platform origin, base axes, every axis compliant.
    fn default() -> Self {
        Self {
            center_platform_m: [0.0; 3],
            axes: ComplianceAxes::Base,
            selected: [true; 6],
        }
    }
}

impl ComplianceFrame {
    /// Refuses a centre that is not finite or farther than 100 m from the origin, and work
    /// axes that are not a rotation (orthonormal to 1e-9, determinant 1).
    pub fn validate(&self) -> Result<()> {
        if let ComplianceAxes::Work(w) = self.axes {
            let err = (w.transpose() * w - Matrix3::identity()).abs().max();
            if !(err <= 1e-9 && w.determinant() > 0.0) {
                return Err(Error::InvalidParameter {
                    field: "impedance.frame",
                    value: err,
                    rule: "the work axes must be a rotation (the platform file's frames.work)",
                });
            }
        }
        if let Some(&v) = self
            .center_platform_m
            .iter()
            .find(|v| !(v.is_finite() && v.abs() <= 100.0))
        {
            return Err(Error::InvalidParameter {
                field: "impedance.center",
                value: v,
                rule: "must be finite, within 100 m of the platform origin",
            });
        }
        Ok(())
    }

    fn center(&self) -> Vector3<f64> {
        Vector3::from(self.center_platform_m)
    }

    /// The rotation from the compliance axes to the base's at the reference pose.
    fn axes_base(&self, pose_ref: &Pose) -> Matrix3<f64> {
        match self.axes {
            ComplianceAxes::Base => Matrix3::identity(),
            ComplianceAxes::Work(w) => w,
            ComplianceAxes::Platform => *pose_ref.rotation.matrix(),
        }
    }

    /// The wrench `wrench_base` (N, N m; base frame, about the platform origin, the platform
    /// at `pose`) as the impedance sees it: about the centre, in the compliance axes at
    /// `pose_ref`, the axes not selected zeroed.
    pub fn wrench_at_center(&self, wrench_base: &Wrench, pose: &Pose, pose_ref: &Pose) -> Wrench {
        let f = linear(wrench_base);
        let r = pose.rotation * self.center();
        let m = angular(wrench_base) - r.cross(&f);
        let a = self.axes_base(pose_ref).transpose();
        let mut w = six(&(a * f), &(a * m));
        for k in 0..6 {
            if !self.selected[k] {
                w[k] = 0.0;
            }
        }
        w
    }

    /// A bound on the standard deviation of [`Self::wrench_at_center`] from the deviations
    /// `sigma_base` of the wrench about the origin (N, N m): each component's deviation is at
    /// most the sum of the magnitudes of its terms (exact for the identity maps).
    pub fn sigma_at_center(&self, sigma_base: &Wrench, pose: &Pose, pose_ref: &Pose) -> Wrench {
        let sf = linear(sigma_base);
        let r = pose.rotation * self.center();
        // |(r x f)_k| <= sum_j |[r]x_kj| sigma_j.
        let cross = Vector3::new(
            r.z.abs() * sf.y + r.y.abs() * sf.z,
            r.z.abs() * sf.x + r.x.abs() * sf.z,
            r.y.abs() * sf.x + r.x.abs() * sf.y,
        );
        let sm = angular(sigma_base) + cross;
        let a = self.axes_base(pose_ref).transpose().abs();
        six(&(a * sf), &(a * sm))
    }

    /// The platform's pose when the centre is offset by `e = [d; phi]` (m, rad; compliance
    /// axes) from where the reference pose puts it.
    pub fn pose(&self, pose_ref: &Pose, e: &[f64; 6]) -> Pose {
        let a = self.axes_base(pose_ref);
        let d = a * Vector3::new(e[0], e[1], e[2]);
        let phi = a * Vector3::new(e[3], e[4], e[5]);
        let c = self.center();
        let rotation = rotation_exp(&phi) * pose_ref.rotation;
        let center_base = pose_ref.position_base + pose_ref.rotation * c + d;
        Pose::new(center_base - rotation * c, rotation)
    }

    /// The compliant pose's twist (base frame, of the platform origin) from the reference's and
    /// the offset's rate `e_dot` (m/s, rad/s; compliance axes), the platform at `pose` (the
    /// compliant pose). With platform axes the turning of the axes with the reference is left
    /// out (a feedforward term of order omega_ref * e).
    pub fn twist(
        &self,
        pose_ref: &Pose,
        pose: &Pose,
        twist_ref: &Twist,
        e_dot: &[f64; 6],
    ) -> Twist {
        let a = self.axes_base(pose_ref);
        let c = self.center();
        let omega_ref = angular(twist_ref);
        let v_center = linear(twist_ref)
            + omega_ref.cross(&(pose_ref.rotation * c))
            + a * Vector3::new(e_dot[0], e_dot[1], e_dot[2]);
        let omega = omega_ref + a * Vector3::new(e_dot[3], e_dot[4], e_dot[5]);
        six(&(v_center - omega.cross(&(pose.rotation * c))), &omega)
    }

    /// The compliant pose's twist rate (base frame, of the platform origin) from the
    /// reference's and the offset's second derivative `e_ddot` (compliance axes); `twist` is
    /// the compliant twist ([`Self::twist`]). The same terms left out as there.
    pub fn twist_rate(
        &self,
        pose_ref: &Pose,
        pose: &Pose,
        twist_ref: &Twist,
        twist_rate_ref: &TwistRate,
        twist: &Twist,
        e_ddot: &[f64; 6],
    ) -> TwistRate {
        let a = self.axes_base(pose_ref);
        let c = self.center();
        let (omega_ref, alpha_ref) = (angular(twist_ref), angular(twist_rate_ref));
        let r_ref = pose_ref.rotation * c;
        let a_center = linear(twist_rate_ref)
            + alpha_ref.cross(&r_ref)
            + omega_ref.cross(&omega_ref.cross(&r_ref))
            + a * Vector3::new(e_ddot[0], e_ddot[1], e_ddot[2]);
        let omega = angular(twist);
        let alpha = alpha_ref + a * Vector3::new(e_ddot[3], e_ddot[4], e_ddot[5]);
        let r = pose.rotation * c;
        six(
            &(a_center - alpha.cross(&r) - omega.cross(&omega.cross(&r))),
            &alpha,
        )
    }
}
