//! Named frames (docs/frames.md): the base B, the platform P, the work frame W (a pose in B)
//! and the tool frame T (a pose in P), and the maps between a tool reference in W and the
//! platform's pose, twist and twist rate in B.
//!
//! A pose `(p, R)` maps a point from its frame to the parent: `x -> p + R x`; `A * B` is
//! `(p_A + R_A p_B, R_A R_B)`. The platform pose for a tool pose `X` given in W is
//! `P = W * X * T^-1`; back, `X = W^-1 * P * T`.

use crate::error::{Error, Result};
use crate::params::{FramesParams, HomeParams};
use crate::pose::{angular, linear, six, Pose, Twist, TwistRate};
use nalgebra::Vector3;

/// `a * b`: the pose `b` (given in `a`'s frame) in `a`'s parent.
pub fn compose(a: &Pose, b: &Pose) -> Pose {
    Pose::new(
        a.position_base + a.rotation * b.position_base,
        a.rotation * b.rotation,
    )
}

/// The inverse pose: `(-R^T p, R^T)`.
pub fn inverse(a: &Pose) -> Pose {
    let rt = a.rotation.inverse();
    Pose::new(-(rt * a.position_base), rt)
}

/// The work and tool frames of a platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frames {
    /// W in B.
    pub work_base: Pose,
    /// T in P (its origin is the tool point, m in P).
    pub tool_platform: Pose,
}

impl Default for Frames {
    /// W = B and T = P.
    fn default() -> Self {
        let identity = Pose::new(Vector3::zeros(), nalgebra::Rotation3::identity());
        Self {
            work_base: identity,
            tool_platform: identity,
        }
    }
}

fn pose_of(p: &HomeParams, field: &'static str) -> Result<Pose> {
    if let Some(&v) = p
        .position
        .iter()
        .chain(p.euler_zxz.iter())
        .find(|v| !v.is_finite())
    {
        return Err(Error::InvalidParameter {
            field,
            value: v,
            rule: "position and euler_zxz must be finite",
        });
    }
    Ok(Pose::from_euler_zxz(p.position, p.euler_zxz))
}

impl Frames {
    /// From the platform file's `[frames]` (either missing: the identity).
    pub fn from_params(p: &FramesParams) -> Result<Self> {
        let d = Self::default();
        Ok(Self {
            work_base: match &p.work {
                Some(w) => pose_of(w, "frames.work")?,
                None => d.work_base,
            },
            tool_platform: match &p.tool {
                Some(t) => pose_of(t, "frames.tool")?,
                None => d.tool_platform,
            },
        })
    }

    /// The platform's pose in B that puts the tool at `tool_in_work` (a pose in W).
    pub fn platform_pose(&self, tool_in_work: &Pose) -> Pose {
        compose(
            &compose(&self.work_base, tool_in_work),
            &inverse(&self.tool_platform),
        )
    }

    /// Where the tool is, in W, for the platform at `platform` (in B).
    pub fn tool_pose(&self, platform: &Pose) -> Pose {
        compose(
            &compose(&inverse(&self.work_base), platform),
            &self.tool_platform,
        )
    }

    /// The platform's twist (base frame, of its origin) for the tool's twist `tool_twist_work`
    /// (`[v; omega]` of the tool point, W's axes), the platform at `platform`.
    pub fn platform_twist(&self, platform: &Pose, tool_twist_work: &Twist) -> Twist {
        let rw = self.work_base.rotation;
        let omega = rw * angular(tool_twist_work);
        let r = platform.rotation * self.tool_platform.position_base;
        six(&(rw * linear(tool_twist_work) - omega.cross(&r)), &omega)
    }

    /// The platform's twist rate (base frame, of its origin) for the tool's twist rate (W's
    /// axes), `twist` the platform's twist ([`Self::platform_twist`]).
    pub fn platform_twist_rate(
        &self,
        platform: &Pose,
        twist: &Twist,
        tool_twist_rate_work: &TwistRate,
    ) -> TwistRate {
        let rw = self.work_base.rotation;
        let alpha = rw * angular(tool_twist_rate_work);
        let omega = angular(twist);
        let r = platform.rotation * self.tool_platform.position_base;
        six(
            &(rw * linear(tool_twist_rate_work) - alpha.cross(&r) - omega.cross(&omega.cross(&r))),
            &alpha,
        )
    }
}
