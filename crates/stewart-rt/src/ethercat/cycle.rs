//! One cycle of the machine, without the bus: the drives' TxPDOs through the core's master
//! (checks, the measurement in SI units), the supervised controller along the scenario's
//! reference with the master's latched fault, the supervisor's state back to the master
//! (its quick stop after the controlled stop), and the RxPDOs. The same order as the CANopen
//! session's loop (`stewart.machine.session.MachineSession.follow`); the bus (`bus.rs`) only
//! moves the images and the clock.
//!
//! Phases: the master enables the drives at their measured positions (the supervisor does not
//! run yet); from the first cycle in which the master is Enabled (time 0 of the run), the
//! supervisor runs on every cycle; at the scenario's duration (or on the operator's stop) the
//! supervisor's controlled stop is requested, after which the master quick-stops the drives.
//! The run is finished once the supervisor is stopped or in fault (or the master faulted),
//! the master is disabled or in fault and no answering drive is powered, `linger_s` later.
//! Nothing is ever re-enabled.

use stewart_core::cia402::{DriveState, Master, MasterState, RxPdo, TxPdo};
use stewart_core::controller::supervisor::{SupervisedController, SupervisorState};
use stewart_core::controller::ControllerInputs;
use stewart_core::sim::Scenario;

/// The cycle's state beyond the master's and the supervisor's.
#[derive(Debug, Clone)]
pub struct DriveCycle {
    master: Master,
    supervisor: SupervisedController,
    scenario: Scenario,
    /// The platform's home as the scenario's reference takes it: position (m) and ZXZ Euler
    /// angles (rad), base frame.
    home: [f64; 6],
    /// Bus time of the run's first cycle (the master Enabled), s.
    t0_s: Option<f64>,
    stop_requested: bool,
    operator_stop: bool,
    /// Bus time since which the run is finished but lingering, s.
    off_since_s: Option<f64>,
    linger_s: f64,
}

/// What a cycle reports besides the RxPDOs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleReport {
    /// Run time (since the master was Enabled), s; `None` while enabling.
    pub run_time_s: Option<f64>,
    /// The supervisor's state after the cycle.
    pub supervisor: SupervisorState,
    /// The master's state after the cycle.
    pub master: MasterState,
}

impl DriveCycle {
    /// The cycle of `master` (disabled; its enable is requested here) and `supervisor` (a
    /// fresh one at the master's period) along `scenario`'s reference (bound and validated by
    /// the caller) about `home`, for the scenario's duration, lingering `linger_s` s after
    /// the drives are off.
    pub fn new(
        mut master: Master,
        supervisor: SupervisedController,
        scenario: Scenario,
        home: [f64; 6],
        linger_s: f64,
    ) -> stewart_core::Result<Self> {
        master.enable()?;
        Ok(Self {
            master,
            supervisor,
            scenario,
            home,
            t0_s: None,
            stop_requested: false,
            operator_stop: false,
            off_since_s: None,
            linger_s,
        })
    }

    /// The master.
    pub fn master(&self) -> &Master {
        &self.master
    }

    /// The run's length before the controlled stop is requested (the scenario's duration), s.
    pub fn duration_s(&self) -> f64 {
        self.scenario.duration
    }

    /// The supervised controller.
    pub fn supervisor(&self) -> &SupervisedController {
        &self.supervisor
    }

    /// The operator's stop (Ctrl-C): the supervisor's controlled stop at the next cycle, then
    /// the drives' quick stop; while enabling, the drives' quick stop at once.
    pub fn request_stop(&mut self) {
        self.operator_stop = true;
    }

    /// One cycle at bus time `time_s` (s, monotonic) with the drives' TxPDOs (`None`: a drive
    /// whose inputs do not count this cycle); `late`: the previous cycle overran its deadline.
    /// Returns the RxPDOs to send.
    pub fn step(
        &mut self,
        time_s: f64,
        tx: &[Option<TxPdo>; 6],
        late: bool,
    ) -> ([RxPdo; 6], CycleReport) {
        let measured = self.master.receive(time_s, tx);
        if self.t0_s.is_none() && self.master.state() == MasterState::Enabled {
            self.t0_s = Some(time_s);
        }
        let rx = match self.t0_s {
            Some(t0) => {
                let t = time_s - t0;
                if late {
                    self.supervisor.report_overrun(t);
                }
                let duration = self.scenario.duration;
                if (t >= duration || self.operator_stop) && !self.stop_requested {
                    self.supervisor.request_stop(t);
                    self.stop_requested = true;
                }
                let (pose_ref, twist_ref, twist_rate_ref) =
                    self.scenario.reference_at(t.min(duration), &self.home);
                let inputs = ControllerInputs {
                    time_s: t,
                    leg_lengths_m: measured.leg_lengths_m,
                    motor_currents_a: measured.currents_a,
                    leg_rates_m_s: measured.leg_rates_m_s,
                    pose_ref,
                    twist_ref,
                    twist_rate_ref,
                };
                if measured.current_limited_legs != 0 {
                    // Statusword bit 11: those samples' currents do not tell the force.
                    self.supervisor
                        .report_current_limit(measured.current_limited_legs);
                }
                let fault = self.master.fault().map(|f| f.detail());
                let out = self.supervisor.update_with_drive_fault(&inputs, fault);
                self.master.follow_supervisor(out.state);
                if out.state == SupervisorState::Fault
                    && self.master.state() == MasterState::Enabled
                {
                    // The supervisor's own fault: it holds the measured legs, the drives stop.
                    self.master.quick_stop();
                }
                let commands = out
                    .commanding
                    .then_some((&out.leg_position_cmd_m, &out.leg_velocity_cmd_m_s));
                self.master.send(commands)
            }
            None => {
                if self.operator_stop {
                    self.master.quick_stop();
                }
                self.master.send(None)
            }
        };
        self.update_finished(time_s, tx);
        let report = CycleReport {
            run_time_s: self.t0_s.map(|t0| time_s - t0),
            supervisor: self.supervisor.state(),
            master: self.master.state(),
        };
        (rx, report)
    }

    fn update_finished(&mut self, time_s: f64, tx: &[Option<TxPdo>; 6]) {
        let states = self.master.drive_states();
        let powered = (0..6).any(|i| {
            tx[i].is_some()
                && matches!(
                    states[i],
                    Some(
                        DriveState::OperationEnabled
                            | DriveState::QuickStopActive
                            | DriveState::FaultReactionActive
                    )
                )
        });
        let master = self.master.state();
        let ended = match self.t0_s {
            Some(_) => {
                matches!(
                    self.supervisor.state(),
                    SupervisorState::Stopped | SupervisorState::Fault
                ) || master == MasterState::Fault
            }
            None => master == MasterState::Fault || self.operator_stop,
        };
        if ended && !powered && matches!(master, MasterState::Disabled | MasterState::Fault) {
            self.off_since_s.get_or_insert(time_s);
        } else {
            self.off_since_s = None;
        }
    }

    /// Whether the run is over: stopped or faulted, every answering drive off, for `linger_s`.
    pub fn finished(&self, time_s: f64) -> bool {
        self.off_since_s
            .is_some_and(|off| time_s - off >= self.linger_s)
    }
}

#[cfg(test)]
mod tests {
    use super::super::image::{decode_input, encode_output, valid_inputs};
    use super::super::machine::build_cycle;
    use super::super::machine::tests::{hold_home, reference};
    use super::*;
    use stewart_core::cia402::master::{FaultKind, ERROR_NO_RESPONSE};
    use stewart_core::cia402::pdo::RX_BYTES;
    use stewart_core::cia402::sim_drive::{SimDriveParams, SimDrives};
    use stewart_core::cia402::DriveFaultReport;
    use stewart_core::controller::supervisor::Cause;
    use stewart_core::sim::Plant;
    use stewart_core::{Model, Wrench};

    const PERIOD: f64 = 1e-3;

    /// Six simulated drives on the reference plant at rest at home, and the cycle holding home
    /// for `duration` s, as `stewart-rt --ethercat` builds it.
    fn bench(duration: f64) -> (SimDrives, DriveCycle, Model) {
        let model = reference();
        let cycle = build_cycle(&model, hold_home(duration, PERIOD), None, 10.0).unwrap();
        let units = *cycle.master().units();
        let plant = Plant::at_home(model.clone(), 3, 1e-4).unwrap();
        let drives = SimDrives::new(plant, SimDriveParams::default(), units, PERIOD, 1e-4).unwrap();
        (drives, cycle, model)
    }

    /// One cycle through byte images, as on the bus: the drives' inputs encoded, judged by the
    /// working counter and the states (`None`: the frame lost), decoded; the outputs encoded
    /// and delivered to the drives in OP when the frame came back.
    fn exchange(
        drives: &mut SimDrives,
        cycle: &mut DriveCycle,
        time_s: f64,
        wkc: Option<u16>,
        in_op: [bool; 6],
    ) -> CycleReport {
        let inputs = drives.read().map(|p| p.map(|p| p.encode()));
        let valid = valid_inputs(wkc, &in_op);
        let tx = core::array::from_fn(|i| inputs[i].and_then(|b| decode_input(&b, valid[i])));
        let (rx, report) = cycle.step(time_s, &tx, false);
        let delivered: [Option<RxPdo>; 6] = core::array::from_fn(|i| {
            let mut bytes = [0u8; RX_BYTES];
            assert!(encode_output(&rx[i], &mut bytes));
            (wkc.is_some() && in_op[i]).then(|| RxPdo::decode(&bytes))
        });
        drives.write(&delivered);
        drives.advance(|_, _| Wrench::zeros()).unwrap();
        report
    }

    const FULL: Option<u16> = Some(18);

    #[test]
    fn through_six_simulated_drives_it_enables_holds_and_stops_with_the_quick_stop() {
        let (mut drives, mut cycle, model) = bench(0.3);
        let mut running = 0;
        let mut k = 0;
        while !cycle.finished(k as f64 * PERIOD) {
            assert!(k < 2000, "not finished after 2 s");
            let r = exchange(&mut drives, &mut cycle, k as f64 * PERIOD, FULL, [true; 6]);
            if r.supervisor == SupervisorState::Running {
                running += 1;
                let p = drives.plant().pose().position_base;
                let off = (p - model.home.position_base).amax();
                assert!(off < 1e-4, "moved {off} m from home");
            }
            k += 1;
        }
        // Enabling takes a few tens of cycles; then 0.3 s running, the stop.
        assert!(running >= 290, "{running} cycles running");
        assert_eq!(cycle.supervisor().state(), SupervisorState::Stopped);
        assert_eq!(cycle.master().state(), MasterState::Disabled);
        assert!(cycle.master().fault().is_none());
        assert!(cycle
            .master()
            .drive_states()
            .iter()
            .all(|s| *s == Some(DriveState::SwitchOnDisabled)));
    }

    /// Runs `bench` to 0.1 s into the run, then `fault` (cycle number from then on -> the
    /// exchange's working counter and states) until finished; returns the supervisor's drive
    /// fault and the master's report.
    fn fault_run(
        fault: impl Fn(usize) -> (Option<u16>, [bool; 6]),
    ) -> ((u8, FaultKind, u16), DriveFaultReport) {
        let (mut drives, mut cycle, _) = bench(5.0);
        let mut k = 0;
        loop {
            let r = exchange(&mut drives, &mut cycle, k as f64 * PERIOD, FULL, [true; 6]);
            k += 1;
            if r.run_time_s.is_some_and(|t| t >= 0.1) {
                break;
            }
        }
        assert_eq!(cycle.supervisor().state(), SupervisorState::Running);
        let mut n = 0;
        while !cycle.finished(k as f64 * PERIOD) {
            assert!(n < 2000, "not finished 2 s after the fault");
            let (wkc, in_op) = fault(n);
            exchange(&mut drives, &mut cycle, k as f64 * PERIOD, wkc, in_op);
            k += 1;
            n += 1;
        }
        assert_eq!(cycle.supervisor().state(), SupervisorState::Fault);
        assert_eq!(cycle.master().state(), MasterState::Fault);
        let event = cycle
            .supervisor()
            .events()
            .find(|e| e.cause == Cause::DriveFault)
            .expect("a drive fault event");
        let report = *cycle.master().fault().unwrap();
        (DriveFaultReport::from_detail(event.detail).unwrap(), report)
    }

    #[test]
    fn a_working_counter_short_for_three_cycles_reaches_the_supervisor_as_no_response() {
        // Every drive in OP but the count short: nobody's inputs count.
        let (detail, report) = fault_run(|_| (Some(15), [true; 6]));
        assert_eq!(detail, (1, FaultKind::NoResponse, ERROR_NO_RESPONSE));
        assert_eq!(report.kind, FaultKind::NoResponse);
    }

    #[test]
    fn two_short_cycles_are_ridden_through_but_a_drive_leaving_op_is_its_legs_fault() {
        // Two lost frames, then drive 3 drops to SAFE-OP for good.
        let (detail, _) = fault_run(|n| match n {
            0 | 1 => (None, [true; 6]),
            _ => (Some(15), [true, true, false, true, true, true]),
        });
        assert_eq!(detail, (3, FaultKind::NoResponse, ERROR_NO_RESPONSE));
    }

    #[test]
    fn a_lost_cycle_of_more_than_the_watchdog_is_a_missed_cycle() {
        let (mut drives, mut cycle, _) = bench(5.0);
        let mut t = 0.0;
        while cycle.supervisor().state() != SupervisorState::Running {
            exchange(&mut drives, &mut cycle, t, FULL, [true; 6]);
            t += PERIOD;
            assert!(t < 1.0, "never running");
        }
        // The next exchange comes 4 periods late (the watchdog allows 3).
        t += 3.0 * PERIOD;
        exchange(&mut drives, &mut cycle, t, FULL, [true; 6]);
        let report = cycle.master().fault().copied().expect("a missed cycle");
        assert_eq!((report.leg, report.kind), (0, FaultKind::MissedCycle));
        let event = cycle
            .supervisor()
            .events()
            .find(|e| e.cause == Cause::DriveFault)
            .expect("the supervisor told");
        assert_eq!(
            DriveFaultReport::from_detail(event.detail),
            Some((0, FaultKind::MissedCycle, 0))
        );
    }

    #[test]
    fn the_operators_stop_while_enabling_quick_stops_and_finishes_without_running() {
        let (mut drives, mut cycle, _) = bench(5.0);
        for k in 0..15 {
            exchange(&mut drives, &mut cycle, k as f64 * PERIOD, FULL, [true; 6]);
        }
        cycle.request_stop();
        let mut k = 15;
        while !cycle.finished(k as f64 * PERIOD) {
            assert!(k < 2000, "not finished");
            let r = exchange(&mut drives, &mut cycle, k as f64 * PERIOD, FULL, [true; 6]);
            assert_eq!(r.run_time_s, None, "it ran");
            k += 1;
        }
        assert_eq!(cycle.master().state(), MasterState::Disabled);
    }
}
