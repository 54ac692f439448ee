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

impl Frames {
    /// The frames a pose is given in: W if `work` (else B), T if `tool` (else P's origin and
    /// axes): the identity for what is not chosen.
    pub fn select(&self, work: bool, tool: bool) -> Self {
        let d = Self::default();
        Self {
            work_base: if work { self.work_base } else { d.work_base },
            tool_platform: if tool {
                self.tool_platform
            } else {
                d.tool_platform
            },
        }
    }

    /// The platform's pose, twist and twist rate (B, of its origin) for the tool's `tool_in_work`
    /// (a pose in W), twist and twist rate (of the tool point, W's axes): the three maps at once.
    pub fn platform_motion(
        &self,
        tool_in_work: &Pose,
        tool_twist_work: &Twist,
        tool_twist_rate_work: &TwistRate,
    ) -> (Pose, Twist, TwistRate) {
        let pose = self.platform_pose(tool_in_work);
        let twist = self.platform_twist(&pose, tool_twist_work);
        let rate = self.platform_twist_rate(&pose, &twist, tool_twist_rate_work);
        (pose, twist, rate)
    }
}

/// The frames a reference is given in, bound once to a platform: the frames chosen
/// ([`Frames::select`]) and where the platform's home puts the tool in them (the axes a
/// reference leaves out hold it there), so a reference sample maps without recomputing it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceFrames {
    /// The chosen frames (W or B, T or P).
    pub frames: Frames,
    /// The tool's pose at the platform's home, in the chosen frame: position m, ZXZ angles
    /// rad (the axes of a scenario's reference).
    pub home_axes: [f64; 6],
}

impl ReferenceFrames {
    /// `frames` chosen by `work` and `tool`, with the platform's `home` (in B).
    pub fn new(frames: &Frames, work: bool, tool: bool, home: &Pose) -> Self {
        let frames = frames.select(work, tool);
        let h = frames.tool_pose(home);
        let e = crate::orientation::euler_zxz_from_rotation(&h.rotation);
        let p = h.position_base;
        Self {
            frames,
            home_axes: [p.x, p.y, p.z, e[0], e[1], e[2]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_home_axes_put_the_platform_at_home() {
        let f = Frames {
            work_base: Pose::from_euler_zxz([0.2, -0.1, 0.05], [0.3, 0.2, -0.4]),
            tool_platform: Pose::from_euler_zxz([0.02, 0.0, 0.3], [0.1, 0.15, 0.0]),
        };
        let home = Pose::from_euler_zxz([0.0, 0.01, 1.5], [0.05, 0.1, -0.05]);
        for (work, tool) in [(true, true), (true, false), (false, true)] {
            let rf = ReferenceFrames::new(&f, work, tool, &home);
            let h = rf.home_axes;
            let at = Pose::from_euler_zxz([h[0], h[1], h[2]], [h[3], h[4], h[5]]);
            let (p, twist, rate) =
                rf.frames
                    .platform_motion(&at, &Twist::zeros(), &TwistRate::zeros());
            assert!((p.position_base - home.position_base).norm() < 1e-12);
            assert!((p.rotation.matrix() - home.rotation.matrix()).abs().max() < 1e-12);
            assert_eq!((twist, rate), (Twist::zeros(), TwistRate::zeros()));
            // What is not chosen is the identity.
            let d = Frames::default();
            assert_eq!(rf.frames.work_base == d.work_base, !work);
            assert_eq!(rf.frames.tool_platform == d.tool_platform, !tool);
        }
    }
}
