//! A closed-loop scenario: reference trajectory, external wrench profile, contact walls,
//! impedance, estimator, plant and mismatch. Read from JSON (the Python front end turns the
//! scenario TOML into it, with file references resolved and CSV trajectories loaded).
//! The controller's sections are [`crate::config`]'s, re-exported here.

use super::drive::DriveParams;
use crate::config::from_json_with_paths;
pub use crate::config::{
    controller_params, AccelerationSpec, AdaptationSpec, ControllerSpec, EstimatorSpec,
    ImpedanceSpec, MethodSpec, SupervisorSpec,
};
use crate::controller::ControllerParams;
use crate::error::{Error, Result};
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
    /// What the reference is of: `"base"` (the platform origin in B, default) or `"work"` (in
    /// the platform file's work frame W).
    #[serde(default)]
    pub frame: ReferenceFrame,
    /// Whether the reference is of the tool frame T (the platform file's `[frames] tool`)
    /// rather than of the platform frame P.
    #[serde(default)]
    pub tool: bool,
    /// Point-to-point moves (instead of the axes and samples): from home, each from where the
    /// last ended, held between them; minimum-jerk (`workspace::move_sample`), each checked
    /// with `workspace::validate_move` against the platform file's limits before the run.
    pub moves: Option<Vec<MoveSpec>>,
}

/// `reference.frame`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceFrame {
    /// The base frame.
    #[default]
    Base,
    /// The work frame.
    Work,
}

/// One point-to-point move of the reference.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MoveSpec {
    /// When it starts, s (not before the previous move ends).
    pub start: f64,
    /// How long it takes, s.
    pub duration: f64,
    /// Where to: `[x, y, z, phi, theta, psi]`, m and ZXZ rad, base frame.
    pub to: [f64; 6],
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
    /// Wrench `[fx, fy, fz, mx, my, mz]`, N and N m, base frame, about `point` (the platform
    /// origin by default).
    pub value: [f64; 6],
    /// Ramp time at each end, s.
    #[serde(default)]
    pub ramp: f64,
    /// Where the force acts: a point fixed in the platform, m, platform frame (a tool tip);
    /// its moment about the platform origin is added. Default: the origin.
    #[serde(default)]
    pub point: [f64; 3],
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
    /// How the machine is integrated (`"fast"`, the default, or `"fine"`, the reference).
    #[serde(default)]
    pub integrator: Integrator,
    /// With the `"fast"` integrator: the rigid body's step, s, at which its configuration terms
    /// (leg-space inertia, velocity and gravity forces) are evaluated; a whole multiple of
    /// `step` that divides `controller.period`. Default: the longest such step up to 1 ms.
    #[serde(default)]
    pub body_step: Option<f64>,
    /// What current the simulated drives report each cycle (`"period_mean"`, the default, or
    /// `"sample"`).
    #[serde(default)]
    pub current_report: CurrentReport,
    /// The machine's own platform file (a path the front end resolves and loads): the
    /// simulated machine is built from it, with the mismatch applied, instead of from the
    /// controller's platform file (`platform`). None: the machine is the controller's file.
    /// The core reads no files: a scenario that names one runs only where that file's model is
    /// given ([`Scenario::plant_params`]).
    #[serde(default)]
    pub platform: Option<String>,
}

/// `plant.current_report`: the current the simulated drives report each controller cycle.
///
/// The estimators compare the current with the motion over the cycle (docs/estimation.md,
/// "What the drives must report"): a drive that averages its current over the cycle (a
/// cycle-synchronous current filter) gives what they need at any rate; one that reports the
/// current sampled at the cycle's instant aliases the drives' own dynamics (their velocity loop
/// near 50 Hz) below about 500 Hz.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurrentReport {
    /// The current averaged over the plant steps since the last report.
    #[default]
    PeriodMean,
    /// The current at the report's instant.
    Sample,
}

/// `plant.integrator`: how the machine is integrated (docs/model.md, "Integrators").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// The drives at every `plant.step` as with `Fine`; the mechanism in leg coordinates at the
    /// same step with its configuration terms from the rigid body every `plant.body_step`.
    #[default]
    Fast,
    /// The reference: the full rigid body (RKMK4) at every `plant.step`.
    Fine,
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
            integrator: Integrator::default(),
            body_step: None,
            current_report: CurrentReport::default(),
            platform: None,
        }
    }
}

impl PlantSpec {
    /// The rigid body's step in plant steps for a controller period of `period_s`: the scenario's
    /// `body_step`, or the largest divisor of the period's plant steps whose step is at most
    /// 1 ms. Assumes a validated scenario (`body_step` a multiple of `step` dividing the period).
    pub fn body_ticks(&self, period_s: f64) -> usize {
        let substeps = (libm::round(period_s / self.step) as usize).max(1);
        match self.body_step {
            Some(b) => (libm::round(b / self.step) as usize).max(1),
            None => (1..=substeps)
                .rev()
                .find(|&n| {
                    substeps.is_multiple_of(n) && n as f64 * self.step <= 1e-3 * (1.0 + 1e-9)
                })
                .unwrap_or(1),
        }
    }
}

/// How the machine differs from the controller's model (the platform file).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MismatchSpec {
    /// Payload added to the platform at its CoM, kg (may be negative, not below -mass).
    pub payload_mass: f64,
    /// Factor on the friction coefficients (Coulomb, viscous and the platform file's
    /// Stribeck friction, if any).
    pub friction_scale: f64,
    /// Factor on the motor torque constant.
    pub torque_constant_scale: f64,
    /// Offset of each measured current, A.
    pub current_offset: [f64; 6],
    /// The machine's breakaway (static) friction over its Coulomb friction: a Stribeck rise
    /// at low speed the model's Coulomb-viscous law does not have (`sim::plant::Stribeck`).
    /// 1: none (the default); 0 ..= 10.
    pub stribeck_ratio: f64,
    /// The Stribeck velocity, m/s (leg rate): the rise fades as `exp(-(v / v_st)^2)`. 0.01;
    /// 1e-5 ..= 10.
    pub stribeck_velocity: f64,
}

impl Default for MismatchSpec {
    fn default() -> Self {
        Self {
            payload_mass: 0.0,
            friction_scale: 1.0,
            torque_constant_scale: 1.0,
            current_offset: [0.0; 6],
            stribeck_ratio: 1.0,
            stribeck_velocity: 0.01,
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
    /// The platform file's work and tool frames, for a reference given in them: set by
    /// [`Scenario::bind_frames`] (the simulation does), not read from the scenario.
    #[serde(skip)]
    pub frames: Option<crate::frames::Frames>,
    /// The frames the reference is given in with the tool's home in them, bound once by
    /// [`Scenario::bind_frames`] (None for a reference of the platform origin in B).
    #[serde(skip)]
    pub reference_frames: Option<crate::frames::ReferenceFrames>,
}

fn bad(field: &'static str, value: f64, rule: &'static str) -> Error {
    Error::InvalidParameter { field, value, rule }
}

impl Scenario {
    /// Takes the work and tool frames from the platform file (the controller's model), for a
    /// reference given in them (`reference.frame`, `reference.tool`).
    pub fn bind_frames(&mut self, model: &crate::Model) -> Result<()> {
        let f = crate::frames::Frames::from_params(&model.params.frames)?;
        let (work, tool) = (
            self.reference.frame == ReferenceFrame::Work,
            self.reference.tool,
        );
        self.frames = Some(f);
        self.reference_frames = (work || tool)
            .then(|| crate::frames::ReferenceFrames::new(&f, work, tool, &model.home));
        Ok(())
    }

    /// Parses JSON text; errors name the dotted path of the field.
    pub fn from_json(text: &str) -> Result<Self> {
        from_json_with_paths(text)
    }

    /// Parses a TOML scenario file's text, as Rust sees it: the `platform` path is left to the
    /// caller, and a CSV reference (`reference.csv`, read by the Python front end) is refused as
    /// an unknown field. Errors name the dotted path of the field.
    ///
    /// Read through JSON values: the TOML reader fills a fixed-size array from its first values
    /// and drops the rest, JSON's refuses an array of the wrong length (naming the field).
    pub fn from_toml(text: &str) -> Result<Self> {
        let mut value: toml::Value = toml::from_str(text).map_err(|e| Error::File {
            path: String::new(),
            message: e.to_string().trim().to_string(),
        })?;
        // JSON has no infinity: `inf` ("no limit") becomes the largest float, as the Python
        // front end passes it; a NaN becomes null and is refused by name.
        fn finite_inf(v: &mut toml::Value) {
            match v {
                toml::Value::Float(f) if f.is_infinite() => *f = f64::MAX.copysign(*f),
                toml::Value::Array(a) => a.iter_mut().for_each(finite_inf),
                toml::Value::Table(t) => t.iter_mut().for_each(|(_, v)| finite_inf(v)),
                _ => {}
            }
        }
        finite_inf(&mut value);
        let json = serde_json::to_string(&value).map_err(|e| Error::File {
            path: String::new(),
            message: e.to_string(),
        })?;
        crate::config::from_json_with_paths(&json)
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
        if let Some(b) = self.plant.body_step {
            let n = b / h;
            let m = t / b;
            if !(b.is_finite()
                && b >= h
                && b <= t * (1.0 + 1e-9)
                && (n - libm::round(n)).abs() < 1e-6 * n
                && (m - libm::round(m)).abs() < 1e-6 * m)
            {
                return Err(bad(
                    "plant.body_step",
                    b,
                    "must be a whole multiple of plant.step that divides controller.period",
                ));
            }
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
        if (r.frame != ReferenceFrame::Base || r.tool) && self.frames.is_none() {
            return Err(Error::InvalidInput {
                what: "reference.frame",
                rule: "a reference in the work or tool frame needs the platform file's frames (Scenario::bind_frames)",
            });
        }
        if let Some(moves) = &r.moves {
            if r.samples.is_some() || axes.iter().any(|a| a.is_some()) {
                return Err(bad(
                    "reference.moves",
                    f64::NAN,
                    "give either moves, samples or axes, not two of them",
                ));
            }
            let mut free_from = 0.0;
            for m in moves {
                if !(m.start.is_finite() && m.start >= free_from) {
                    return Err(bad(
                        "reference.moves.start",
                        m.start,
                        "must be finite, >= 0 and not before the previous move ends",
                    ));
                }
                if !(m.duration.is_finite() && m.duration > 0.0 && m.duration <= 1e6) {
                    return Err(bad(
                        "reference.moves.duration",
                        m.duration,
                        "must be finite and in (0, 1e6] s",
                    ));
                }
                if let Some(&v) = m.to.iter().find(|v| !v.is_finite()) {
                    return Err(bad("reference.moves.to", v, "must be finite"));
                }
                free_from = m.start + m.duration;
            }
        }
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
            if !w.point.iter().all(|v| v.is_finite() && v.abs() <= 100.0) {
                return Err(bad(
                    "wrench.point",
                    w.point
                        .iter()
                        .copied()
                        .find(|v| !(v.is_finite() && v.abs() <= 100.0))
                        .unwrap_or(f64::NAN),
                    "must be finite, within 100 m of the platform origin",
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
            if !(times[0].is_finite()
                && times[1].is_finite()
                && times[1] >= times[0]
                && times[0] >= 0.0)
            {
                return Err(bad(
                    "faults.start",
                    times[0],
                    "need finite times, 0 <= start <= end",
                ));
            }
        }
        // The values it sets (an absent one is the machine's scale's, checked with the model).
        self.supervisor
            .params(&crate::controller::machine_scale::MachineScale::REFERENCE)
            .validate(t)?;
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
        self.plant_stribeck()?;
        Ok(())
    }

    /// The machine's parameters: its own platform file's (`machine`, the model of
    /// `plant.platform`) or else the controller's (`nominal`), with the mismatch applied.
    /// Errors: `plant.platform` named but no `machine` given ([`Error::InvalidInput`]), so that
    /// no caller simulates the controller's file where the scenario names another.
    pub fn plant_params(
        &self,
        nominal: &ModelParams,
        machine: Option<&ModelParams>,
    ) -> Result<ModelParams> {
        let base = match (machine, &self.plant.platform) {
            (Some(m), _) => m,
            (None, None) => nominal,
            (None, Some(_)) => {
                return Err(Error::InvalidInput {
                    what: "plant.platform",
                    rule: "names the machine's own platform file, which this front end does not load (stewart simulate does)",
                })
            }
        };
        let mut p = base.clone();
        let m = &self.mismatch;
        p.platform.mass += m.payload_mass;
        p.actuator.coulomb_friction *= m.friction_scale;
        p.actuator.viscous_friction *= m.friction_scale;
        if let Some(st) = &mut p.actuator.stribeck_friction {
            *st *= m.friction_scale;
        }
        p.actuator.torque_constant *= m.torque_constant_scale;
        if let Some(c) = &mut p.calibration {
            for i in 0..6 {
                c.coulomb_friction[i] *= m.friction_scale;
                c.viscous_friction[i] *= m.friction_scale;
                if let Some(st) = &mut c.stribeck_friction {
                    st[i] *= m.friction_scale;
                }
                // The machine's sensors: only the scenario's offsets, not the model's estimate.
                c.current_offset[i] = 0.0;
            }
        }
        Ok(p)
    }

    /// The machine's model ([`Scenario::plant_params`]) and the pose it starts at: the
    /// reference's at t = 0, `pose0` ([`Scenario::reference_at`]), or, on a machine of its own
    /// file (`machine`), the pose its own geometry gives the leg lengths the controller's model
    /// (`nominal`) has there (it
    /// enables where its legs are; the same pose when the geometries agree). Errors: those of
    /// `plant_params` and of the machine's model; the machine's legs outside its own stroke
    /// there, or no pose of it with those lengths ([`Error::InvalidInput`] naming
    /// `plant.platform`, or forward kinematics' error).
    pub fn plant_start(
        &self,
        nominal: &crate::Model,
        machine: Option<&crate::Model>,
        pose0: &Pose,
    ) -> Result<(crate::Model, Pose)> {
        let plant =
            crate::Model::new(self.plant_params(&nominal.params, machine.map(|m| &m.params))?)?;
        if machine.is_none() {
            return Ok((plant, *pose0));
        }
        let mut data = nominal.data();
        crate::kinematics::update_position(nominal, &mut data, pose0);
        let legs = data.leg_lengths_m;
        if !legs
            .iter()
            .all(|&l| l >= plant.min_length_m && l <= plant.max_length_m)
        {
            return Err(Error::InvalidInput {
                what: "plant.platform",
                rule: "the machine's legs at the reference's start are outside its own stroke",
            });
        }
        let mut plant_data = plant.data();
        let settings = crate::forward_kinematics::FkSettings::default();
        let fk = crate::forward_kinematics::forward_kinematics(
            &plant,
            &mut plant_data,
            &legs,
            pose0,
            &settings,
        )?;
        Ok((plant, fk.pose))
    }

    /// The machine's Stribeck rise of its legs' friction (`mismatch.stribeck_*`), for
    /// [`super::plant::Plant::with_stribeck`]: every plant built from this scenario takes it
    /// (the simulation's, the simulated CiA 402 drives').
    pub fn plant_stribeck(&self) -> Result<Option<super::plant::Stribeck>> {
        super::plant::Stribeck::new(
            self.mismatch.stribeck_ratio,
            self.mismatch.stribeck_velocity,
        )
    }

    /// The controller's parameters.
    pub fn controller_params(&self, nominal: &ModelParams) -> ControllerParams {
        controller_params(&self.controller, &self.impedance, &self.estimator, nominal)
    }

    /// The supervisor's parameters on the nominal platform (its scales set the defaults of
    /// the force limits, `controller::machine_scale`).
    pub fn supervisor_params(
        &self,
        nominal: &ModelParams,
    ) -> crate::controller::supervisor::SupervisorParams {
        self.supervisor
            .params(&crate::controller::machine_scale::MachineScale::of(nominal))
    }

    /// Reference pose, twist and twist rate at t; axes left out stay at `home` (for a reference
    /// in the work or tool frame, at the tool's home bound by [`Self::bind_frames`]).
    pub fn reference_at(&self, t: f64, home: &[f64; 6]) -> (Pose, Twist, TwistRate) {
        match &self.reference_frames {
            Some(rf) => {
                let (pose, twist, rate) = self.reference_in_frame(t, &rf.home_axes);
                rf.frames.platform_motion(&pose, &twist, &rate)
            }
            None => self.reference_in_frame(t, home),
        }
    }

    /// The reference as the scenario gives it: of the platform origin in B, or of the tool in
    /// W (`reference.frame`, `reference.tool`); `home` is used where an axis is not given.
    fn reference_in_frame(&self, t: f64, home: &[f64; 6]) -> (Pose, Twist, TwistRate) {
        let r = &self.reference;
        if let Some(moves) = &r.moves {
            let m = self.move_at(moves, t, home);
            return (m.pose, m.twist, m.twist_rate);
        }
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

    /// The pose of `[x, y, z, phi, theta, psi]` (m, ZXZ rad).
    fn pose_of(q: &[f64; 6]) -> Pose {
        Pose::new(
            Vector3::new(q[0], q[1], q[2]),
            rotation_from_euler_zxz(q[3], q[4], q[5]),
        )
    }

    /// The reference of point-to-point `moves` at `t` (s), from `home`.
    fn move_at(&self, moves: &[MoveSpec], t: f64, home: &[f64; 6]) -> crate::workspace::MoveSample {
        let mut from = Self::pose_of(home);
        for (k, m) in moves.iter().enumerate() {
            let to = Self::pose_of(&m.to);
            let next_start = moves.get(k + 1).map_or(f64::INFINITY, |n| n.start);
            if t < m.start {
                return crate::workspace::move_sample(&from, &from, 1.0, 0.0);
            }
            if t < next_start {
                return crate::workspace::move_sample(&from, &to, m.duration, t - m.start);
            }
            from = to;
        }
        crate::workspace::move_sample(&from, &from, 1.0, 0.0)
    }

    /// Checks each of the reference's moves with `workspace::validate_move` on `model` (the
    /// controller's platform file and its limits) every `step_s`: the first that fails is
    /// refused as `reference.moves`, the value its first failure's time in the scenario (s),
    /// the rule naming the check.
    pub fn check_moves(&self, model: &crate::Model, home: &[f64; 6], step_s: f64) -> Result<()> {
        let Some(moves) = &self.reference.moves else {
            return Ok(());
        };
        let reach = crate::workspace::Reach::layered(
            model,
            &[
                (
                    crate::workspace::Layer::Machine,
                    self.controller.machine_limits,
                ),
                (crate::workspace::Layer::Scenario, self.controller.limits),
            ],
        );
        let mut data = model.data();
        // Moves of the tool in W are checked as such, from the tool's home.
        let (frames, home) = self
            .reference_frames
            .map_or((crate::frames::Frames::default(), *home), |rf| {
                (rf.frames, rf.home_axes)
            });
        let mut from = Self::pose_of(&home);
        for m in moves {
            let to = Self::pose_of(&m.to);
            let r = crate::workspace::validate_move_in(
                model, &reach, &mut data, &frames, &from, &to, m.duration, step_s,
            )?;
            let first = r
                .first_failure_s
                .iter()
                .enumerate()
                .filter_map(|(k, t)| t.map(|t| (k, t)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, t)) = first {
                let rules = match reach.layers[k] {
                    crate::workspace::Layer::Scenario => &MOVE_RULES_SCENARIO,
                    crate::workspace::Layer::Machine => &MOVE_RULES_MACHINE,
                    _ => &MOVE_RULES,
                };
                return Err(bad("reference.moves", m.start + t, rules[k]));
            }
            from = to;
        }
        Ok(())
    }

    /// The profile's external wrench at t (walls not included), N and N m, base frame, about
    /// the platform origin, with the platform at its home orientation (a segment's `point`
    /// unturned); [`Self::profile_wrench_on`] takes the platform's pose.
    pub fn profile_wrench(&self, t: f64) -> Wrench {
        self.profile_wrench_on(
            &Pose::new(Vector3::zeros(), nalgebra::Rotation3::identity()),
            t,
        )
    }

    /// The profile's external wrench at t (walls not included) on the platform at `pose`, N and
    /// N m, base frame, about the platform origin: each segment's force acts at its `point`.
    pub fn profile_wrench_on(&self, pose: &Pose, t: f64) -> Wrench {
        let mut w = Wrench::zeros();
        for s in &self.wrench {
            // A segment outside its time adds zeros (the same sum bit for bit: `w + 0 = w`,
            // and `w` starts at +0, so a -0 never survives): skipped.
            let gain = if t < s.start || t >= s.end {
                continue;
            } else if s.ramp > 0.0 {
                ((t - s.start) / s.ramp).min((s.end - t) / s.ramp).min(1.0)
            } else {
                1.0
            };
            let value = Wrench::from(s.value);
            let arm = pose.rotation * Vector3::from(s.point);
            let force = crate::pose::linear(&value);
            w += (value + six(&Vector3::zeros(), &arm.cross(&force))) * gain;
        }
        w
    }

    /// Whether the external wrench depends on the platform's pose or twist (walls, or a segment
    /// whose force acts away from the platform origin).
    pub fn wrench_depends_on_pose(&self) -> bool {
        !self.walls.is_empty() || self.wrench.iter().any(|s| s.point != [0.0; 3])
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

/// Why a move was refused, per check (`workspace::CHECKS` order); the value is the time (s).
const MOVE_RULES: [&str; 7] = [
    "a move takes a leg out of its stroke at this time, s (stewart check-move shows why)",
    "a move takes a leg past its base joint's cone at this time, s (stewart check-move)",
    "a move takes a leg past its platform joint's cone at this time, s (stewart check-move)",
    "a move brings two legs closer than limits.leg_min_distance at this time, s",
    "a move comes near a singularity (limits.max_condition) at this time, s",
    "a move needs a leg faster than limits.max_leg_speed at this time, s (make it longer)",
    "a move needs a leg force beyond limits.max_leg_force at this time, s (make it longer)",
];

/// The same where the machine file's `[limits]` refused (`controller.machine_limits`).
const MOVE_RULES_MACHINE: [&str; 7] = [
    MOVE_RULES[0],
    "a move takes a leg past the machine file's limits.base_joint_max_angle at this time, s",
    "a move takes a leg past the machine file's limits.platform_joint_max_angle at this time, s",
    "a move brings two legs closer than the machine file's limits.leg_min_distance at this time, s",
    "a move comes nearer a singularity than the machine file's limits.max_condition at this time, s",
    "a move needs a leg faster than the machine file's limits.max_leg_speed at this time, s",
    "a move needs a leg force beyond the machine file's limits.max_leg_force at this time, s",
];

/// The same where the scenario's own `controller.limits` refused.
const MOVE_RULES_SCENARIO: [&str; 7] = [
    MOVE_RULES[0],
    "a move takes a leg past the scenario's controller.limits.base_joint_max_angle at this time, s",
    "a move takes a leg past the scenario's controller.limits.platform_joint_max_angle at this time, s",
    "a move brings two legs closer than the scenario's controller.limits.leg_min_distance at this time, s",
    "a move comes nearer a singularity than the scenario's controller.limits.max_condition at this time, s",
    "a move needs a leg faster than the scenario's controller.limits.max_leg_speed at this time, s",
    "a move needs a leg force beyond the scenario's controller.limits.max_leg_force at this time, s",
];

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
