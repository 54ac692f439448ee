//! The closed loop: the machine integrated at its step, the controller sampled at its period,
//! one log row per controller sample.
//!
//! Between samples each drive follows its commands extrapolated with their feedforward,
//! `l_cmd + v_cmd dt + a_cmd dt^2 / 2` and `v_cmd + a_cmd dt` (`dt = t - t_k`), as an
//! interpolating position mode does. (With velocity alone the command is only piecewise linear:
//! its velocity steps at every sample make the drive current ripple in step with the sampling,
//! and a current sampled at the end of each period then reads an acceleration's share low, a
//! bias the estimator sees as a phantom inertia of some 50 kg.) If the
//! controller refuses a sample (forward kinematics not converging), the drives hold the last
//! commands and the row says so.

use super::drive::DriveParams;
use super::plant::Plant;
use super::scenario::{FaultSpec, Scenario};
use crate::controller::supervisor::{SupervisedController, SupervisedOutputs, SupervisorState};
use crate::controller::{Controller, ControllerInputs, ControllerOutputs};
use crate::error::Result;
use crate::model::Model;
use crate::pose::{PerLeg, Pose, Wrench};
use nalgebra::Vector3;

/// Names of the log columns, with their units after the last underscore group (`_m`, `_rad`,
/// `_n`, `_nm`, `_a`, `_m_s`, `_s`; flags are 0/1). Orientations are rotation vectors (rad, base
/// frame): singularity-free, unlike ZXZ angles at home.
pub fn log_columns() -> Vec<String> {
    let mut c = vec!["time_s".to_string()];
    for prefix in ["ref", "meas", "comp", "true"] {
        for a in ["x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad"] {
            c.push(format!("{prefix}_{a}"));
        }
    }
    // The compliance centre (impedance.center) and the tool point (the platform file's
    // [frames] tool), base frame; the platform origin by default.
    for prefix in ["ref_center", "true_center", "ref_tool", "true_tool"] {
        for a in ["x_m", "y_m", "z_m"] {
            c.push(format!("{prefix}_{a}"));
        }
    }
    // The tool frame T's pose in the work frame W (position m and rotation vector rad, in W's
    // axes): what a reference of the tool in W commands; the platform's pose by default.
    for prefix in ["ref_tool_w", "true_tool_w"] {
        for a in ["x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad"] {
            c.push(format!("{prefix}_{a}"));
        }
    }
    for prefix in ["applied", "est", "gated", "sigma"] {
        for a in ["fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm"] {
            c.push(format!("{prefix}_{a}"));
        }
    }
    for (name, unit) in [
        ("leg_length", "m"),
        ("leg_cmd", "m"),
        ("leg_vel_cmd", "m_s"),
        ("leg_acc_cmd", "m_s2"),
        ("leg_rate", "m_s"),
        ("current_raw", "a"),
        ("current_filtered", "a"),
        ("current_model", "a"),
    ] {
        for i in 1..=6 {
            c.push(format!("{name}_{i}_{unit}"));
        }
    }
    for (name, unit) in [
        ("adapt_coulomb", "n"),
        ("adapt_viscous", "n_s_m"),
        ("adapt_offset", "n"),
        ("adapt_stribeck", "n"),
        ("adapt_split", "n"),
    ] {
        for i in 1..=6 {
            c.push(format!("{name}_{i}_{unit}"));
        }
    }
    // The tared load's fitted inertia along the base axes (`controller::tare_weight`).
    for a in ["x", "y", "z"] {
        c.push(format!("adapt_load_mass_{a}_kg"));
    }
    // The drives' velocity lag the estimate corrected (`controller::velocity_lag`).
    c.push("velocity_lag_s".into());
    c.extend([
        "contact".into(),
        "clamped".into(),
        "reference_unreachable".into(),
        "rate_limited".into(),
        "cmd_limited".into(),
        "emergency_brake".into(),
        "controller_ok".into(),
        "supervisor_state".into(),
    ]);
    c
}

/// The most log rows a [`Simulation`] reserves up front (a longer run's log grows as it is
/// written, unless cleared: [`Simulation::clear_log`]).
pub const LOG_RESERVE_ROWS: usize = 1 << 14;

fn push_pose(row: &mut Vec<f64>, p: &Pose) {
    row.extend(p.position_base.iter());
    row.extend(crate::orientation::rotation_log(&p.rotation).iter());
}

/// A closed-loop run in progress.
#[derive(Debug, Clone)]
pub struct Simulation {
    scenario: Scenario,
    plant: Plant,
    controller: SupervisedController,
    home: [f64; 6],
    stuck: Vec<Option<f64>>,
    drive_fault: bool,
    substeps: usize,
    step_s: f64,
    samples_done: usize,
    samples_total: usize,
    last: Option<ControllerOutputs>,
    /// The estimate that made the supervisor stop at this sample, logged as its `est_*`
    /// (the controller's outputs are not, the sample not having run).
    stop_wrench: Option<crate::pose::Wrench>,
    cmd_pos: PerLeg,
    cmd_vel: PerLeg,
    cmd_acc: PerLeg,
    /// Consecutive periods without a command reaching the drives.
    missed: u32,
    /// This sample's limits (what the supervisor's last stage reported).
    limited: crate::controller::command_guard::Limited,
    /// This sample's controller clamp flags (admittance or legs; the reference's own).
    clamped: (bool, bool),
    log: Vec<f64>,
    columns: usize,
}

impl Simulation {
    /// Validates the scenario, builds the machine (the nominal model with the mismatch) and the
    /// controller (on the nominal model), both starting at the reference pose at t = 0.
    /// A scenario that names the machine's own file (`plant.platform`) needs
    /// [`Simulation::on_plant`].
    pub fn new(nominal: &Model, scenario: Scenario) -> Result<Self> {
        Self::with_machine(nominal, None, scenario)
    }

    /// As [`Simulation::new`], with the machine built from its own model (`machine`, the
    /// platform file `plant.platform` names; the mismatch applied on top) while the controller
    /// runs on `nominal`: a calibrated file against the machine it was fitted on, or a machine
    /// whose geometry is not the file's. The machine enables where its legs are: at the leg
    /// lengths the controller's model gives the reference's pose at t = 0, at the pose its own
    /// geometry gives them (forward kinematics; the same pose when the geometries agree).
    pub fn on_plant(nominal: &Model, machine: &Model, scenario: Scenario) -> Result<Self> {
        Self::with_machine(nominal, Some(machine), scenario)
    }

    /// [`Simulation::on_plant`] with the machine's own model if there is one, else
    /// [`Simulation::new`]: what a caller holding an optional `plant.platform` calls.
    pub fn with_machine(
        nominal: &Model,
        machine: Option<&Model>,
        mut scenario: Scenario,
    ) -> Result<Self> {
        scenario.bind_frames(nominal)?;
        scenario.validate()?;
        let payload = scenario.mismatch.payload_mass;
        let machine_mass = machine.unwrap_or(nominal).params.platform.mass;
        if !(machine_mass + payload > 0.0) {
            return Err(crate::error::Error::InvalidParameter {
                field: "mismatch.payload_mass",
                value: payload,
                rule: "the machine's platform mass (the file's plus this) must be > 0",
            });
        }
        let h = nominal.params.home.position;
        let e = nominal.params.home.euler_zxz;
        let home = [h[0], h[1], h[2], e[0], e[1], e[2]];
        let (pose0, twist0, rate0) = scenario.reference_at(0.0, &home);
        let (plant_model, pose_machine) = scenario.plant_start(nominal, machine, &pose0)?;
        let params = scenario.controller_params(&nominal.params);
        let controller = SupervisedController::new(
            Controller::new(nominal.clone(), params)?,
            scenario.supervisor_params(&nominal.params),
        )?;
        // Point-to-point moves are checked before they start, as on a machine.
        scenario.check_moves(nominal, &home, scenario.controller.period)?;
        let mut data = nominal.data();
        crate::kinematics::update_position(nominal, &mut data, &pose0);
        // The machine starts on the reference: one whose legs are outside the stroke less the
        // margin there is a machine the supervisor would never enable (and a plant outside its
        // stroke is not a machine).
        let margin = params.leg_margin_m;
        let (lo, hi) = (nominal.min_length_m + margin, nominal.max_length_m - margin);
        if !data.leg_lengths_m.iter().all(|&l| l >= lo && l <= hi) {
            return Err(crate::error::Error::InvalidInput {
                what: "reference",
                rule: "at t = 0 puts a leg outside the stroke less the margin: the machine cannot start there",
            });
        }
        let drive: DriveParams = scenario.plant.drive;
        let plant = Plant::new(
            plant_model,
            drive,
            pose_machine,
            twist0,
            rate0,
            PerLeg::from(scenario.mismatch.current_offset),
            scenario.plant.seed,
            scenario.plant.step,
        )?
        .with_integrator(
            scenario.plant.integrator,
            scenario.plant.body_ticks(scenario.controller.period),
            scenario.wrench_depends_on_pose(),
        )?
        .with_current_report(scenario.plant.current_report)
        .with_stribeck(scenario.plant_stribeck()?);
        let step_s = scenario.plant.step;
        let substeps = libm::round(scenario.controller.period / step_s) as usize;
        let samples_total =
            libm::floor(scenario.duration / scenario.controller.period + 1e-9) as usize + 1;
        let columns = log_columns().len();
        Ok(Self {
            plant,
            controller,
            home,
            stuck: vec![None; scenario.faults.len()],
            drive_fault: false,
            substeps,
            step_s,
            samples_done: 0,
            samples_total,
            last: None,
            stop_wrench: None,
            cmd_pos: data.leg_lengths_m,
            cmd_vel: PerLeg::zeros(),
            cmd_acc: PerLeg::zeros(),
            missed: 0,
            limited: Default::default(),
            clamped: (false, false),
            // At most LOG_RESERVE_ROWS rows reserved: a caller that clears the log after each
            // chunk (the bindings, the real-time runner every cycle) never needs more, and a
            // long run reserved its whole log (2.2 TB at 20 kHz for a day: aborted).
            log: Vec::with_capacity(samples_total.min(LOG_RESERVE_ROWS) * columns),
            columns,
            scenario,
        })
    }

    /// The supervised controller (its state and event record).
    pub fn supervisor(&self) -> &SupervisedController {
        &self.controller
    }

    /// Simulated time of the next sample, s.
    pub fn time_s(&self) -> f64 {
        self.samples_done as f64 * self.scenario.controller.period
    }

    /// Whether every sample has run.
    pub fn done(&self) -> bool {
        self.samples_done >= self.samples_total
    }

    /// Samples run and in all.
    pub fn progress(&self) -> (usize, usize) {
        (self.samples_done, self.samples_total)
    }

    /// The log so far (since the last [`Simulation::clear_log`]): rows of [`log_columns`],
    /// row-major.
    pub fn log(&self) -> &[f64] {
        &self.log
    }

    /// Forgets the rows logged so far, keeping the buffer: for a caller that moves the rows
    /// elsewhere after each chunk of samples (the Python binding moves them into one numpy
    /// array), so that only one chunk's worth of this buffer is ever written. A run's whole log
    /// here is 1.2 kB a sample (17.6 MB for 15 s at 1 kHz), and each of its pages, written
    /// the first time, costs the process a page fault.
    pub fn clear_log(&mut self) {
        self.log.clear();
    }

    /// The log, consumed (no copy).
    pub fn into_log(self) -> Vec<f64> {
        self.log
    }

    /// The number of log columns.
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Runs samples until simulated time reaches `until_s` or the end.
    pub fn advance_to(&mut self, until_s: f64) -> Result<()> {
        while !self.done() && self.time_s() <= until_s + 1e-12 {
            self.step_with(|controller, inputs, drive_fault| {
                controller.update(inputs, drive_fault)
            })?;
        }
        Ok(())
    }

    /// The supervised controller, to report overruns or request a stop between samples.
    pub fn supervisor_mut(&mut self) -> &mut SupervisedController {
        &mut self.controller
    }

    /// One controller sample, then the machine's steps to the next. `control` runs the
    /// supervised controller on the sample's inputs and the drives' fault flag
    /// ([`Simulation::advance_to`] passes `SupervisedController::update`); a real-time runner
    /// passes a closure that times it. Not called during a dropout or an overrun fault window.
    /// Does nothing once the run is done.
    pub fn step_with<F>(&mut self, control: F) -> Result<()>
    where
        F: FnOnce(&mut SupervisedController, &ControllerInputs, bool) -> SupervisedOutputs,
    {
        if self.done() {
            return Ok(());
        }
        let t = self.time_s();
        let (pose_ref, twist_ref, twist_rate_ref) = self.scenario.reference_at(t, &self.home);
        let mut meas = self.plant.measure();
        let half = 0.5 * self.scenario.controller.period;
        let mut dropout = false;
        let mut overrun = false;
        for (k, f) in self.scenario.faults.iter().enumerate() {
            match *f {
                FaultSpec::NanCurrent { leg, start, end } if t >= start && t <= end => {
                    meas.currents_a[leg - 1] = f64::NAN;
                }
                FaultSpec::StuckCurrent { leg, start, end } if t >= start && t <= end => {
                    let v = *self.stuck[k].get_or_insert(meas.currents_a[leg - 1]);
                    meas.currents_a[leg - 1] = v;
                }
                FaultSpec::CurrentSpike { leg, at, value } if (t - at).abs() < half => {
                    meas.currents_a[leg - 1] += value;
                }
                FaultSpec::EncoderGlitch { leg, at, value } if (t - at).abs() < half => {
                    meas.leg_lengths_m[leg - 1] += value;
                }
                FaultSpec::Dropout { start, end } if t >= start && t <= end => dropout = true,
                FaultSpec::Overrun { start, end } if t >= start && t <= end => {
                    // The cycle's command is late: the drives keep the last one.
                    self.controller.report_overrun(t);
                    overrun = true;
                }
                FaultSpec::DriveFault { at } if t >= at - half => self.drive_fault = true,
                FaultSpec::StopRequest { at } if (t - at).abs() < half => {
                    self.controller.request_stop(t)
                }
                _ => {}
            }
        }
        let inputs = ControllerInputs {
            time_s: t,
            leg_lengths_m: meas.leg_lengths_m,
            motor_currents_a: meas.currents_a,
            leg_rates_m_s: meas.leg_rates_m_s,
            pose_ref,
            twist_ref,
            twist_rate_ref,
        };
        self.limited = Default::default();
        self.clamped = (false, false);
        self.stop_wrench = None;
        let ok = if dropout || overrun {
            // Nothing reaches the drives: they extrapolate the last command at its velocity, as
            // cyclic-synchronous drives do over a lost frame, for up to three periods (their
            // own communication watchdog), then hold.
            self.missed += 1;
            if self.missed <= 3 {
                self.cmd_pos += self.cmd_vel * self.scenario.controller.period;
            } else {
                self.cmd_vel = PerLeg::zeros();
            }
            self.cmd_acc = PerLeg::zeros();
            false
        } else {
            self.missed = 0;
            // The drives say when their current was at its limit (its current then no longer
            // tells the force): the supervisor holds that sample back.
            if meas.current_limited_legs != 0 {
                self.controller
                    .report_current_limit(meas.current_limited_legs);
            }
            let out = control(&mut self.controller, &inputs, self.drive_fault);
            if out.commanding {
                self.cmd_pos = out.leg_position_cmd_m;
                self.cmd_vel = out.leg_velocity_cmd_m_s;
                self.cmd_acc = out.leg_acceleration_cmd_m_s2;
            } else {
                // Not enabled yet: the drives hold where they are.
                self.cmd_vel = PerLeg::zeros();
                self.cmd_acc = PerLeg::zeros();
            }
            self.limited = out.limited;
            self.stop_wrench = out.stop_wrench;
            if let Some(o) = &out.controller {
                self.clamped = (o.clamped, o.reference_clamped);
                self.last = out.controller;
            }
            out.controller.is_some()
        };
        let applied = self.external_wrench(t);
        self.write_row(t, &pose_ref, &meas, &applied, ok);
        for k in 0..self.substeps {
            let dt = k as f64 * self.step_s;
            // The first step's wrench is the one just logged.
            let w = if k == 0 {
                applied
            } else {
                self.external_wrench(t + dt)
            };
            let pos = self.cmd_pos + self.cmd_vel * dt + self.cmd_acc * (0.5 * dt * dt);
            let vel = self.cmd_vel + self.cmd_acc * dt;
            self.plant.step(self.step_s, &pos, &vel, &w)?;
        }
        self.samples_done += 1;
        Ok(())
    }

    /// The external wrench on the machine at `t` (s): the scenario's profile and its walls at
    /// the machine's present pose, N and N m, base frame, about the platform origin.
    fn external_wrench(&self, t: f64) -> Wrench {
        self.scenario.profile_wrench_on(self.plant.pose(), t)
            + self
                .scenario
                .wall_wrench(self.plant.pose(), self.plant.twist())
    }

    fn write_row(
        &mut self,
        t: f64,
        pose_ref: &Pose,
        meas: &super::plant::Measurement,
        applied: &Wrench,
        ok: bool,
    ) {
        let start = self.log.len();
        let row = &mut self.log;
        row.push(t);
        push_pose(row, pose_ref);
        match &self.last {
            Some(out) => {
                push_pose(row, &out.pose_measured);
                push_pose(row, &out.pose_compliant);
            }
            None => {
                row.extend([f64::NAN; 12]);
            }
        }
        push_pose(row, self.plant.pose());
        let center = Vector3::from(self.scenario.impedance.center);
        let tool = self
            .scenario
            .frames
            .map_or(Vector3::zeros(), |f| f.tool_platform.position_base);
        for point in [center, tool] {
            for pose in [pose_ref, self.plant.pose()] {
                row.extend((pose.position_base + pose.rotation * point).iter());
            }
        }
        let frames = self.scenario.frames.unwrap_or_default();
        push_pose(row, &frames.tool_pose(pose_ref));
        push_pose(row, &frames.tool_pose(self.plant.pose()));
        row.extend(applied.iter());
        let nan6 = [f64::NAN; 6];
        let last = self.last.as_ref();
        // At a stop on the estimate, the one that tripped it (before: the sample before's,
        // under the limit, so the log did not show why it stopped).
        let est = self.stop_wrench.or(last.map(|o| o.wrench_est));
        row.extend(est.map_or(nan6, Into::into).iter());
        row.extend(last.map_or(nan6, |o| o.wrench_gated.into()).iter());
        row.extend(last.map_or(nan6, |o| o.wrench_sigma.into()).iter());
        row.extend(meas.leg_lengths_m.iter());
        row.extend(self.cmd_pos.iter());
        row.extend(self.cmd_vel.iter());
        row.extend(self.cmd_acc.iter());
        row.extend(meas.leg_rates_m_s.iter());
        row.extend(meas.currents_a.iter());
        row.extend(last.map_or(nan6, |o| o.currents_filtered_a.into()).iter());
        row.extend(last.map_or(nan6, |o| o.currents_model_a.into()).iter());
        let learnt = self.controller.controller().estimator().corrections();
        row.extend(learnt.iter().map(|c| c.coulomb_n));
        row.extend(learnt.iter().map(|c| c.viscous_n_s_m));
        row.extend(learnt.iter().map(|c| c.offset_n));
        row.extend(learnt.iter().map(|c| c.stribeck_n));
        row.extend(
            self.controller
                .controller()
                .estimator()
                .static_split()
                .iter(),
        );
        row.extend(
            self.controller
                .controller()
                .estimator()
                .load_inertia_kg()
                .iter(),
        );
        row.push(
            self.controller
                .controller()
                .estimator()
                .velocity_lag()
                .applied_s(),
        );
        row.push(last.map_or(0.0, |o| o.contact as u8 as f64));
        let flag = |b: bool| b as u8 as f64;
        row.push(flag(self.clamped.0));
        row.push(flag(self.clamped.1));
        row.push(flag(self.limited.rate));
        row.push(flag(self.limited.guarded()));
        row.push(flag(self.limited.emergency_brake));
        row.push(ok as u8 as f64);
        row.push(match self.controller.state() {
            SupervisorState::Ready => 0.0,
            SupervisorState::Running => 1.0,
            SupervisorState::Holding => 2.0,
            SupervisorState::Stopping => 3.0,
            SupervisorState::Stopped => 4.0,
            SupervisorState::Fault => 5.0,
        });
        debug_assert_eq!(row.len() - start, self.columns);
    }
}
