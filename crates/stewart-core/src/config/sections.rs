//! The controller's sections of a scenario or a controller file (`controller`, `impedance`,
//! `estimator`, `supervisor`) and the controller's parameters built from them.

use crate::controller::adaptation::AdaptationParams;
use crate::controller::admittance::ImpedanceParams;
use crate::controller::gate::GateParams;
use crate::controller::machine_scale::MachineScale;
use crate::controller::observer::{Method, ObserverParams};
use crate::controller::ControllerParams;
use crate::forward_kinematics::FkSettings;
use crate::params::ModelParams;
use crate::pose::Wrench;
use serde::Deserialize;

/// The supervisor section (defaults: `SupervisorParams::default()`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorSpec {
    /// Leg command speed limit, m/s (absent: the machine's speed scale, the platform file's
    /// `limits.max_leg_speed`, else 0.5 m/s). Never above the platform file's
    /// `limits.max_leg_speed`: a larger one is taken down to it.
    pub velocity_limit: Option<f64>,
    /// Leg command acceleration limit, m/s^2.
    pub acceleration_limit: f64,
    /// Leg command jerk limit, m/s^3 (absent: none).
    pub jerk_limit: Option<f64>,
    /// Stale after this many periods.
    pub watchdog_periods: f64,
    /// Transient faults in a row before a stop.
    pub max_consecutive_faults: u32,
    /// Contact force that stops the platform, N (absent: `7 F` of the machine's force scale,
    /// `controller::machine_scale`: 140 N on the reference platform).
    pub contact_force_limit: Option<f64>,
    /// Time to bring the legs to rest, s.
    pub stop_time: f64,
    /// Near-singular above this condition number.
    pub condition_limit: f64,
    /// Measured leg accelerations above this mark an encoder glitch, m/s^2 (`inf`: no check).
    pub measurement_acceleration_limit: f64,
    /// Limits of the estimated wrench's components `[fx, fy, fz, mx, my, mz]`, N and N m (base
    /// frame, about the platform origin; `inf`: none; absent: none on the forces, `15 M` of the
    /// machine's moment scale on the moments, 100 N m on the reference platform).
    pub wrench_limit: Option<[f64; 6]>,
    /// Deceleration allowed beyond the acceleration limit to keep a leg inside its bounds,
    /// m/s^2.
    pub emergency_deceleration: f64,
}

impl Default for SupervisorSpec {
    fn default() -> Self {
        let d = crate::controller::supervisor::SupervisorParams::default();
        Self {
            velocity_limit: None,
            acceleration_limit: d.rate.acceleration_m_s2,
            jerk_limit: None,
            watchdog_periods: d.watchdog_periods,
            max_consecutive_faults: d.max_consecutive_faults,
            contact_force_limit: None,
            stop_time: d.stop_time_s,
            condition_limit: d.condition_limit,
            measurement_acceleration_limit: d.measurement_acceleration_limit_m_s2,
            wrench_limit: None,
            emergency_deceleration: d.emergency_deceleration_m_s2,
        }
    }
}

impl SupervisorSpec {
    /// The supervisor's parameters on a machine of these scales (validated by the supervisor).
    pub fn params(&self, scale: &MachineScale) -> crate::controller::supervisor::SupervisorParams {
        crate::controller::supervisor::SupervisorParams {
            rate: crate::controller::rate_limit::RateLimits {
                velocity_m_s: match (self.velocity_limit, scale.max_leg_speed_m_s) {
                    // (NaN stays, for the supervisor's check to refuse.)
                    (Some(v), Some(file)) if v > file => file,
                    (Some(v), _) => v,
                    (None, _) => scale.speed_m_s,
                },
                acceleration_m_s2: self.acceleration_limit,
                jerk_m_s3: self.jerk_limit.unwrap_or(f64::INFINITY),
            },
            watchdog_periods: self.watchdog_periods,
            max_consecutive_faults: self.max_consecutive_faults,
            contact_force_limit_n: self
                .contact_force_limit
                .unwrap_or(scale.contact_force_limit_n()),
            stop_time_s: self.stop_time,
            condition_limit: self.condition_limit,
            measurement_acceleration_limit_m_s2: self.measurement_acceleration_limit,
            wrench_component_limits: self.wrench_limit.unwrap_or(scale.wrench_component_limits()),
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
    /// The scenario's (the user's) limits, fields as the platform file's `[limits]`: combined
    /// with the platform file's as their intersection (docs/workspace.md).
    #[serde(default)]
    pub limits: crate::params::LimitParams,
    /// The machine file's `[limits]` (set by `stewart.machine` from the machine file, not
    /// written in a scenario): a layer between the platform file's and the scenario's.
    #[serde(default)]
    pub machine_limits: crate::params::LimitParams,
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
    /// Desired wrench, N and N m, about the compliance centre in the compliance axes (the
    /// base frame about the platform origin by default).
    #[serde(default)]
    pub wrench_desired: [f64; 6],
    /// The compliance centre, m, in the platform frame (default: the platform origin).
    #[serde(default)]
    pub center: [f64; 3],
    /// The impedance's axes: `"base"` (default), `"work"` (the work frame's, the platform
    /// file's `[frames] work`) or `"platform"` (the platform's axes at the reference pose: tool
    /// axes).
    #[serde(default)]
    pub frame: FrameSpec,
    /// Which axes comply (`[x, y, z, rx, ry, rz]`, default all); the others are held stiff.
    #[serde(default = "all_axes")]
    pub selected_axes: [bool; 6],
}

fn all_axes() -> [bool; 6] {
    [true; 6]
}

/// `impedance.frame`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameSpec {
    /// The base frame's axes.
    #[default]
    Base,
    /// The work frame's axes.
    Work,
    /// The platform's axes at the reference pose.
    Platform,
}

/// The estimator section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSpec {
    /// Process noise density of the current filter, A^2/s (absent: the reference platform's
    /// 1e-3 in force terms, scaled with the machine's force scale:
    /// `MachineScale::current_process_noise_a2_per_s`).
    #[serde(default)]
    pub current_process_noise: Option<f64>,
    /// Measurement noise variance of the currents, A^2 (default: the platform's noise std squared).
    pub current_measurement_noise: Option<f64>,
    /// Contact threshold on the estimated force, N (absent: `F / 2` of the machine's force
    /// scale, `controller::machine_scale`: 10 N on the reference platform).
    #[serde(default)]
    pub contact_threshold: Option<f64>,
    /// Leg accelerations from `"positions"` (second differences, as the paper) or
    /// `"drive_velocities"` (differences of the drives' velocities).
    #[serde(default)]
    pub accelerations: AccelerationSpec,
    /// With `"drive_velocities"`: the lag of the drives' reported velocities behind their
    /// positions, s, in `[0, 0.01]` (a drive's velocity filter; 0: no correction); absent:
    /// measured online and corrected (`controller::velocity_lag`).
    #[serde(default)]
    pub velocity_lag: Option<f64>,
    /// The lag of the drives' reported currents, s: the time constant of a drive's first-order
    /// filter on 0x6078 (0, the default: none), undone by inverting the filter
    /// (`controller::current_lag`); at most twice the period, and only at periods up to 5 ms.
    #[serde(default)]
    pub current_lag: f64,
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
    /// the current noise per second at any rate; and by the square of the machine's force
    /// scale over the reference platform's, `MachineScale::force_ratio`.)
    #[serde(default)]
    pub force_noise: Option<f64>,
    /// Time constant of the low-pass on the force the contact flag looks at, s.
    #[serde(default = "default_contact_filter")]
    pub contact_filter: f64,
    /// Deadband of the contact gate per axis `[fx, fy, fz, mx, my, mz]`, N and N m
    /// (`controller::gate`; absent: `0.15 F` and `0.075 M` of the machine's scales, 3 N and
    /// 0.5 N m on the reference platform).
    #[serde(default)]
    pub wrench_deadband: Option<[f64; 6]>,
    /// The gate closes below this fraction of the deadband.
    #[serde(default = "default_close_fraction")]
    pub gate_close_fraction: f64,
    /// Time constant of the gate's easing, s.
    #[serde(default = "default_gate_time_constant")]
    pub gate_time_constant: f64,
    /// Every axis of the gate opens once any is above this many times its deadband (a clear
    /// contact: a push is felt along all of its direction); `inf`: each axis on its own.
    #[serde(default = "default_gate_join")]
    pub gate_join: f64,
    /// The gate's deadband and the contact threshold are at least this many standard
    /// deviations of the estimate (its own uncertainty; 0: the fixed values only).
    #[serde(default = "default_noise_sigmas")]
    pub noise_sigmas: f64,
    /// Online adaptation of friction and offsets (`controller::adaptation`).
    #[serde(default)]
    pub adaptation: AdaptationSpec,
    /// Tare at enable: the estimate's mean over this long becomes its zero, s.
    #[serde(default = "default_start_tare")]
    pub start_tare: f64,
    /// A load the start tare finds by its weight is given its inertia (`load_inertia::LoadInertia`).
    #[serde(default = "default_tare_inertia")]
    pub tare_inertia: bool,
}

fn default_tare_inertia() -> bool {
    true
}

fn default_gate_join() -> f64 {
    crate::controller::gate::DEFAULT_JOIN
}
fn default_close_fraction() -> f64 {
    crate::controller::gate::GateParams::default().close_fraction
}
fn default_noise_sigmas() -> f64 {
    crate::controller::gate::DEFAULT_NOISE_SIGMAS
}
fn default_gate_time_constant() -> f64 {
    crate::controller::gate::GateParams::default().time_constant_s
}

/// The `estimator.adaptation` section (defaults: `AdaptationParams::for_machine`; an absent
/// force, moment or speed is that multiple of the machine's scales, `controller::machine_scale`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptationSpec {
    /// Whether it runs.
    pub enabled: bool,
    /// Window time constant, s.
    pub time_constant: f64,
    /// Prior information, s of each parameter's own excitation over the window (at least at
    /// `reference_speed`).
    pub prior: f64,
    /// Slowest speed the prior's viscous term is weighed at (the window's RMS leg speed if
    /// faster), and that of a calibration started from, m/s (absent: a tenth of the speed
    /// scale, 0.05 m/s on the reference platform).
    pub reference_speed: Option<f64>,
    /// Legs slower than this are not adapted, m/s (absent: a hundredth of the speed scale).
    pub min_speed: Option<f64>,
    /// Adaptation freezes above this estimated force, N (absent: `1.5 F`, 30 N on the
    /// reference platform).
    pub freeze_force: Option<f64>,
    /// ... or above this estimated moment, N m (absent: `1.5 M`, 10 N m on the reference).
    pub freeze_moment: Option<f64>,
    /// No adaptation for this long after a freeze, s.
    pub settle: f64,
    /// Look-back, s: a contact undoes what the samples of the last look-back taught (at
    /// least 20 periods, at most `time_constant / 10`; 0: none).
    pub lookback: f64,
    /// Warm-up: compliance held off while adapting for this long after the start, s.
    pub warmup: f64,
    /// Bounds of the corrections: Coulomb N (absent: `5 F`, 100 N on the reference), viscous
    /// N s/m (absent: five times the file's, or five times `F` at a fifth of the speed scale if
    /// that is more: `5 max(c, F / (0.2 v))`), constant leg force N (absent: `10 F`).
    pub max_coulomb: Option<f64>,
    /// See `max_coulomb`.
    pub max_viscous: Option<f64>,
    /// See `max_coulomb`.
    pub max_offset: Option<f64>,
    /// The freeze's push test: also frozen above this many times the residual's mean
    /// magnitude while free (at least the contact level, at most `freeze_force`); 0: off.
    pub push_level: f64,
    /// Tell a tare's current offsets (leg space) from its payload (wrench) while moving.
    pub static_split: bool,
    /// The learnt friction is trusted up to this many times the learnt RMS leg speed, and
    /// fades beyond (0: no fade).
    pub speed_range: f64,
    /// A leg moving slower than this many times `min_speed` (RMS) is learnt below it, down to
    /// a tenth (0, the default: never; 5 measured).
    pub slow_motion: f64,
    /// Learn a Stribeck (breakaway) term per leg at the file's Stribeck velocity.
    pub stribeck: bool,
    /// The fixed freeze levels are this many times `freeze_force` / `freeze_moment` while a
    /// residual held frozen has shown itself to be the model's friction error (1: no lift).
    pub freeze_lift: f64,
}

impl Default for AdaptationSpec {
    fn default() -> Self {
        let d = AdaptationParams::default();
        Self {
            enabled: d.enabled,
            time_constant: d.time_constant_s,
            prior: d.prior_s,
            reference_speed: None,
            min_speed: None,
            freeze_force: None,
            freeze_moment: None,
            settle: d.settle_s,
            lookback: d.lookback_s,
            warmup: d.warmup_s,
            max_coulomb: None,
            max_viscous: None,
            max_offset: None,
            push_level: d.push_level,
            static_split: d.static_split,
            speed_range: d.speed_range,
            slow_motion: d.slow_motion,
            stribeck: d.stribeck,
            freeze_lift: d.freeze_lift,
        }
    }
}

impl AdaptationSpec {
    /// Parses the section's JSON text (as a scenario's `estimator.adaptation`, for a recording:
    /// `stewart estimate --adaptation`); errors name the field.
    pub fn from_json(text: &str) -> crate::error::Result<Self> {
        super::from_json_with_paths(text)
    }

    /// The adaptation's parameters on a machine of these scales (validated by the estimator
    /// front).
    pub fn params(&self, scale: &MachineScale) -> AdaptationParams {
        let d = AdaptationParams::for_machine(scale);
        AdaptationParams {
            enabled: self.enabled,
            time_constant_s: self.time_constant,
            prior_s: self.prior,
            reference_speed_m_s: self.reference_speed.unwrap_or(d.reference_speed_m_s),
            min_speed_m_s: self.min_speed.unwrap_or(d.min_speed_m_s),
            freeze_force_n: self.freeze_force.unwrap_or(d.freeze_force_n),
            freeze_moment_n_m: self.freeze_moment.unwrap_or(d.freeze_moment_n_m),
            settle_s: self.settle,
            lookback_s: self.lookback,
            warmup_s: self.warmup,
            max_coulomb_n: self.max_coulomb.unwrap_or(d.max_coulomb_n),
            max_viscous_n_s_m: self.max_viscous.unwrap_or(d.max_viscous_n_s_m),
            max_offset_n: self.max_offset.unwrap_or(d.max_offset_n),
            push_level: self.push_level,
            static_split: self.static_split,
            speed_range: self.speed_range,
            slow_motion: self.slow_motion,
            stribeck: self.stribeck,
            freeze_lift: self.freeze_lift,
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
    (crate::controller::observer::LOOP_BANDWIDTH_PER_SAMPLE / t).min(50.0)
}
fn default_force_noise(t: f64) -> f64 {
    3e3 * (1e-3 / t).min(1.0)
}
fn default_contact_filter() -> f64 {
    0.02
}
fn default_start_tare() -> f64 {
    0.0
}

/// Where the estimator's accelerations come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AccelerationSpec {
    /// Second differences of positions (the paper).
    Positions,
    /// Differences of the drives' velocities: the default, stable at any rate (with the
    /// paper's positions the loop oscillates at 50 Hz with m = 20, docs/paper-scenario.md).
    #[default]
    DriveVelocities,
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self {
            current_process_noise: None,
            current_measurement_noise: None,
            contact_threshold: None,
            accelerations: AccelerationSpec::DriveVelocities,
            velocity_lag: None,
            current_lag: 0.0,
            method: MethodSpec::Paper,
            bandwidth: None,
            force_noise: None,
            contact_filter: default_contact_filter(),
            wrench_deadband: None,
            gate_close_fraction: default_close_fraction(),
            gate_time_constant: default_gate_time_constant(),
            gate_join: default_gate_join(),
            noise_sigmas: default_noise_sigmas(),
            adaptation: AdaptationSpec::default(),
            start_tare: default_start_tare(),
            tare_inertia: default_tare_inertia(),
        }
    }
}

impl EstimatorSpec {
    /// The estimator front's parameters from this section, in a loop of period `period_s` (s;
    /// the defaults of `bandwidth` and `force_noise` follow it) on the nominal platform
    /// `nominal` (its current noise sets the default measurement noise). The one place that
    /// turns the section into [`ObserverParams`], in the loop (`controller_params`) and over a
    /// recording (`stewart estimate`, which changes only what has no meaning there: the change
    /// detector on, a release level of its own, a condition limit, the tare at `tare_at`).
    pub fn observer_params(&self, period_s: f64, nominal: &ModelParams) -> ObserverParams {
        let scale = MachineScale::of(nominal);
        let std = nominal.sensing.current_noise_std;
        let r = self
            .current_measurement_noise
            .unwrap_or((std * std).max(1e-8));
        let contact_threshold = self
            .contact_threshold
            .unwrap_or(scale.contact_threshold_n());
        ObserverParams {
            method: match self.method {
                MethodSpec::Paper => Method::Paper {
                    current_process_noise_a2_per_s: self
                        .current_process_noise
                        .unwrap_or(scale.current_process_noise_a2_per_s()),
                },
                MethodSpec::Momentum => Method::Momentum {
                    bandwidth_rad_s: self.bandwidth.unwrap_or(default_bandwidth(period_s)),
                },
                MethodSpec::Kalman => Method::Kalman {
                    force_noise_n2_per_s: self.force_noise.unwrap_or(
                        default_force_noise(period_s) * scale.force_ratio() * scale.force_ratio(),
                    ),
                },
            },
            current_noise_std_a: libm::sqrt(r),
            contact_on_n: contact_threshold,
            contact_off_n: contact_threshold,
            contact_noise_sigmas: self.noise_sigmas,
            contact_time_constant_s: self.contact_filter,
            // The supervisor watches the condition number itself.
            condition_limit: f64::INFINITY,
            use_drive_velocities: self.accelerations == AccelerationSpec::DriveVelocities,
            velocity_lag_s: self.velocity_lag,
            current_lag_s: self.current_lag,
            adaptation: self.adaptation.params(&scale),
            start_tare_s: self.start_tare,
            tare_inertia: self.tare_inertia,
            detect_changes: false,
        }
    }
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
    let scale = MachineScale::of(nominal);
    ControllerParams {
        period_s: controller.period,
        impedance: ImpedanceParams {
            mass: i.mass,
            damping: i.damping,
            stiffness: i.stiffness,
        },
        wrench_desired: Wrench::from(i.wrench_desired),
        compliance: crate::controller::compliance_frame::ComplianceFrame {
            center_platform_m: i.center,
            axes: match i.frame {
                FrameSpec::Base => crate::controller::compliance_frame::ComplianceAxes::Base,
                // The nominal model's frames were checked by `Model::new`.
                FrameSpec::Work => crate::controller::compliance_frame::ComplianceAxes::Work(
                    crate::frames::Frames::from_params(&nominal.frames)
                        .unwrap_or_default()
                        .work_base
                        .rotation
                        .into_inner(),
                ),
                FrameSpec::Platform => {
                    crate::controller::compliance_frame::ComplianceAxes::Platform
                }
            },
            selected: i.selected_axes,
        },
        estimator: estimator.observer_params(controller.period, nominal),
        gate: GateParams {
            deadband: estimator.wrench_deadband.unwrap_or(scale.gate_deadband()),
            close_fraction: estimator.gate_close_fraction,
            time_constant_s: estimator.gate_time_constant,
            noise_sigmas: estimator.noise_sigmas,
            join: estimator.gate_join,
        },
        leg_margin_m: controller.leg_margin,
        user_limits: controller.limits,
        machine_limits: controller.machine_limits,
        fk: FkSettings::default(),
        compliance_enabled: controller.compliance,
        workspace: crate::controller::WorkspaceLimits {
            box_min_m: controller.workspace_min.unwrap_or([f64::NEG_INFINITY; 3]),
            box_max_m: controller.workspace_max.unwrap_or([f64::INFINITY; 3]),
            max_tilt_rad: controller.max_tilt.unwrap_or(core::f64::consts::PI),
        },
    }
}
