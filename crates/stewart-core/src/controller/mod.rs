//! The compliance controller: the code a real machine runs once per sample.
//!
//! Measured leg positions -> forward kinematics -> the wrench estimator front
//! ([`observer::WrenchObserver`]: the paper's method or an observer, with online adaptation)
//! -> the contact gate ([`gate`]) -> admittance ->
//! compliant pose -> inverse kinematics -> leg position and velocity commands for position-mode
//! drives. Params are validated when set; `update` allocates nothing, never panics and never
//! logs.

pub mod adaptation;
pub mod admittance;
pub mod command_guard;
pub mod compliance_frame;
pub mod current_lag;
pub mod estimator;
pub mod freeze;
pub mod friction_evidence;
pub mod gate;
pub mod kalman;
mod load_inertia;
pub mod machine_scale;
pub mod momentum;
pub mod observer;
pub mod rate_limit;
pub mod supervisor;
pub mod tare_rise;
mod tare_weight;
pub mod velocity_lag;
pub mod wrench_kalman;
pub mod wrench_map;

#[cfg(test)]
mod commit_tests;

use crate::data::Data;
use crate::error::{Error, Result};
use crate::forward_kinematics::{forward_kinematics, FkSettings};
use crate::kinematics::{leg_accelerations, update_velocity, update_velocity_stage};
use crate::model::Model;
use crate::pose::{PerLeg, Pose, Twist, TwistRate, Wrench};
use admittance::{Admittance, ImpedanceParams};
use compliance_frame::ComplianceFrame;
use gate::{ContactGate, GateParams};
use nalgebra::Vector3;
use observer::{EstimatorInput, Method, ObserverParams, WrenchObserver};

/// The largest momentum-observer bandwidth a loop is built with, times the period (rad per
/// sample): above it the controller is refused (`estimator.bandwidth`).
pub const MAX_MOMENTUM_BANDWIDTH_PER_SAMPLE: f64 = 0.5;

/// Where the estimator's leg accelerations come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AccelerationSource {
    /// Second differences of the measured leg positions, as the paper does.
    Positions,
    /// Differences of the leg velocities the drives report (their encoder differences at the
    /// drive's own rate): over each period the exact mean acceleration, matching the drives'
    /// period-averaged current at any sample rate.
    DriveVelocities,
}

/// Validated parameters of the controller; swapped whole between samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerParams {
    /// Sample period T, s (1e-5 .. 1).
    pub period_s: f64,
    /// The impedance (equation 38), at the compliance centre in the compliance axes.
    pub impedance: ImpedanceParams,
    /// Where the impedance acts: its centre, axes and selected axes.
    pub compliance: ComplianceFrame,
    /// Desired wrench `W_d`, N and N m, about the compliance centre in the compliance axes
    /// (equation 38's F_d; the base frame about the platform origin by default): added to the
    /// estimate.
    pub wrench_desired: Wrench,
    /// The estimator front's settings (method, noise, contact thresholds, adaptation).
    pub estimator: ObserverParams,
    /// The gate between the estimate and the admittance.
    pub gate: GateParams,
    /// Leg commands are kept this far inside the stroke, m.
    pub leg_margin_m: f64,
    /// The scenario's (user's) limits on top of the platform file's (their intersection holds
    /// the compliant pose: joint cones and leg distance).
    pub user_limits: crate::params::LimitParams,
    /// The machine file's limits, a layer between the platform file's and the user's.
    pub machine_limits: crate::params::LimitParams,
    /// Forward kinematics settings.
    pub fk: FkSettings,
    /// Whether the estimate drives the admittance (false: pure position control).
    pub compliance_enabled: bool,
    /// Soft limits of the compliant pose besides the legs' strokes.
    pub workspace: WorkspaceLimits,
}

/// A box for the platform origin (base frame, m) and a largest tilt of the platform's z axis
/// from the base's (rad); the compliant pose is held inside them (see `Controller::update`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspaceLimits {
    /// Lower corner of the box, m.
    pub box_min_m: [f64; 3],
    /// Upper corner of the box, m.
    pub box_max_m: [f64; 3],
    /// Largest tilt, rad.
    pub max_tilt_rad: f64,
}

impl Default for WorkspaceLimits {
    /// No limits beyond the legs.
    fn default() -> Self {
        Self {
            box_min_m: [f64::NEG_INFINITY; 3],
            box_max_m: [f64::INFINITY; 3],
            max_tilt_rad: core::f64::consts::PI,
        }
    }
}

impl WorkspaceLimits {
    /// Whether a pose is inside.
    pub fn contains(&self, pose: &Pose) -> bool {
        let p = pose.position_base;
        let z = pose.rotation * Vector3::z();
        let tilt = libm::acos(z.z.clamp(-1.0, 1.0));
        (0..3).all(|k| p[k] >= self.box_min_m[k] && p[k] <= self.box_max_m[k])
            && tilt <= self.max_tilt_rad
    }
}

impl ControllerParams {
    /// The paper's simulation settings (section 3) at a period: m = 20, b = 300, k = 500 on
    /// every axis, no desired wrench, a current filter for the reference platform's noise.
    pub fn paper(period_s: f64) -> Self {
        Self {
            period_s,
            impedance: ImpedanceParams::uniform(20.0, 300.0, 500.0),
            compliance: ComplianceFrame::default(),
            wrench_desired: Wrench::zeros(),
            estimator: ObserverParams {
                method: Method::Paper {
                    current_process_noise_a2_per_s: 1e-3,
                },
                current_noise_std_a: 0.03,
                contact_on_n: 10.0,
                contact_off_n: 10.0,
                contact_noise_sigmas: gate::DEFAULT_NOISE_SIGMAS,
                // The contact flag looks at the force low-passed over 20 ms.
                contact_time_constant_s: 0.02,
                // The supervisor watches the condition number itself.
                condition_limit: f64::INFINITY,
                use_drive_velocities: false,
                velocity_lag_s: None,
                current_lag_s: 0.0,
                adaptation: adaptation::AdaptationParams::default(),
                start_tare_s: 0.0,
                tare_inertia: true,
                detect_changes: false,
            },
            gate: GateParams::default(),
            leg_margin_m: 0.01,
            user_limits: crate::params::LimitParams::default(),
            machine_limits: crate::params::LimitParams::default(),
            fk: FkSettings::default(),
            compliance_enabled: true,
            workspace: WorkspaceLimits::default(),
        }
    }

    /// Refuses out-of-range values, naming the field.
    pub fn validate(&self, model: &Model) -> Result<()> {
        let bad = |field: &'static str, value: f64, rule: &'static str| {
            Err(Error::InvalidParameter { field, value, rule })
        };
        if !(self.period_s.is_finite() && self.period_s >= 1e-5 && self.period_s <= 1.0) {
            return bad("controller.period", self.period_s, "must be in [1e-5, 1] s");
        }
        self.impedance.validate()?;
        if !self.wrench_desired.iter().all(|v| v.is_finite()) {
            return bad("impedance.wrench_desired", f64::NAN, "must be finite");
        }
        let on = self.estimator.contact_on_n;
        if !(on.is_finite() && on >= 0.0) {
            return bad("estimator.contact_threshold", on, "must be finite and >= 0");
        }
        self.estimator.validate()?;
        if let Method::Momentum { bandwidth_rad_s } = self.estimator.method {
            // Near one period's worth, the observer is a one-sample difference: the noise of
            // each current report passes unfiltered (at 50 Hz and 50 rad/s it tripped the
            // contact limit in free motion), and with a quiet current sensor the loop itself
            // diverges (measured at bandwidth * period = 1 at 50 Hz and 1 kHz; 0.4 rings at
            // 50 Hz, 0.15 is the default's bound: docs/estimation.md).
            if !(bandwidth_rad_s * self.period_s <= MAX_MOMENTUM_BANDWIDTH_PER_SAMPLE) {
                return bad(
                    "estimator.bandwidth",
                    bandwidth_rad_s,
                    "above what the period allows: needs bandwidth * period <= 0.5",
                );
            }
        }
        self.gate.validate()?;
        self.compliance.validate()?;
        self.user_limits.validate()?;
        self.machine_limits.validate()?;
        let stroke = model.max_length_m - model.min_length_m;
        if !(self.leg_margin_m.is_finite()
            && self.leg_margin_m >= 0.0
            && 2.0 * self.leg_margin_m < stroke)
        {
            return bad(
                "controller.leg_margin",
                self.leg_margin_m,
                "must be >= 0 and below half the stroke",
            );
        }
        let w = &self.workspace;
        if let Some(k) = (0..3).find(|&k| !(w.box_min_m[k] < w.box_max_m[k])) {
            return bad(
                "controller.workspace_min",
                w.box_min_m[k],
                "must be below controller.workspace_max on every axis",
            );
        }
        if !(w.max_tilt_rad > 0.0) {
            return bad("controller.max_tilt", w.max_tilt_rad, "must be > 0 rad");
        }
        if !(self.fk.tolerance_m.is_finite() && self.fk.tolerance_m > 0.0) {
            return bad(
                "controller.fk_tolerance",
                self.fk.tolerance_m,
                "must be finite and > 0",
            );
        }
        Ok(())
    }
}

/// What a machine measures and wants, once per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerInputs {
    /// Sample time, s.
    pub time_s: f64,
    /// Leg lengths from the encoders, joint centre to joint centre, m.
    pub leg_lengths_m: PerLeg,
    /// Motor currents reported by the drives (averaged over the period), A.
    pub motor_currents_a: PerLeg,
    /// Leg velocities reported by the drives, m/s (used with
    /// [`AccelerationSource::DriveVelocities`]).
    pub leg_rates_m_s: PerLeg,
    /// Reference pose.
    pub pose_ref: Pose,
    /// Reference twist `[v; omega]`, base frame, m/s and rad/s.
    pub twist_ref: Twist,
    /// Reference twist rate, base frame, m/s^2 and rad/s^2 (acceleration feedforward).
    pub twist_rate_ref: TwistRate,
}

/// What the controller sends and reports, once per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerOutputs {
    /// Leg position commands for the drives, m (within the stroke less the margin).
    pub leg_position_cmd_m: PerLeg,
    /// Leg velocity commands (feedforward), m/s; zero for a leg held at its limit.
    pub leg_velocity_cmd_m_s: PerLeg,
    /// Leg acceleration commands (feedforward for the drives' interpolation), m/s^2; zero for a
    /// leg held at its limit.
    pub leg_acceleration_cmd_m_s2: PerLeg,
    /// The compliant pose the commands realize.
    pub pose_compliant: Pose,
    /// The compliant twist, base frame.
    pub twist_compliant: Twist,
    /// The measured pose (forward kinematics of the encoders).
    pub pose_measured: Pose,
    /// Upper bound of the scaled Jacobian's 2-norm condition number at the measured pose
    /// ([`crate::kinematics::condition_bound`], from forward kinematics; NaN when its check is
    /// off).
    pub condition_measured: f64,
    /// Estimated external wrench, base frame, about the platform origin, N and N m.
    pub wrench_est: Wrench,
    /// The estimate moved to the compliance centre, in the compliance axes, through the
    /// contact gate: what the admittance saw (before the desired wrench and the axis
    /// selection), N and N m. The base frame about the platform origin by default.
    pub wrench_gated: Wrench,
    /// One standard deviation of the estimate from the estimator's own noise model (legs
    /// independent), base frame, N and N m; infinite until the estimate is ready.
    pub wrench_sigma: Wrench,
    /// The estimator's adaptation has a correction at its bound.
    pub adaptation_runaway: bool,
    /// The adaptation's warm-up is under way (`estimator.adaptation.warmup`): compliance is
    /// held off and the estimate is still being learnt (errors of 100 N and more on a machine
    /// far from its file), so the supervisor does not stop on it (docs/safety.md).
    pub warming_up: bool,
    /// Filtered motor currents, A.
    pub currents_filtered_a: PerLeg,
    /// Model motor currents, A.
    pub currents_model_a: PerLeg,
    /// Estimated force above the contact threshold.
    pub contact: bool,
    /// At least one leg command was clamped to the stroke, or the admittance was held at a
    /// soft limit.
    pub clamped: bool,
    /// The reference itself put a leg command outside the stroke less the margin (an
    /// unreachable reference): that command is held on the bound.
    pub reference_clamped: bool,
}

/// The compliance controller (params + state).
#[derive(Debug, Clone)]
pub struct Controller {
    model: Model,
    params: ControllerParams,
    /// Two workspaces, used in turn: forward kinematics fills `data[current]` at the measured
    /// pose, and the estimator front uses that stage as it is; the method evaluates at the last
    /// sample's pose in the other, which holds that sample's stage (and its Jacobian's
    /// factors) from then, and the compliant pose is worked out there after. A successful
    /// update swaps them (`current`).
    data: [Data; 2],
    /// Which of `data` the next forward kinematics fills.
    current: usize,
    estimator: WrenchObserver,
    /// What an update may change of `estimator`, kept at its start to be put back if it fails
    /// (`WrenchObserver::copy_changing`; a workspace: its value between updates means
    /// nothing).
    saved: WrenchObserver,
    gate: ContactGate,
    admittance: Admittance,
    /// The platform file's joint and leg limits, for the compliant pose.
    reach: crate::workspace::Reach,
    /// What the limit check of the compliant pose remembers from the last (a cache: the leg
    /// distances, computed again only where they may have come near the limit).
    clearance: crate::workspace::Clearance,
    last_pose: Pose,
    /// The measured pose's motion over the last interval, if it was a regular one (one period,
    /// no sample held back): its translation, m, and rotation `R_k R_(k-1)^T`, base frame. The
    /// next forward kinematics starts from it carried on once more, a warm start to second
    /// order in the period (same tolerance, fewer Newton steps).
    last_motion: Option<(Vector3<f64>, nalgebra::Matrix3<f64>)>,
    last_time_s: f64,
    /// The last sample's reference pose, for the twist it commands where the caller gives
    /// poses only ([`Controller::commanded_twist`]).
    last_pose_ref: Option<Pose>,
}

impl Controller {
    /// A controller on the controller's own model of the platform (which may differ from the
    /// machine). Refuses invalid params.
    pub fn new(model: Model, params: ControllerParams) -> Result<Self> {
        params.validate(&model)?;
        let estimator = Self::observer(&params, &model)?;
        Ok(Self {
            data: [model.data(), model.data()],
            current: 0,
            saved: estimator,
            estimator,
            gate: ContactGate::new(params.gate),
            admittance: Admittance::new(&params.impedance, params.period_s)?,
            reach: Self::reach(&model, &params),
            clearance: crate::workspace::Clearance::new(),
            last_pose: model.home,
            last_motion: None,
            last_time_s: f64::NAN,
            last_pose_ref: None,
            model,
            params,
        })
    }

    /// The limits the compliant pose is held to: the platform file's, the machine file's and
    /// the user's.
    fn reach(model: &Model, params: &ControllerParams) -> crate::workspace::Reach {
        use crate::workspace::Layer;
        crate::workspace::Reach::layered(
            model,
            &[
                (Layer::Machine, params.machine_limits),
                (Layer::Scenario, params.user_limits),
            ],
        )
    }

    /// The estimator front for `params`, enabled without contact.
    fn observer(params: &ControllerParams, model: &Model) -> Result<WrenchObserver> {
        let mut o = WrenchObserver::new(
            params.estimator.in_loop(params.period_s, model),
            params.period_s,
            model,
        )?;
        // Enabled without contact: within the contact threshold (at least 1 N).
        o.start_unloaded(params.estimator.contact_on_n.max(1.0));
        Ok(o)
    }

    /// The estimator front (its adaptation's corrections).
    pub fn estimator(&self) -> &WrenchObserver {
        &self.estimator
    }

    /// The controller's model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The active params.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Swaps the params whole between samples; refused (and the old ones kept) if invalid. The
    /// admittance keeps its offset and rate, so the change causes no jump.
    pub fn set_params(&mut self, params: ControllerParams) -> Result<()> {
        params.validate(&self.model)?;
        let mut adm = self.admittance;
        adm.set_params(&params.impedance, params.period_s)?;
        if params.period_s != self.params.period_s || params.estimator != self.params.estimator {
            let learnt = self.estimator.corrections();
            self.estimator = Self::observer(&params, &self.model)?;
            // What the adaptation learnt is the machine's, not the settings'.
            self.estimator
                .start_adaptation_from(&learnt, params.estimator.adaptation.time_constant_s);
        }
        if params.gate != self.params.gate {
            self.gate.set_params(params.gate);
        }
        if params.user_limits != self.params.user_limits
            || params.machine_limits != self.params.machine_limits
        {
            self.reach = Self::reach(&self.model, &params);
        }
        self.admittance = adm;
        self.params = params;
        Ok(())
    }

    /// Back to the initial state: no offset, estimator history cleared (what its adaptation
    /// learnt kept), FK from `pose`.
    pub fn reset(&mut self, pose: &Pose) {
        self.estimator.reset();
        self.estimator.restart_tare();
        self.gate.reset();
        self.admittance.reset();
        self.last_pose = *pose;
        self.last_motion = None;
        self.last_time_s = f64::NAN;
        self.last_pose_ref = None;
    }

    /// The twist the reference commands at this sample (`[v; omega]`, base frame, m/s and
    /// rad/s): the reference pose's change since the last sample over `dt_s` (zero on the
    /// first). From the poses, not `twist_ref`, so that a caller that gives poses only (a
    /// replay of a recording) runs the same controller as one that gives twists too. The
    /// adaptation learns only from motion the reference commands
    /// ([`adaptation::Adaptation::update_with_split`]).
    fn commanded_twist(&self, inputs: &ControllerInputs, dt_s: f64) -> Twist {
        match &self.last_pose_ref {
            Some(last) => last.twist_to(&inputs.pose_ref, dt_s),
            None => Twist::zeros(),
        }
    }

    /// Where forward kinematics starts: the last measured pose, carried on by its last motion
    /// when the sample follows the last one by about a period (a linear extrapolation: its
    /// error is of order `a T^2` instead of `v T`, so a Newton step less at 1 kHz).
    fn fk_guess(&self, since_s: f64) -> Pose {
        match self.last_motion {
            Some((dp, rd)) if since_s > 0.0 && since_s <= 1.5 * self.params.period_s => {
                let rotation = crate::forward_kinematics::orthonormalized(
                    &nalgebra::Rotation3::from_matrix_unchecked(
                        rd * self.last_pose.rotation.matrix(),
                    ),
                );
                Pose::new(self.last_pose.position_base + dp, rotation)
            }
            _ => self.last_pose,
        }
    }

    /// One sample. Errors (forward kinematics not converging, a singular Jacobian) leave the
    /// state as it was, so the caller can hold the last command.
    pub fn update(&mut self, inputs: &ControllerInputs) -> Result<ControllerOutputs> {
        let since = inputs.time_s - self.last_time_s;
        let guess = self.fk_guess(since);
        let commanded = self.commanded_twist(inputs, since);
        let model = &self.model;
        let (now, work) = {
            let (a, b) = self.data.split_at_mut(1);
            if self.current == 0 {
                (&mut a[0], &mut b[0])
            } else {
                (&mut b[0], &mut a[0])
            }
        };
        let fk = forward_kinematics(model, now, &inputs.leg_lengths_m, &guess, &self.params.fk)?;
        let pose_measured = fk.pose;
        // The estimator differences over the real interval since the last accepted sample: a
        // sample the supervisor held back (a glitch, a NaN) makes it two periods, not one.
        let period = self.params.period_s;
        let dt = if since > 0.0 && since <= 10.0 * period {
            since
        } else {
            period
        };
        // The estimator is updated in place, what this sample may change of it kept to be put
        // back if anything below fails: the state changes only when the whole update
        // succeeds. (Not the whole observer, 9 kB, but the parts a sample can change: without
        // its settings, and the tare's window and the static split's sums only while they are
        // in use: `WrenchObserver::copy_changing`.)
        let changing = self.estimator.changing();
        WrenchObserver::copy_changing(&self.estimator, &mut self.saved, changing);
        if self.last_time_s.is_finite() && !(since > 0.0 && since <= 1.5 * period) {
            // A sample held back in between: the drives' currents cover the last period only.
            self.estimator.resync();
        }
        let est = match self.estimator.update_staged(
            model,
            now,
            Some(&mut *work),
            &EstimatorInput {
                pose: pose_measured,
                leg_lengths_m: inputs.leg_lengths_m,
                leg_rates_m_s: Some(inputs.leg_rates_m_s),
                currents_a: inputs.motor_currents_a,
                dt_s: dt,
                reference_twist_base: Some(commanded),
            },
        ) {
            Ok(est) => est,
            Err(e) => {
                WrenchObserver::copy_changing(&self.saved, &mut self.estimator, changing);
                return Err(e);
            }
        };
        let wrench_est = est.wrench_base;
        let contact = est.contact;
        // What the admittance sees: the estimate moved to the compliance centre and turned
        // into its axes, through the contact gate, plus the desired wrench; the axes not
        // selected see nothing.
        let frame = self.params.compliance;
        let pose_ref = &inputs.pose_ref;
        let wrench_center = frame.wrench_at_center(&wrench_est, &pose_measured, pose_ref);
        let sigma_center = frame.sigma_at_center(&est.sigma_base, &pose_measured, pose_ref);
        let mut gate = self.gate;
        let wrench_gated = gate.update(&wrench_center, &sigma_center, dt);
        let mut input = wrench_gated + self.params.wrench_desired;
        for k in 0..6 {
            if !frame.selected[k] {
                input[k] = 0.0;
            }
        }

        let mut admittance = self.admittance;
        let lo = model.min_length_m + self.params.leg_margin_m;
        let hi = model.max_length_m - self.params.leg_margin_m;
        let mut at_limit = false;
        // Whether `work` holds the position stage at the compliant pose already.
        let mut at_compliant = false;
        // Compliance waits for the tare and the adaptation's warm-up, if one is set.
        let compliant = self.params.compliance_enabled
            && !self.estimator.warming_up()
            && !self.estimator.taring();
        if compliant {
            admittance.step(&input);
            let workspace = self.params.workspace;
            // Limit-aware admittance with anti-windup: if the compliant pose would take a leg
            // past its soft limit (or leave the workspace box or tilt, or take a leg beyond its
            // joint cones or too close to another: the platform file's limits, as a move is
            // checked), the offset is pulled back (by bisection on its scale) to the largest
            // that keeps every leg inside, and its rate is zeroed; the admittance does not
            // integrate beyond the limit, so it leaves the limit as soon as the push ends.
            let reach = &self.reach;
            let clearance = &mut self.clearance;
            let mut inside = |data: &mut Data, scale: f64| {
                let e = admittance.offset().map(|v| v * scale);
                let pose = frame.pose(pose_ref, &e);
                crate::kinematics::update_position(model, data, &pose);
                data.leg_lengths_m
                    .as_slice()
                    .iter()
                    .all(|&l| l >= lo && l <= hi)
                    && workspace.contains(&pose)
                    && crate::workspace::joints_and_legs_clear_remembered(
                        model, reach, data, clearance,
                    )
            };
            // Inside as it is: `data` holds the position stage at the compliant pose.
            at_compliant = inside(work, 1.0);
            if !at_compliant && inside(work, 0.0) {
                let (mut ok, mut bad) = (0.0, 1.0);
                for _ in 0..30 {
                    let mid = 0.5 * (ok + bad);
                    if inside(work, mid) {
                        ok = mid;
                    } else {
                        bad = mid;
                    }
                }
                admittance.hold_scaled(ok);
                at_limit = true;
            }
        }
        let e = admittance.offset();
        let e_dot = admittance.rate();
        let e_ddot = if at_limit {
            [0.0; 6]
        } else {
            admittance.acceleration(&input, compliant)
        };
        let pose_compliant = frame.pose(pose_ref, &e);
        let twist_compliant = frame.twist(pose_ref, &pose_compliant, &inputs.twist_ref, &e_dot);
        let twist_rate_compliant = frame.twist_rate(
            pose_ref,
            &pose_compliant,
            &inputs.twist_ref,
            &inputs.twist_rate_ref,
            &twist_compliant,
            &e_ddot,
        );
        if at_compliant {
            // The limit check just filled the position stage at this very pose (the offset
            // scaled by 1.0: the same pose bit for bit).
            update_velocity_stage(work, &twist_compliant);
        } else {
            update_velocity(model, work, &pose_compliant, &twist_compliant);
        }
        let mut acc = leg_accelerations(work, &twist_rate_compliant);
        let mut cmd = work.leg_lengths_m;
        let mut vel = work.leg_rates_m_s;
        let mut clamped = false;
        for i in 0..6 {
            if !(cmd[i] >= lo && cmd[i] <= hi) {
                cmd[i] = cmd[i].clamp(lo, hi);
                vel[i] = 0.0;
                acc[i] = 0.0;
                clamped = true;
            }
        }
        // (Over the arrays, without a branch per entry: nalgebra's iterators and a chain of
        // them cost some 10 instructions an entry here.)
        let finite = (0..6).fold(true, |ok, i| {
            ok & cmd[i].is_finite() & vel[i].is_finite() & acc[i].is_finite()
        });
        if !finite {
            WrenchObserver::copy_changing(&self.saved, &mut self.estimator, changing);
            return Err(Error::InvalidInput {
                what: "pose_ref",
                rule: "gives non-finite leg commands",
            });
        }
        // Commit the rest of the state only once everything succeeded.
        self.current = 1 - self.current;
        self.gate = gate;
        self.admittance = admittance;
        let regular = self.last_time_s.is_finite() && since > 0.0 && since <= 1.5 * period;
        self.last_motion = regular.then(|| {
            (
                pose_measured.position_base - self.last_pose.position_base,
                pose_measured.rotation.matrix() * self.last_pose.rotation.matrix().transpose(),
            )
        });
        self.last_pose = pose_measured;
        self.last_time_s = inputs.time_s;
        self.last_pose_ref = Some(inputs.pose_ref);
        Ok(ControllerOutputs {
            leg_position_cmd_m: cmd,
            leg_velocity_cmd_m_s: vel,
            leg_acceleration_cmd_m_s2: acc,
            pose_compliant,
            twist_compliant,
            pose_measured,
            condition_measured: fk.condition,
            wrench_est,
            wrench_gated,
            wrench_sigma: est.sigma_base,
            adaptation_runaway: est.adaptation_runaway,
            warming_up: self.estimator.warming_up(),
            currents_filtered_a: est.currents_filtered_a,
            currents_model_a: est.currents_model_a,
            contact,
            clamped: clamped || at_limit,
            reference_clamped: clamped,
        })
    }
}
