//! The validated, immutable model of a platform, built once from [`ModelParams`].

use crate::data::Data;
use crate::error::{Error, Result};
use crate::kinematics::{condition_number, update_position};
use crate::params::{ActuatorParams, JointLayout, LegBodyParams, ModelParams};
use crate::pose::Pose;
use nalgebra::{Matrix3, Vector3};

/// Condition number of the scaled leg Jacobian above which a home pose is refused.
pub const HOME_CONDITION_LIMIT: f64 = 1e4;

/// Mass properties of one leg body, ready for the dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegBody {
    /// Mass, kg.
    pub mass_kg: f64,
    /// CoM distance from the body's own joint along the leg, m.
    pub com_from_joint_m: f64,
    /// Transverse moment of inertia about the CoM, kg m^2.
    pub inertia_transverse: f64,
    /// Axial moment of inertia about the CoM, kg m^2 (no effect on the dynamics of a leg that
    /// does not spin about its axis; kept for energy and exports).
    pub inertia_axial: f64,
}

/// The drive of one leg as the model knows it (actuator section, or the calibration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegDrive {
    /// Coulomb friction, N.
    pub coulomb_n: f64,
    /// Viscous friction, N s/m.
    pub viscous_n_s_m: f64,
    /// Breakaway friction above the Coulomb level at rest (Stribeck), N.
    pub stribeck_n: f64,
    /// Offset of the measured current, A.
    pub current_offset_a: f64,
    /// Axial force per ampere, N/A (`2 pi eta K_t / P` times the leg's torque-constant factor).
    pub force_per_amp_n_a: f64,
}

/// A platform's model: parameters validated and derived constants precomputed.
///
/// Immutable; per-sample work goes into a [`Data`] built from it (`model.data()`).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// The parameters it was built from.
    pub params: ModelParams,
    /// Gravity in B, m/s^2.
    pub gravity_base: Vector3<f64>,
    /// Lower joint centres b_i in B, m.
    pub base_joints_base: [Vector3<f64>; 6],
    /// Upper joint centres a_i in P, m.
    pub platform_joints_platform: [Vector3<f64>; 6],
    /// Platform mass, kg.
    pub platform_mass_kg: f64,
    /// Platform CoM in P, m.
    pub platform_com_platform: Vector3<f64>,
    /// Platform inertia about its CoM in P's axes, kg m^2.
    pub platform_inertia_platform: Matrix3<f64>,
    /// The rod (upper body) of every leg.
    pub rod: LegBody,
    /// The cylinder (lower body) of every leg.
    pub cylinder: LegBody,
    /// Shortest leg, m.
    pub min_length_m: f64,
    /// Longest leg, m.
    pub max_length_m: f64,
    /// Length that scales the rotational columns of the Jacobian for its condition number: the
    /// mean radius of the platform joints, m.
    pub characteristic_length_m: f64,
    /// The home pose.
    pub home: Pose,
    /// Each leg's drive: friction, current offset, force per ampere.
    pub leg_drives: [LegDrive; 6],
    /// The friction's smoothing velocity `v_s`, m/s (`actuator.friction_smoothing_velocity` or its default).
    pub smoothing_velocity_m_s: f64,
    /// One over the Stribeck velocity `v_st`, s/m (calibration, actuator section or default).
    pub inv_stribeck_velocity_s_m: f64,
    /// Whether any leg has a Stribeck term (`stribeck_n != 0`).
    pub has_stribeck: bool,
}

fn finite(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            field,
            value,
            rule: "must be finite",
        })
    }
}

fn positive(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            field,
            value,
            rule: "must be finite and > 0",
        })
    }
}

fn non_negative(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            field,
            value,
            rule: "must be finite and >= 0",
        })
    }
}

fn in_range(field: &'static str, value: f64, lo: f64, hi: f64, rule: &'static str) -> Result<f64> {
    if value.is_finite() && value > lo && value <= hi {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { field, value, rule })
    }
}

fn joints(
    layout: &JointLayout,
    points_field: &'static str,
    radius_field: &'static str,
    angles_field: &'static str,
    z_field: &'static str,
) -> Result<[Vector3<f64>; 6]> {
    let mut out = [Vector3::zeros(); 6];
    match (layout.points, layout.radius, layout.angles_deg) {
        (Some(points), None, None) => {
            if layout.z.is_some() {
                return Err(Error::InvalidParameter {
                    field: z_field,
                    value: layout.z.unwrap_or(f64::NAN),
                    rule: "only with `radius` and `angles_deg`, not with `points`",
                });
            }
            for (o, p) in out.iter_mut().zip(points.iter()) {
                for &c in p {
                    finite(points_field, c)?;
                }
                *o = Vector3::from(*p);
            }
        }
        (None, Some(radius), Some(angles)) => {
            let radius = positive(radius_field, radius)?;
            let z = finite(z_field, layout.z.unwrap_or(0.0))?;
            for (o, &a) in out.iter_mut().zip(angles.iter()) {
                let a = finite(angles_field, a)?.to_radians();
                *o = Vector3::new(radius * libm::cos(a), radius * libm::sin(a), z);
            }
        }
        _ => {
            return Err(Error::InvalidParameter {
                field: points_field,
                value: f64::NAN,
                rule: "give either `points` or both `radius` and `angles_deg`",
            })
        }
    }
    for i in 0..6 {
        for j in (i + 1)..6 {
            if (out[i] - out[j]).norm() < 1e-6 {
                return Err(Error::InvalidLegParameter {
                    field: points_field,
                    leg: j + 1,
                    rule: "joint coincides (within 1e-6 m) with the joint of an earlier leg",
                });
            }
        }
    }
    Ok(out)
}

fn leg_body(p: &LegBodyParams, fields: [&'static str; 3]) -> Result<LegBody> {
    let mass_kg = positive(fields[0], p.mass)?;
    let com = non_negative(fields[1], p.com_from_joint)?;
    let it = positive(fields[2], p.inertia[0])?;
    positive(fields[2], p.inertia[1])?;
    let ia = positive(fields[2], p.inertia[2])?;
    if (p.inertia[0] - p.inertia[1]).abs() > 1e-9 * it {
        return Err(Error::InvalidParameter {
            field: fields[2],
            value: p.inertia[1],
            rule: "the two transverse moments must be equal (legs are modelled axisymmetric)",
        });
    }
    if ia > 2.0 * it * (1.0 + 1e-12) {
        return Err(Error::InvalidParameter {
            field: fields[2],
            value: ia,
            rule: "axial moment must not exceed twice the transverse moment (triangle inequality)",
        });
    }
    Ok(LegBody {
        mass_kg,
        com_from_joint_m: com,
        inertia_transverse: it,
        inertia_axial: ia,
    })
}

fn check_actuator(a: &ActuatorParams) -> Result<()> {
    in_range(
        "actuator.lead",
        a.lead,
        0.0,
        1.0,
        "must be in (0, 1] m per revolution",
    )?;
    in_range(
        "actuator.efficiency",
        a.efficiency,
        0.0,
        1.0,
        "must be in (0, 1]",
    )?;
    positive("actuator.torque_constant", a.torque_constant)?;
    positive("actuator.back_emf_constant", a.back_emf_constant)?;
    positive("actuator.resistance", a.resistance)?;
    positive("actuator.inductance", a.inductance)?;
    positive("actuator.motor_inertia", a.motor_inertia)?;
    non_negative("actuator.screw_inertia", a.screw_inertia)?;
    non_negative("actuator.coulomb_friction", a.coulomb_friction)?;
    non_negative("actuator.viscous_friction", a.viscous_friction)?;
    if let Some(v) = a.friction_smoothing_velocity {
        positive("actuator.friction_smoothing_velocity", v)?;
    }
    if let Some(s) = a.stribeck_friction {
        check_stribeck_friction("actuator.stribeck_friction", s, a.coulomb_friction)?;
    }
    if let Some(v) = a.stribeck_velocity {
        check_stribeck_velocity("actuator.stribeck_velocity", v)?;
    }
    Ok(())
}

/// Whether `value` (N) is a Stribeck friction on a Coulomb level `coulomb_n` (N): finite, at
/// most 1e8 N, and the breakaway `coulomb_n + value` not negative.
fn stribeck_friction_ok(value: f64, coulomb_n: f64) -> bool {
    value.is_finite() && coulomb_n + value >= 0.0 && value <= 1e8
}

fn check_stribeck_friction(field: &'static str, value: f64, coulomb_n: f64) -> Result<f64> {
    if stribeck_friction_ok(value, coulomb_n) {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            field,
            value,
            rule: "must be finite, at most 1e8 N and at least -coulomb_friction (the breakaway friction coulomb + stribeck is not negative)",
        })
    }
}

/// `value` if it is a Stribeck velocity (m/s, [`ActuatorParams::STRIBECK_VELOCITY_RANGE_M_S`]),
/// else the error naming `field`.
pub(crate) fn check_stribeck_velocity(field: &'static str, value: f64) -> Result<f64> {
    let (lo, hi) = ActuatorParams::STRIBECK_VELOCITY_RANGE_M_S;
    if (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            field,
            value,
            rule: "must be within 1e-5 ..= 10 m/s",
        })
    }
}

/// The Stribeck term's shape `exp(-(v / v_st)^2)` at rate `v_m_s` (m/s), `inv_vst_s_m = 1 / v_st`
/// (s/m): 1 at rest. The one place the shape is written ([`Model::stribeck_shape`], the
/// momentum observers' interval mean, the plants).
#[inline]
pub fn stribeck_shape(v_m_s: f64, inv_vst_s_m: f64) -> f64 {
    let x = v_m_s * inv_vst_s_m;
    libm::exp(-x * x)
}

impl Model {
    /// Validates the parameters and builds the model.
    ///
    /// Refuses, naming the field, the value and the rule: non-finite values, non-positive masses
    /// and inertias, inertias that break the triangle inequality, unequal transverse leg
    /// inertias, lead outside (0, 1] m, efficiency outside (0, 1], `min_length >= max_length`,
    /// coincident joints, and a home pose whose legs are outside the limits or whose Jacobian is
    /// singular (condition number above [`HOME_CONDITION_LIMIT`]).
    pub fn new(params: ModelParams) -> Result<Self> {
        let p = &params;
        for &g in &p.gravity {
            finite("gravity", g)?;
        }
        let base_joints_base = joints(
            &p.base.joints,
            "base.joints.points",
            "base.joints.radius",
            "base.joints.angles_deg",
            "base.joints.z",
        )?;
        let platform_joints_platform = joints(
            &p.platform.joints,
            "platform.joints.points",
            "platform.joints.radius",
            "platform.joints.angles_deg",
            "platform.joints.z",
        )?;
        let platform_mass_kg = positive("platform.mass", p.platform.mass)?;
        for &c in &p.platform.com {
            finite("platform.com", c)?;
        }
        for &i in &p.platform.inertia {
            positive("platform.inertia", i)?;
        }
        let [ixx, iyy, izz] = p.platform.inertia;
        let tol = 1e-12 * (ixx + iyy + izz);
        if ixx + iyy + tol < izz || iyy + izz + tol < ixx || izz + ixx + tol < iyy {
            return Err(Error::InvalidParameter {
                field: "platform.inertia",
                value: ixx.max(iyy).max(izz),
                rule: "principal moments must satisfy the triangle inequality",
            });
        }
        let min_length_m = positive("legs.min_length", p.legs.min_length)?;
        let max_length_m = positive("legs.max_length", p.legs.max_length)?;
        if min_length_m >= max_length_m {
            return Err(Error::InvalidParameter {
                field: "legs.min_length",
                value: min_length_m,
                rule: "must be below legs.max_length",
            });
        }
        let rod = leg_body(
            &p.legs.rod,
            [
                "legs.rod.mass",
                "legs.rod.com_from_joint",
                "legs.rod.inertia",
            ],
        )?;
        let cylinder = leg_body(
            &p.legs.cylinder,
            [
                "legs.cylinder.mass",
                "legs.cylinder.com_from_joint",
                "legs.cylinder.inertia",
            ],
        )?;
        check_actuator(&p.actuator)?;
        non_negative("sensing.current_noise_std", p.sensing.current_noise_std)?;
        non_negative("sensing.current_resolution", p.sensing.current_resolution)?;
        if p.sensing.encoder_counts_per_rev == 0 {
            return Err(Error::InvalidParameter {
                field: "sensing.encoder_counts_per_rev",
                value: 0.0,
                rule: "must be >= 1",
            });
        }
        for &c in &p.home.position {
            finite("home.position", c)?;
        }
        for &c in &p.home.euler_zxz {
            finite("home.euler_zxz", c)?;
        }
        let characteristic_length_m = platform_joints_platform
            .iter()
            .map(|a| a.norm())
            .sum::<f64>()
            / 6.0;
        if !(characteristic_length_m > 1e-6) {
            return Err(Error::InvalidParameter {
                field: "platform.joints.points",
                value: characteristic_length_m,
                rule: "platform joints must not all lie at the origin",
            });
        }
        crate::frames::Frames::from_params(&p.frames)?;
        p.limits.validate()?;
        let a = &p.actuator;
        let fpa = crate::actuator::force_per_amp(a);
        let stribeck_n = a.stribeck_friction.unwrap_or(0.0);
        let mut stribeck_velocity = a
            .stribeck_velocity
            .unwrap_or(ActuatorParams::DEFAULT_STRIBECK_VELOCITY);
        let mut leg_drives = [LegDrive {
            coulomb_n: a.coulomb_friction,
            viscous_n_s_m: a.viscous_friction,
            stribeck_n,
            current_offset_a: 0.0,
            force_per_amp_n_a: fpa,
        }; 6];
        if let Some(c) = &p.calibration {
            #[allow(clippy::needless_range_loop)]
            for i in 0..6 {
                let leg = i + 1;
                // Each value with its own rule, and the value named (a negative friction was
                // "must be finite (friction >= 0, ...)", without the value: a hostile review).
                let check = |field: &'static str, value: f64, ok: bool, rule: &'static str| {
                    if ok && value.is_finite() {
                        Ok(())
                    } else {
                        Err(Error::InvalidLegValue {
                            field,
                            leg,
                            value,
                            rule,
                        })
                    }
                };
                check(
                    "calibration.coulomb_friction",
                    c.coulomb_friction[i],
                    c.coulomb_friction[i] >= 0.0,
                    "must be finite and >= 0 N (friction along the leg)",
                )?;
                check(
                    "calibration.viscous_friction",
                    c.viscous_friction[i],
                    c.viscous_friction[i] >= 0.0,
                    "must be finite and >= 0 N s/m (friction along the leg)",
                )?;
                check(
                    "calibration.current_offset",
                    c.current_offset[i],
                    c.current_offset[i].abs() <= 100.0,
                    "must be finite and within +-100 A",
                )?;
                let s = c.torque_constant_scale[i];
                check(
                    "calibration.torque_constant_scale",
                    s,
                    s > 0.5 && s < 2.0,
                    "must be finite and in (0.5, 2): a factor on actuator.torque_constant",
                )?;
                let leg_stribeck = match c.stribeck_friction {
                    Some(st) => {
                        check(
                            "calibration.stribeck_friction",
                            st[i],
                            stribeck_friction_ok(st[i], c.coulomb_friction[i]),
                            "must be finite, at most 1e8 N and at least -coulomb_friction of the leg (the breakaway friction is not negative)",
                        )?;
                        st[i]
                    }
                    None => stribeck_n,
                };
                leg_drives[i] = LegDrive {
                    coulomb_n: c.coulomb_friction[i],
                    viscous_n_s_m: c.viscous_friction[i],
                    stribeck_n: leg_stribeck,
                    current_offset_a: c.current_offset[i],
                    force_per_amp_n_a: fpa * s,
                };
            }
        }
        if let Some(v) = p.calibration.as_ref().and_then(|c| c.stribeck_velocity) {
            stribeck_velocity = check_stribeck_velocity("calibration.stribeck_velocity", v)?;
        }
        let smoothing = a
            .friction_smoothing_velocity
            .unwrap_or(ActuatorParams::DEFAULT_FRICTION_SMOOTHING_VELOCITY);
        let model = Model {
            leg_drives,
            smoothing_velocity_m_s: smoothing,
            inv_stribeck_velocity_s_m: 1.0 / stribeck_velocity,
            has_stribeck: leg_drives.iter().any(|d| d.stribeck_n != 0.0),
            gravity_base: Vector3::from(p.gravity),
            base_joints_base,
            platform_joints_platform,
            platform_mass_kg,
            platform_com_platform: Vector3::from(p.platform.com),
            platform_inertia_platform: Matrix3::from_diagonal(&Vector3::from(p.platform.inertia)),
            rod,
            cylinder,
            min_length_m,
            max_length_m,
            characteristic_length_m,
            home: Pose::from_euler_zxz(p.home.position, p.home.euler_zxz),
            params,
        };
        let mut data = model.data();
        update_position(&model, &mut data, &model.home);
        for (i, &l) in data.leg_lengths_m.iter().enumerate() {
            if !(l >= model.min_length_m && l <= model.max_length_m) {
                return Err(Error::InvalidLegParameter {
                    field: "home",
                    leg: i + 1,
                    rule: "home pose puts this leg outside [legs.min_length, legs.max_length]",
                });
            }
        }
        let cond = condition_number(&model, &data);
        if !(cond <= HOME_CONDITION_LIMIT) {
            return Err(Error::InvalidParameter {
                field: "home",
                value: cond,
                rule: "home pose is singular: Jacobian condition number above 1e4",
            });
        }
        Ok(model)
    }

    /// A fresh workspace for this model.
    pub fn data(&self) -> Data {
        Data::new()
    }

    /// The actuator parameters.
    pub fn actuator(&self) -> &ActuatorParams {
        &self.params.actuator
    }

    /// Friction force along leg `i` (N) at leg rate `v` (m/s), opposing the motion: Coulomb
    /// plus viscous (the friction of equation 28, the paper's refs. 24-26),
    /// `(F_c,i + F_st,i exp(-(v / v_st)^2)) tanh(v / v_s) + b_i v`, with the leg's own
    /// coefficients (calibration, or the actuator section), the smooth zero crossing of width
    /// `v_s = actuator.friction_smoothing_velocity` and, beyond the paper, a Stribeck rise of
    /// `F_st,i` at rest falling off over the Stribeck velocity `v_st` (`stribeck_friction`,
    /// `stribeck_velocity`; none unless the platform file gives one: the paper's law).
    #[inline]
    pub fn leg_friction_force(&self, i: usize, v: f64) -> f64 {
        let d = &self.leg_drives[i];
        self.leg_coulomb_level_n(i, v) * libm::tanh(v / self.smoothing_velocity_m_s)
            + d.viscous_n_s_m * v
    }

    /// The Coulomb share's level of leg `i`'s friction at leg rate `v` (m/s), N:
    /// `F_c,i + F_st,i exp(-(v / v_st)^2)` ([`Self::leg_friction_force`]; `F_c,i` without a
    /// Stribeck term).
    #[inline]
    pub fn leg_coulomb_level_n(&self, i: usize, v: f64) -> f64 {
        let d = &self.leg_drives[i];
        if d.stribeck_n == 0.0 {
            d.coulomb_n
        } else {
            d.coulomb_n + d.stribeck_n * self.stribeck_shape(v)
        }
    }

    /// The Stribeck term's shape `exp(-(v / v_st)^2)` at leg rate `v` (m/s): 1 at rest.
    #[inline]
    pub fn stribeck_shape(&self, v: f64) -> f64 {
        stribeck_shape(v, self.inv_stribeck_velocity_s_m)
    }

    /// Measured current (A) of leg `i` expected for an axial force (N, from the inverse
    /// dynamics) at a leg rate (m/s) and acceleration (m/s^2), through the drive's inertia and
    /// friction: the joint-space model of equation (28) per leg, through equations (22) and (30)
    /// corrected, `i = o_i + (F + m_r l_ddot + F_f,i(l_dot)) / k_i` with the leg's friction
    /// [`Self::leg_friction_force`], force per ampere `k_i` (`2 pi eta K_t / P` times the leg's
    /// torque-constant factor) and current offset `o_i`.
    #[inline]
    pub fn leg_motor_current(&self, i: usize, leg_force_n: f64, v: f64, a: f64) -> f64 {
        let d = &self.leg_drives[i];
        let m_r = crate::actuator::reflected_inertia_kg(&self.params.actuator);
        d.current_offset_a
            + (leg_force_n + m_r * a + self.leg_friction_force(i, v)) / d.force_per_amp_n_a
    }
}
