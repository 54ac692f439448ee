//! A closed-loop scenario: reference trajectory, external wrench profile, contact walls,
//! impedance, estimator, plant and mismatch. Read from JSON (the Python front end turns the
//! scenario TOML into it, with file references resolved and CSV trajectories loaded).

use super::drive::DriveParams;
use crate::controller::adaptation::AdaptationParams;
use crate::controller::admittance::ImpedanceParams;
use crate::controller::gate::GateParams;
use crate::controller::observer::{Method, ObserverParams};
use crate::controller::ControllerParams;
use crate::error::{Error, Result};
use crate::forward_kinematics::FkSettings;
use crate::orientation::{angular_velocity_from_euler_zxz_rates, rotation_from_euler_zxz};
use crate::params::ModelParams;
use crate::pose::{six, Pose, Twist, TwistRate, Wrench};
use nalgebra::Vector3;
use serde::Deserialize;

/// One axis of the reference trajectory.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum AxisReference {
    /// A constant value (m or rad).
    Constant {
        /// The value.
        value: f64,
    },
    /// `offset + amplitude sin(2 pi frequency_hz t + phase)`.
    Sine {
        /// Offset (m or rad).
        offset: f64,
        /// Amplitude (m or rad).
        amplitude: f64,
        /// Frequency, Hz.
        frequency_hz: f64,
        /// Phase, rad.
        #[serde(default)]
        phase: f64,
    },
    /// Piecewise linear through `[time, value]` points (s, m or rad), held outside them.
    Ramps {
        /// Points in increasing time.
        points: Vec<[f64; 2]>,
    },
}

impl AxisReference {
    /// Value, rate and second rate at t.
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        match self {
            Self::Constant { value } => (*value, 0.0, 0.0),
            Self::Sine {
                offset,
                amplitude,
                frequency_hz,
                phase,
            } => {
                let w = core::f64::consts::TAU * frequency_hz;
                let (s, c) = libm::sincos(w * t + phase);
                (
                    offset + amplitude * s,
                    amplitude * w * c,
                    -amplitude * w * w * s,
                )
            }
            Self::Ramps { points } => piecewise(points, t),
        }
    }
}

fn piecewise(points: &[[f64; 2]], t: f64) -> (f64, f64, f64) {
    let first = points[0];
    let last = points[points.len() - 1];
    if t <= first[0] {
        return (first[1], 0.0, 0.0);
    }
    if t >= last[0] {
        return (last[1], 0.0, 0.0);
    }
    let k = points.partition_point(|p| p[0] <= t).max(1);
    let (a, b) = (points[k - 1], points[k]);
    let slope = (b[1] - a[1]) / (b[0] - a[0]);
    (a[1] + slope * (t - a[0]), slope, 0.0)
}

/// The reference pose trajectory: six axes (x, y, z in m; ZXZ phi, theta, psi in rad), or
/// samples `[t, x, y, z, phi, theta, psi]` interpolated linearly (from a CSV file).
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// x of the platform origin, m (default: home).
    pub x: Option<AxisReference>,
    /// y, m.
    pub y: Option<AxisReference>,
    /// z, m.
    pub z: Option<AxisReference>,
    /// ZXZ phi, rad.
    pub phi: Option<AxisReference>,
    /// ZXZ theta, rad.
    pub theta: Option<AxisReference>,
    /// ZXZ psi, rad.
    pub psi: Option<AxisReference>,
    /// Samples `[t, x, y, z, phi, theta, psi]` (instead of the axes).
    pub samples: Option<Vec<[f64; 7]>>,
}

/// A segment of the external wrench profile: `value` from `start` to `end`, ramped in and out
/// over `ramp` seconds (0: a step). Segments add up.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WrenchSegment {
    /// Start, s.
    pub start: f64,
    /// End, s.
    pub end: f64,
    /// Wrench `[fx, fy, fz, mx, my, mz]`, N and N m, base frame, about the platform origin.
    pub value: [f64; 6],
    /// Ramp time at each end, s.
    #[serde(default)]
    pub ramp: f64,
}

/// A flat wall the platform can press on: a spring-damper pushing along `normal` while the tool
/// point is behind the plane.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// A point of the wall's plane, base frame, m.
    pub point: [f64; 3],
    /// Normal of the plane, pointing out of the wall (towards free space), base frame.
    pub normal: [f64; 3],
    /// Contact stiffness, N/m.
    pub stiffness: f64,
    /// Contact damping, N s/m.
    #[serde(default)]
    pub damping: f64,
    /// The contact point on the platform, frame P, m.
    #[serde(default)]
    pub tool_point: [f64; 3],
}

/// A fault injected into the simulated machine's measurements or drives.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultSpec {
    /// Leg `leg`'s current reads NaN from `start` to `end` (s).
    NanCurrent {
        /// Leg, 1..6.
        leg: usize,
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
    },
    /// Leg `leg`'s current sticks at its value at `start` until `end` (s).
    StuckCurrent {
        /// Leg, 1..6.
        leg: usize,
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
    },
    /// One sample at `at` (s) with `value` (A) added to leg `leg`'s current.
    CurrentSpike {
        /// Leg, 1..6.
        leg: usize,
        /// Time, s.
        at: f64,
        /// Added current, A.
        value: f64,
    },
    /// One sample at `at` (s) with `value` (m) added to leg `leg`'s encoder length.
    EncoderGlitch {
        /// Leg, 1..6.
        leg: usize,
        /// Time, s.
        at: f64,
        /// Added length, m.
        value: f64,
    },
    /// No measurement reaches the controller from `start` to `end` (s); the drives hold.
    Dropout {
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
    },
    /// Control cycles overrun from `start` to `end` (s): the drives keep the last command and
    /// the supervisor is told.
    Overrun {
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
    },
    /// The drives report a fault from `at` (s) on.
    DriveFault {
        /// Time, s.
        at: f64,
    },
    /// A stop is requested at `at` (s).
    StopRequest {
        /// Time, s.
        at: f64,
    },
}

/// The supervisor section (defaults: `SupervisorParams::default()`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorSpec {
    /// Leg command speed limit, m/s.
    pub velocity_limit: f64,
    /// Leg command acceleration limit, m/s^2.
    pub acceleration_limit: f64,
    /// Leg command jerk limit, m/s^3 (absent: none).
    pub jerk_limit: Option<f64>,
    /// Stale after this many periods.
    pub watchdog_periods: f64,
    /// Transient faults in a row before a stop.
    pub max_consecutive_faults: u32,
    /// Contact force that stops the platform, N.
    pub contact_force_limit: f64,
    /// Time to bring the legs to rest, s.
    pub stop_time: f64,
    /// Near-singular above this condition number.
    pub condition_limit: f64,
    /// Measured leg accelerations above this mark an encoder glitch, m/s^2 (`inf`: no check).
    pub measurement_acceleration_limit: f64,
    /// Limits of the estimated wrench's components `[fx, fy, fz, mx, my, mz]`, N and N m (base
    /// frame, about the platform origin; `inf`: none).
    pub wrench_limit: [f64; 6],
    /// Deceleration allowed beyond the acceleration limit to keep a leg inside its bounds,
    /// m/s^2.
    pub emergency_deceleration: f64,
}

impl Default for SupervisorSpec {
    fn default() -> Self {
        let d = crate::controller::supervisor::SupervisorParams::default();
        Self {
            velocity_limit: d.rate.velocity_m_s,
            acceleration_limit: d.rate.acceleration_m_s2,
            jerk_limit: None,
            watchdog_periods: d.watchdog_periods,
            max_consecutive_faults: d.max_consecutive_faults,
            contact_force_limit: d.contact_force_limit_n,
            stop_time: d.stop_time_s,
            condition_limit: d.condition_limit,
            measurement_acceleration_limit: d.measurement_acceleration_limit_m_s2,
            wrench_limit: d.wrench_component_limits,
            emergency_deceleration: d.emergency_deceleration_m_s2,
        }
    }
}

impl SupervisorSpec {
    /// The supervisor's parameters (validated by the supervisor).
    pub fn params(&self) -> crate::controller::supervisor::SupervisorParams {
        crate::controller::supervisor::SupervisorParams {
            rate: crate::controller::rate_limit::RateLimits {
                velocity_m_s: self.velocity_limit,
                acceleration_m_s2: self.acceleration_limit,
                jerk_m_s3: self.jerk_limit.unwrap_or(f64::INFINITY),
            },
            watchdog_periods: self.watchdog_periods,
            max_consecutive_faults: self.max_consecutive_faults,
            contact_force_limit_n: self.contact_force_limit,
            stop_time_s: self.stop_time,
            condition_limit: self.condition_limit,
            measurement_acceleration_limit_m_s2: self.measurement_acceleration_limit,
            wrench_component_limits: self.wrench_limit,
            emergency_deceleration_m_s2: self.emergency_deceleration,
        }
    }
}

/// The controller section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Controller period, s (a whole multiple of the plant step).
    pub period: f64,
    /// Leg command margin inside the stroke, m.
    #[serde(default = "default_margin")]
    pub leg_margin: f64,
    /// Whether the estimate drives the admittance.
    #[serde(default = "yes")]
    pub compliance: bool,
    /// Lower corner of the workspace box for the platform origin, m (default: none).
    #[serde(default)]
    pub workspace_min: Option<[f64; 3]>,
    /// Upper corner of the workspace box, m.
    #[serde(default)]
    pub workspace_max: Option<[f64; 3]>,
    /// Largest tilt of the platform, rad.
    #[serde(default)]
    pub max_tilt: Option<f64>,
}

fn default_margin() -> f64 {
    0.01
}
fn yes() -> bool {
    true
}

/// The impedance section (equation 38), per axis x, y, z, rx, ry, rz.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpedanceSpec {
    /// Virtual mass, kg (kg m^2 for rotations).
    pub mass: [f64; 6],
    /// Virtual damping, N s/m (N m s/rad).
    pub damping: [f64; 6],
    /// Virtual stiffness, N/m (N m/rad).
    pub stiffness: [f64; 6],
    /// Desired wrench, N and N m, base frame.
    #[serde(default)]
    pub wrench_desired: [f64; 6],
}

/// The estimator section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSpec {
    /// Process noise density of the current filter, A^2/s.
    #[serde(default = "default_q")]
    pub current_process_noise: f64,
    /// Measurement noise variance of the currents, A^2 (default: the platform's noise std squared).
    pub current_measurement_noise: Option<f64>,
    /// Contact threshold on the estimated force, N.
    #[serde(default = "default_threshold")]
    pub contact_threshold: f64,
    /// Leg accelerations from `"positions"` (second differences, as the paper) or
    /// `"drive_velocities"` (differences of the drives' velocities).
    #[serde(default)]
    pub accelerations: AccelerationSpec,
    /// `"paper"` (default), `"momentum"` or `"kalman"`.
    #[serde(default)]
    pub method: MethodSpec,
    /// Momentum observer bandwidth, rad/s (default: 50, at most 0.15 / period: 7.5 rad/s at
    /// 50 Hz, where the current noise of a period's sample would otherwise pass nearly
    /// unfiltered).
    #[serde(default)]
    pub bandwidth: Option<f64>,
    /// Kalman filter's random-walk density of the external leg force, N^2/s.
    /// (Default: 3e3 at 1 kHz and faster, scaled by 1 ms / period below: the same filtering of
    /// the current noise per second at any rate.)
    #[serde(default)]
    pub force_noise: Option<f64>,
    /// Time constant of the low-pass on the force the contact flag looks at, s.
    #[serde(default = "default_contact_filter")]
    pub contact_filter: f64,
    /// Deadband of the contact gate per axis `[fx, fy, fz, mx, my, mz]`, N and N m
    /// (`controller::gate`).
    #[serde(default = "default_deadband")]
    pub wrench_deadband: [f64; 6],
    /// The gate closes below this fraction of the deadband.
    #[serde(default = "default_close_fraction")]
    pub gate_close_fraction: f64,
    /// Time constant of the gate's easing, s.
    #[serde(default = "default_gate_time_constant")]
    pub gate_time_constant: f64,
    /// Online adaptation of friction and offsets (`controller::adaptation`).
    #[serde(default)]
    pub adaptation: AdaptationSpec,
}

fn default_deadband() -> [f64; 6] {
    crate::controller::gate::GateParams::default().deadband
}
fn default_close_fraction() -> f64 {
    crate::controller::gate::GateParams::default().close_fraction
}
fn default_gate_time_constant() -> f64 {
    crate::controller::gate::GateParams::default().time_constant_s
}

/// The `estimator.adaptation` section (defaults: `AdaptationParams::default()`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptationSpec {
    /// Whether it runs.
    pub enabled: bool,
    /// Window time constant, s.
    pub time_constant: f64,
    /// Prior information, s of excitation.
    pub prior: f64,
    /// Speed the prior's viscous term is weighed at, m/s.
    pub reference_speed: f64,
    /// Legs slower than this are not adapted, m/s.
    pub min_speed: f64,
    /// Adaptation freezes above this estimated force, N.
    pub freeze_force: f64,
    /// ... or above this estimated moment, N m.
    pub freeze_moment: f64,
    /// No adaptation for this long after a freeze, s.
    pub settle: f64,
    /// Bounds of the corrections: Coulomb N, viscous N s/m, constant leg force N.
    pub max_coulomb: f64,
    /// See `max_coulomb`.
    pub max_viscous: f64,
    /// See `max_coulomb`.
    pub max_offset: f64,
}

impl Default for AdaptationSpec {
    fn default() -> Self {
        let d = AdaptationParams::default();
        Self {
            enabled: d.enabled,
            time_constant: d.time_constant_s,
            prior: d.prior_s,
            reference_speed: d.reference_speed_m_s,
            min_speed: d.min_speed_m_s,
            freeze_force: d.freeze_force_n,
            freeze_moment: d.freeze_moment_n_m,
            settle: d.settle_s,
            max_coulomb: d.max_coulomb_n,
            max_viscous: d.max_viscous_n_s_m,
            max_offset: d.max_offset_n,
        }
    }
}

impl AdaptationSpec {
    /// The adaptation's parameters (validated by the estimator front).
    pub fn params(&self) -> AdaptationParams {
        AdaptationParams {
            enabled: self.enabled,
            time_constant_s: self.time_constant,
            prior_s: self.prior,
            reference_speed_m_s: self.reference_speed,
            min_speed_m_s: self.min_speed,
            freeze_force_n: self.freeze_force,
            freeze_moment_n_m: self.freeze_moment,
            settle_s: self.settle,
            max_coulomb_n: self.max_coulomb,
            max_viscous_n_s_m: self.max_viscous,
            max_offset_n: self.max_offset,
        }
    }
}

/// Which estimator the controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MethodSpec {
    /// The paper's.
    #[default]
    Paper,
    /// Generalized-momentum observer.
    Momentum,
    /// Kalman filter with the external force in its state.
    Kalman,
}

/// The observers' defaults at period `t` (s): see [`EstimatorSpec::bandwidth`] and
/// [`EstimatorSpec::force_noise`].
fn default_bandwidth(t: f64) -> f64 {
    (0.15 / t).min(50.0)
}
fn default_force_noise(t: f64) -> f64 {
    3e3 * (1e-3 / t).min(1.0)
}
fn default_contact_filter() -> f64 {
    0.02
}

/// Where the estimator's accelerations come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AccelerationSpec {
    /// Second differences of positions (the paper).
    #[default]
    Positions,
    /// Differences of the drives' velocities.
    DriveVelocities,
}

fn default_q() -> f64 {
    1e-3
}
fn default_threshold() -> f64 {
    10.0
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self {
            current_process_noise: default_q(),
            current_measurement_noise: None,
            contact_threshold: default_threshold(),
            accelerations: AccelerationSpec::Positions,
            method: MethodSpec::Paper,
            bandwidth: None,
            force_noise: None,
            contact_filter: default_contact_filter(),
            wrench_deadband: default_deadband(),
            gate_close_fraction: default_close_fraction(),
            gate_time_constant: default_gate_time_constant(),
            adaptation: AdaptationSpec::default(),
        }
    }
}

/// The plant section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// Integration step, s.
    #[serde(default = "default_step")]
    pub step: f64,
    /// Seed of the sensor noise.
    #[serde(default)]
    pub seed: u64,
    /// Drive tuning.
    #[serde(default)]
    pub drive: DriveParams,
}

fn default_step() -> f64 {
    1e-4
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self {
            step: default_step(),
            seed: 0,
            drive: DriveParams::default(),
        }
    }
}

/// How the machine differs from the controller's model (the platform file).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MismatchSpec {
    /// Payload added to the platform at its CoM, kg (may be negative, not below -mass).
    pub payload_mass: f64,
    /// Factor on both friction coefficients.
    pub friction_scale: f64,
    /// Factor on the motor torque constant.
    pub torque_constant_scale: f64,
    /// Offset of each measured current, A.
    pub current_offset: [f64; 6],
}

impl Default for MismatchSpec {
    fn default() -> Self {
        Self {
            payload_mass: 0.0,
            friction_scale: 1.0,
            torque_constant_scale: 1.0,
            current_offset: [0.0; 6],
        }
    }
}

/// A scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Platform file (resolved by the front end; not read here).
    #[serde(default)]
    pub platform: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// Simulated time, s.
    pub duration: f64,
    /// The controller.
    pub controller: ControllerSpec,
    /// The plant.
    #[serde(default)]
    pub plant: PlantSpec,
    /// The reference trajectory.
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// The impedance.
    pub impedance: ImpedanceSpec,
    /// The estimator.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// External wrench profile.
    #[serde(default)]
    pub wrench: Vec<WrenchSegment>,
    /// Contact walls.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Plant versus model.
    #[serde(default)]
    pub mismatch: MismatchSpec,
    /// The supervisor.
    #[serde(default)]
    pub supervisor: SupervisorSpec,
    /// Injected faults.
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
}

fn bad(field: &'static str, value: f64, rule: &'static str) -> Error {
    Error::InvalidParameter { field, value, rule }
}

impl Scenario {
    /// Parses JSON text; errors name the dotted path of the field.
    pub fn from_json(text: &str) -> Result<Self> {
        from_json_with_paths(text)
    }

    /// Parses a TOML scenario file's text, as Rust sees it: the `platform` path is left to the
    /// caller, and a CSV reference (`reference.csv`, read by the Python front end) is refused as
    /// an unknown field. Errors name the dotted path of the field.
    pub fn from_toml(text: &str) -> Result<Self> {
        crate::platform_file::from_toml_with_paths(text)
    }

    /// Checks every field's range and the consistency of periods, profiles and walls.
    pub fn validate(&self) -> Result<()> {
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 1e5) {
            return Err(bad("duration", self.duration, "must be in (0, 1e5] s"));
        }
        let h = self.plant.step;
        if !(h.is_finite() && (1e-6..=1e-2).contains(&h)) {
            return Err(bad("plant.step", h, "must be in [1e-6, 1e-2] s"));
        }
        self.plant.drive.validate()?;
        let t = self.controller.period;
        let ratio = t / h;
        if !(t.is_finite() && t >= h && (ratio - libm::round(ratio)).abs() < 1e-6 * ratio) {
            return Err(bad(
                "controller.period",
                t,
                "must be a whole multiple of plant.step",
            ));
        }
        let r = &self.reference;
        let axes = [&r.x, &r.y, &r.z, &r.phi, &r.theta, &r.psi];
        const NAMES: [&str; 6] = [
            "reference.x",
            "reference.y",
            "reference.z",
            "reference.phi",
            "reference.theta",
            "reference.psi",
        ];
        if r.samples.is_some() && axes.iter().any(|a| a.is_some()) {
            return Err(bad(
                "reference.samples",
                f64::NAN,
                "give either samples (a CSV) or axes, not both",
            ));
        }
        for (a, name) in axes.iter().zip(NAMES) {
            if let Some(a) = a {
                check_axis(a, name)?;
            }
        }
        if let Some(s) = &r.samples {
            if s.len() < 2 {
                return Err(bad(
                    "reference.samples",
                    s.len() as f64,
                    "needs at least 2 rows",
                ));
            }
            for (k, row) in s.iter().enumerate() {
                if !row.iter().all(|v| v.is_finite()) {
                    return Err(Error::InvalidLegParameter {
                        field: "reference.samples",
                        leg: k + 1,
                        rule: "row has a non-finite value (leg = row number)",
                    });
                }
                if k > 0 && !(row[0] > s[k - 1][0]) {
                    return Err(Error::InvalidLegParameter {
                        field: "reference.samples",
                        leg: k + 1,
                        rule: "time must increase (leg = row number)",
                    });
                }
            }
        }
        for w in &self.wrench {
            if !(w.start.is_finite() && w.end.is_finite() && w.end >= w.start) {
                return Err(bad(
                    "wrench.end",
                    w.end,
                    "segments need finite start <= end",
                ));
            }
            if !(w.ramp.is_finite() && w.ramp >= 0.0 && 2.0 * w.ramp <= w.end - w.start + 1e-12) {
                return Err(bad(
                    "wrench.ramp",
                    w.ramp,
                    "must be >= 0 and at most half the segment",
                ));
            }
            if !w.value.iter().all(|v| v.is_finite() && v.abs() <= 1e6) {
                return Err(bad(
                    "wrench.value",
                    f64::NAN,
                    "must be finite and within 1e6",
                ));
            }
        }
        for w in &self.walls {
            let n = Vector3::from(w.normal);
            if !(n.norm().is_finite() && n.norm() > 1e-9) {
                return Err(bad("walls.normal", n.norm(), "must be a non-zero vector"));
            }
            if !(w.stiffness.is_finite() && w.stiffness > 0.0 && w.stiffness <= 1e8) {
                return Err(bad(
                    "walls.stiffness",
                    w.stiffness,
                    "must be in (0, 1e8] N/m",
                ));
            }
            if !(w.damping.is_finite() && w.damping >= 0.0) {
                return Err(bad("walls.damping", w.damping, "must be finite and >= 0"));
            }
            if !w
                .point
                .iter()
                .chain(w.tool_point.iter())
                .all(|v| v.is_finite())
            {
                return Err(bad("walls.point", f64::NAN, "must be finite"));
            }
        }
        for f in &self.faults {
            let (leg, times): (Option<usize>, [f64; 2]) = match *f {
                FaultSpec::NanCurrent { leg, start, end }
                | FaultSpec::StuckCurrent { leg, start, end } => (Some(leg), [start, end]),
                FaultSpec::CurrentSpike { leg, at, value }
                | FaultSpec::EncoderGlitch { leg, at, value } => {
                    if !value.is_finite() {
                        return Err(bad("faults.value", value, "must be finite"));
                    }
                    (Some(leg), [at, at])
                }
                FaultSpec::Dropout { start, end } | FaultSpec::Overrun { start, end } => {
                    (None, [start, end])
                }
                FaultSpec::DriveFault { at } | FaultSpec::StopRequest { at } => (None, [at, at]),
            };
            if let Some(l) = leg {
                if !(1..=6).contains(&l) {
                    return Err(bad("faults.leg", l as f64, "must be 1..6"));
                }
            }
            if !(times[0].is_finite() && times[1].is_finite() && times[1] >= times[0]) {
                return Err(bad(
                    "faults.start",
                    times[0],
                    "need finite times, start <= end",
                ));
            }
        }
        self.supervisor.params().validate(t)?;
        let m = &self.mismatch;
        if !(m.payload_mass.is_finite()) {
            return Err(bad(
                "mismatch.payload_mass",
                m.payload_mass,
                "must be finite",
            ));
        }
        if !(m.friction_scale.is_finite() && m.friction_scale >= 0.0) {
            return Err(bad(
                "mismatch.friction_scale",
                m.friction_scale,
                "must be finite and >= 0",
            ));
        }
        if !(m.torque_constant_scale.is_finite() && m.torque_constant_scale > 0.0) {
            return Err(bad(
                "mismatch.torque_constant_scale",
                m.torque_constant_scale,
                "must be finite and > 0",
            ));
        }
        if !m.current_offset.iter().all(|v| v.is_finite()) {
            return Err(bad("mismatch.current_offset", f64::NAN, "must be finite"));
        }
        Ok(())
    }

    /// The machine's parameters: the nominal ones with the mismatch applied.
    pub fn plant_params(&self, nominal: &ModelParams) -> ModelParams {
        let mut p = nominal.clone();
        let m = &self.mismatch;
        p.platform.mass += m.payload_mass;
        p.actuator.coulomb_friction *= m.friction_scale;
        p.actuator.viscous_friction *= m.friction_scale;
        p.actuator.torque_constant *= m.torque_constant_scale;
        if let Some(c) = &mut p.calibration {
            for i in 0..6 {
                c.coulomb_friction[i] *= m.friction_scale;
                c.viscous_friction[i] *= m.friction_scale;
                // The machine's sensors: only the scenario's offsets, not the model's estimate.
                c.current_offset[i] = 0.0;
            }
        }
        p
    }

    /// The controller's parameters.
    pub fn controller_params(&self, nominal: &ModelParams) -> ControllerParams {
        controller_params(&self.controller, &self.impedance, &self.estimator, nominal)
    }

    /// Reference pose, twist and twist rate at t; axes left out stay at `home`.
    pub fn reference_at(&self, t: f64, home: &[f64; 6]) -> (Pose, Twist, TwistRate) {
        let r = &self.reference;
        let mut q = [(0.0, 0.0, 0.0); 6];
        if let Some(s) = &r.samples {
            let k = s.partition_point(|row| row[0] <= t).clamp(1, s.len() - 1);
            let (a, b) = (s[k - 1], s[k]);
            let dt = b[0] - a[0];
            let u = ((t - a[0]) / dt).clamp(0.0, 1.0);
            for i in 0..6 {
                let slope = if t < s[0][0] || t > s[s.len() - 1][0] {
                    0.0
                } else {
                    (b[i + 1] - a[i + 1]) / dt
                };
                q[i] = (a[i + 1] + u * (b[i + 1] - a[i + 1]), slope, 0.0);
            }
        } else {
            let axes = [&r.x, &r.y, &r.z, &r.phi, &r.theta, &r.psi];
            for i in 0..6 {
                q[i] = axes[i].as_ref().map_or((home[i], 0.0, 0.0), |a| a.eval(t));
            }
        }
        let euler = [q[3].0, q[4].0, q[5].0];
        let rates = [q[3].1, q[4].1, q[5].1];
        let pose = Pose::new(
            Vector3::new(q[0].0, q[1].0, q[2].0),
            rotation_from_euler_zxz(euler[0], euler[1], euler[2]),
        );
        let w = angular_velocity_from_euler_zxz_rates(euler, rates);
        // Angular acceleration: d/dt (E(angles) rates), by a central difference of a smooth map.
        let h = 1e-6;
        let step = |s: f64| {
            let e = [
                q[3].0 + s * q[3].1,
                q[4].0 + s * q[4].1,
                q[5].0 + s * q[5].1,
            ];
            let d = [
                q[3].1 + s * q[3].2,
                q[4].1 + s * q[4].2,
                q[5].1 + s * q[5].2,
            ];
            angular_velocity_from_euler_zxz_rates(e, d)
        };
        let alpha = (step(h) - step(-h)) / (2.0 * h);
        (
            pose,
            six(&Vector3::new(q[0].1, q[1].1, q[2].1), &w),
            six(&Vector3::new(q[0].2, q[1].2, q[2].2), &alpha),
        )
    }

    /// The profile's external wrench at t (walls not included).
    pub fn profile_wrench(&self, t: f64) -> Wrench {
        let mut w = Wrench::zeros();
        for s in &self.wrench {
            let gain = if t < s.start || t >= s.end {
                0.0
            } else if s.ramp > 0.0 {
                ((t - s.start) / s.ramp).min((s.end - t) / s.ramp).min(1.0)
            } else {
                1.0
            };
            w += Wrench::from(s.value) * gain;
        }
        w
    }

    /// Wrench of the walls on the platform at a pose and twist (base frame, about the origin).
    pub fn wall_wrench(&self, pose: &Pose, twist: &Twist) -> Wrench {
        let mut w = Wrench::zeros();
        for wall in &self.walls {
            let n = Vector3::from(wall.normal).normalize();
            let arm = pose.rotation * Vector3::from(wall.tool_point);
            let tool = pose.position_base + arm;
            let depth = (Vector3::from(wall.point) - tool).dot(&n);
            if depth > 0.0 {
                let v = crate::pose::linear(twist) + crate::pose::angular(twist).cross(&arm);
                let f = (wall.stiffness * depth - wall.damping * v.dot(&n)).max(0.0);
                let force = n * f;
                w += six(&force, &arm.cross(&force));
            }
        }
        w
    }
}

fn check_axis(a: &AxisReference, name: &'static str) -> Result<()> {
    match a {
        AxisReference::Constant { value } => {
            if !value.is_finite() {
                return Err(bad(name, *value, "constant value must be finite"));
            }
        }
        AxisReference::Sine {
            offset,
            amplitude,
            frequency_hz,
            phase,
        } => {
            if !(offset.is_finite() && amplitude.is_finite() && phase.is_finite()) {
                return Err(bad(
                    name,
                    f64::NAN,
                    "sine offset, amplitude and phase must be finite",
                ));
            }
            if !(frequency_hz.is_finite() && *frequency_hz >= 0.0 && *frequency_hz <= 100.0) {
                return Err(bad(
                    name,
                    *frequency_hz,
                    "sine frequency_hz must be in [0, 100]",
                ));
            }
        }
        AxisReference::Ramps { points } => {
            if points.is_empty() {
                return Err(bad(name, 0.0, "ramps need at least one point"));
            }
            for (k, p) in points.iter().enumerate() {
                if !(p[0].is_finite() && p[1].is_finite()) || (k > 0 && !(p[0] > points[k - 1][0]))
                {
                    return Err(bad(
                        name,
                        p[0],
                        "ramp points need finite values and increasing times",
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The controller's parameters from a scenario's (or a controller file's) sections, on the
/// nominal platform `nominal` (its current noise sets the default measurement noise).
pub fn controller_params(
    controller: &ControllerSpec,
    impedance: &ImpedanceSpec,
    estimator: &EstimatorSpec,
    nominal: &ModelParams,
) -> ControllerParams {
    let i = &impedance;
    let std = nominal.sensing.current_noise_std;
    let r = estimator
        .current_measurement_noise
        .unwrap_or((std * std).max(1e-8));
    ControllerParams {
        period_s: controller.period,
        impedance: ImpedanceParams {
            mass: i.mass,
            damping: i.damping,
            stiffness: i.stiffness,
        },
        wrench_desired: Wrench::from(i.wrench_desired),
        estimator: ObserverParams {
            method: match estimator.method {
                MethodSpec::Paper => Method::Paper {
                    current_process_noise_a2_per_s: estimator.current_process_noise,
                },
                MethodSpec::Momentum => Method::Momentum {
                    bandwidth_rad_s: estimator
                        .bandwidth
                        .unwrap_or(default_bandwidth(controller.period)),
                },
                MethodSpec::Kalman => Method::Kalman {
                    force_noise_n2_per_s: estimator
                        .force_noise
                        .unwrap_or(default_force_noise(controller.period)),
                },
            },
            current_noise_std_a: libm::sqrt(r),
            contact_on_n: estimator.contact_threshold,
            contact_off_n: estimator.contact_threshold,
            // The supervisor watches the condition number itself.
            contact_time_constant_s: estimator.contact_filter,
            condition_limit: f64::INFINITY,
            use_drive_velocities: estimator.accelerations == AccelerationSpec::DriveVelocities,
            adaptation: estimator.adaptation.params(),
        },
        gate: GateParams {
            deadband: estimator.wrench_deadband,
            close_fraction: estimator.gate_close_fraction,
            time_constant_s: estimator.gate_time_constant,
        },
        leg_margin_m: controller.leg_margin,
        fk: FkSettings::default(),
        compliance_enabled: controller.compliance,
        workspace: crate::controller::WorkspaceLimits {
            box_min_m: controller.workspace_min.unwrap_or([f64::NEG_INFINITY; 3]),
            box_max_m: controller.workspace_max.unwrap_or([f64::INFINITY; 3]),
            max_tilt_rad: controller.max_tilt.unwrap_or(core::f64::consts::PI),
        },
    }
}

/// Parses JSON text into `T`; errors name the dotted path of the field.
pub(crate) fn from_json_with_paths<T: serde::de::DeserializeOwned>(text: &str) -> Result<T> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        Error::File {
            path: if path == "." { String::new() } else { path },
            message: e.into_inner().to_string(),
        }
    })
}
