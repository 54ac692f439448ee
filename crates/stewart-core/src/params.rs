//! Plain parameters of a platform, as read from a platform file (`presets/reference.toml`).
//!
//! These structs are data only; [`crate::Model::new`] validates them. Field names are the keys of
//! the TOML file, and errors name them with their dotted path (`legs.rod.mass`). All SI.

#[cfg(feature = "toml")]
use serde::Deserialize;

/// Where the six joints of one plate are, in that plate's frame (m).
///
/// Either `radius` with `angles_deg` (joints on a circle at height `z`), or `points` (six
/// explicit positions); giving both or neither is refused.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct JointLayout {
    /// Radius of the joint circle, m.
    pub radius: Option<f64>,
    /// Angle of each joint on the circle, degrees, about z from the frame's x axis.
    pub angles_deg: Option<[f64; 6]>,
    /// Height of the joint circle in the plate frame, m (default 0).
    pub z: Option<f64>,
    /// Explicit joint positions in the plate frame, m (instead of a circle).
    pub points: Option<[[f64; 3]; 6]>,
}

/// The base plate (frame B: at the base joint plane, z up).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct BaseParams {
    /// Lower (universal) joint centres b_i, frame B.
    pub joints: JointLayout,
}

/// The moving platform (frame P: at the platform joint plane).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct PlatformParams {
    /// Upper (spherical) joint centres a_i, frame P.
    pub joints: JointLayout,
    /// Mass of the platform with its payload, kg.
    pub mass: f64,
    /// Centre of mass, frame P, m (the paper's `pd`).
    pub com: [f64; 3],
    /// Principal moments of inertia about the CoM along P's axes, kg m^2.
    pub inertia: [f64; 3],
}

/// The home pose: position of P's origin in B (m) and ZXZ Euler angles (rad).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct HomeParams {
    /// Position of the platform origin in B, m.
    pub position: [f64; 3],
    /// ZXZ Euler angles (phi, theta, psi), rad.
    pub euler_zxz: [f64; 3],
}

/// Named frames (the `[frames]` section, optional): the work frame W on the bench and the tool
/// frame T on the platform, each a position and ZXZ angles (as `home`). Default: both the
/// identity (W = B, T = P).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct FramesParams {
    /// W in B: its origin (m) and ZXZ angles (rad).
    #[cfg_attr(feature = "toml", serde(default))]
    pub work: Option<HomeParams>,
    /// T in P: the tool point (m, in P) and ZXZ angles (rad).
    #[cfg_attr(feature = "toml", serde(default))]
    pub tool: Option<HomeParams>,
}

/// One of the two moving bodies of a leg.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct LegBodyParams {
    /// Mass, kg.
    pub mass: f64,
    /// Distance of the CoM from the body's own joint along the leg axis, m: from the upper joint
    /// for the rod (the paper's l_a), from the lower joint for the cylinder (l_b).
    pub com_from_joint: f64,
    /// Moments of inertia about the CoM (transverse, transverse, axial), kg m^2. The leg is
    /// modelled axisymmetric, so the two transverse values must be equal.
    pub inertia: [f64; 3],
}

/// The six identical legs (electric cylinders).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct LegParams {
    /// Shortest leg, joint centre to joint centre, m.
    pub min_length: f64,
    /// Longest leg, joint centre to joint centre, m.
    pub max_length: f64,
    /// The upper part (rod, m1), joined to the platform.
    pub rod: LegBodyParams,
    /// The lower part (cylinder with motor, m2), joined to the base.
    pub cylinder: LegBodyParams,
}

/// The servo drive of each leg: motor and ball screw (equations 21-28).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct ActuatorParams {
    /// Screw lead P, m per motor revolution.
    pub lead: f64,
    /// Screw efficiency eta, in (0, 1].
    pub efficiency: f64,
    /// Motor torque constant K_t, N m/A.
    pub torque_constant: f64,
    /// Back-EMF constant K_e, V s/rad.
    pub back_emf_constant: f64,
    /// Armature resistance R, ohm.
    pub resistance: f64,
    /// Armature inductance L, H.
    pub inductance: f64,
    /// Motor rotor inertia J_m, kg m^2.
    pub motor_inertia: f64,
    /// Screw (load side) inertia J_L, kg m^2.
    pub screw_inertia: f64,
    /// Coulomb friction along the leg, N.
    pub coulomb_friction: f64,
    /// Viscous friction along the leg, N s/m.
    pub viscous_friction: f64,
    /// Leg speed over which Coulomb friction changes sign (tanh), m/s; default 1e-3.
    #[cfg_attr(
        feature = "toml",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub friction_smoothing_velocity: Option<f64>,
    /// Breakaway friction above the Coulomb level at rest (the Stribeck effect), N: the
    /// friction law's Coulomb share is `F_c + F_st exp(-(v / v_st)^2)`; default 0 (none). At
    /// least `-coulomb_friction` (the breakaway level is not negative).
    #[cfg_attr(
        feature = "toml",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub stribeck_friction: Option<f64>,
    /// Stribeck velocity `v_st`, m/s (leg rate): where the breakaway excess has fallen to
    /// `1 / e`; default [`ActuatorParams::DEFAULT_STRIBECK_VELOCITY`]; 1e-5 to 10.
    #[cfg_attr(
        feature = "toml",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub stribeck_velocity: Option<f64>,
}

/// What the drives measure and how well.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct SensingParams {
    /// Standard deviation of the motor current noise, A.
    pub current_noise_std: f64,
    /// Resolution (quantum) of the measured current, A; 0 for none.
    pub current_resolution: f64,
    /// Encoder counts per motor revolution.
    pub encoder_counts_per_rev: u64,
}

/// Per-leg drive parameters identified on a machine (`stewart identify` writes them); they
/// replace the actuator section's friction for each leg and add a current offset and a
/// torque-constant factor per leg.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct CalibrationParams {
    /// Coulomb friction of each leg, N.
    pub coulomb_friction: [f64; 6],
    /// Viscous friction of each leg, N s/m.
    pub viscous_friction: [f64; 6],
    /// Offset of each measured motor current, A (subtracted from the measurement).
    pub current_offset: [f64; 6],
    /// Factor on the torque constant of each leg's motor.
    pub torque_constant_scale: [f64; 6],
    /// Breakaway friction above the Coulomb level at rest of each leg, N (the actuator
    /// section's `stribeck_friction` when absent).
    #[cfg_attr(
        feature = "toml",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub stribeck_friction: Option<[f64; 6]>,
    /// Stribeck velocity, m/s, common to the legs (the actuator section's when absent).
    #[cfg_attr(
        feature = "toml",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub stribeck_velocity: Option<f64>,
}

/// The machine's hard limits beyond the legs' strokes (the `[limits]` section, every field
/// optional: a limit not given is not checked). Used by the move and workspace checks
/// (`workspace`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct LimitParams {
    /// Largest angle of a leg from its direction at the home pose at the base's (universal)
    /// joint, rad, in the base frame (the joint's cone half-angle).
    #[cfg_attr(feature = "toml", serde(default))]
    pub base_joint_max_angle: Option<f64>,
    /// The same at the platform's (spherical) joint, rad, in the platform frame.
    #[cfg_attr(feature = "toml", serde(default))]
    pub platform_joint_max_angle: Option<f64>,
    /// Smallest distance between the axes of two legs (joint centre to joint centre segments),
    /// m: the legs' diameter, as capsules.
    #[cfg_attr(feature = "toml", serde(default))]
    pub leg_min_distance: Option<f64>,
    /// Largest leg speed, m/s (the motor's top speed times the lead).
    #[cfg_attr(feature = "toml", serde(default))]
    pub max_leg_speed: Option<f64>,
    /// Largest axial leg force, N (the drive's peak current through the screw).
    #[cfg_attr(feature = "toml", serde(default))]
    pub max_leg_force: Option<f64>,
    /// Largest condition number of the scaled Jacobian (`kinematics::condition_number`).
    #[cfg_attr(feature = "toml", serde(default))]
    pub max_condition: Option<f64>,
}

/// Every parameter of a platform: the content of one platform file.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(
    feature = "toml",
    derive(Deserialize, serde::Serialize),
    serde(deny_unknown_fields)
)]
pub struct ModelParams {
    /// Gravity in B, m/s^2; (0, 0, -9.81) for a base with z up.
    pub gravity: [f64; 3],
    /// The base plate.
    pub base: BaseParams,
    /// The moving platform.
    pub platform: PlatformParams,
    /// The home pose.
    pub home: HomeParams,
    /// The legs.
    pub legs: LegParams,
    /// The drives.
    pub actuator: ActuatorParams,
    /// The sensors.
    pub sensing: SensingParams,
    /// Identified per-leg drive parameters (optional).
    #[cfg_attr(feature = "toml", serde(default))]
    pub calibration: Option<CalibrationParams>,
    /// Named work and tool frames (optional).
    #[cfg_attr(
        feature = "toml",
        serde(default, skip_serializing_if = "FramesParams::is_empty")
    )]
    pub frames: FramesParams,
    /// The machine's hard limits beyond the strokes (optional).
    #[cfg_attr(
        feature = "toml",
        serde(default, skip_serializing_if = "LimitParams::is_empty")
    )]
    pub limits: LimitParams,
}

impl FramesParams {
    /// Whether neither frame is given.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }
}

impl LimitParams {
    /// Refuses a limit that is not finite and positive or out of its range, naming it.
    pub fn validate(&self) -> crate::error::Result<()> {
        use crate::error::Error;
        let l = self;
        for (field, v, hi) in [
            (
                "limits.base_joint_max_angle",
                l.base_joint_max_angle,
                core::f64::consts::PI,
            ),
            (
                "limits.platform_joint_max_angle",
                l.platform_joint_max_angle,
                core::f64::consts::PI,
            ),
            ("limits.leg_min_distance", l.leg_min_distance, 10.0),
            ("limits.max_leg_speed", l.max_leg_speed, 100.0),
            ("limits.max_leg_force", l.max_leg_force, 1e8),
            ("limits.max_condition", l.max_condition, 1e12),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0 && v <= hi) {
                    return Err(Error::InvalidParameter {
                        field,
                        value: v,
                        rule: "must be finite, > 0 and within its range (angles <= pi rad, distance <= 10 m, speed <= 100 m/s, force <= 1e8 N, condition <= 1e12)",
                    });
                }
            }
        }
        Ok(())
    }

    /// Whether no limit is given.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }
}

impl ActuatorParams {
    /// Default of [`ActuatorParams::friction_smoothing_velocity`], m/s.
    pub const DEFAULT_FRICTION_SMOOTHING_VELOCITY: f64 = 1e-3;
    /// Default of [`ActuatorParams::stribeck_velocity`], m/s.
    pub const DEFAULT_STRIBECK_VELOCITY: f64 = 0.01;
    /// The Stribeck velocities accepted, m/s (below, `1 / v_st` loses its precision).
    pub const STRIBECK_VELOCITY_RANGE_M_S: (f64, f64) = (1e-5, 10.0);
}
