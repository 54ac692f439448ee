//! `stewart-rt --ethercat IFACE --scenario FILE`: the scenario's supervised compliance loop on
//! six EtherCAT drives. Builds the drive layer from the platform (units: encoder, lead; the
//! rated current from the drives or `--rated-current`; each leg's length at count 0 from
//! `--offsets`, else `legs.min_length`), the master at the scenario's period, the supervised
//! controller from the scenario's sections, runs the bus, and prints what happened (the
//! drive fault with its leg, kind and 0x603F code, the supervisor's events, cycle timing).

use stewart_core::cia402::{Master, MasterParams, Units, UnitsParams};
use stewart_core::controller::supervisor::SupervisedController;
use stewart_core::controller::Controller;
use stewart_core::sim::Scenario;
use stewart_core::timing::markdown_table;
use stewart_core::Model;

use super::bus::{self, BusSettings, RunSummary};
use super::cycle::DriveCycle;
use super::error::Result;

/// Seconds logged after the drives are off before the bus goes down.
const LINGER_S: f64 = 0.3;

/// What the machine run takes from the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct MachineArgs {
    /// The network interface.
    pub interface: String,
    /// The motors' rated current, A (else 0x6075).
    pub rated_current_a: Option<f64>,
    /// Each leg's length at position count 0, m (else `legs.min_length`).
    pub offsets_m: Option<[f64; 6]>,
}

/// The cycle for `model` and `scenario` (its reference, sections and period), with the
/// drives' rated current `rated_current_a` (A).
pub fn build_cycle(
    model: &Model,
    mut scenario: Scenario,
    offsets_m: Option<[f64; 6]>,
    rated_current_a: f64,
) -> Result<DriveCycle> {
    scenario.bind_frames(model)?;
    scenario.validate()?;
    let (h, e) = (model.params.home.position, model.params.home.euler_zxz);
    let home = [h[0], h[1], h[2], e[0], e[1], e[2]];
    let period = scenario.controller.period;
    scenario.check_moves(model, &home, period)?;
    let mut units = UnitsParams::from_model(model, rated_current_a);
    if let Some(o) = offsets_m {
        units.offset_m = o;
    }
    let master = Master::new(
        MasterParams {
            period_s: period,
            ..MasterParams::default()
        },
        Units::new(units)?,
    )?;
    let supervisor = SupervisedController::new(
        Controller::new(model.clone(), scenario.controller_params(&model.params))?,
        scenario.supervisor_params(&model.params),
    )?;
    Ok(DriveCycle::new(
        master, supervisor, scenario, home, LINGER_S,
    )?)
}

/// Runs the scenario on the bus; `Ok(true)` when it ended without a fault.
pub fn run(model: &Model, scenario: Scenario, args: &MachineArgs) -> Result<bool> {
    let settings = BusSettings {
        interface: args.interface.clone(),
        period_s: scenario.controller.period,
        rated_current_a: args.rated_current_a,
    };
    let summary = bus::run(&settings, |rated| {
        build_cycle(model, scenario, args.offsets_m, rated)
    })?;
    print!("{}", report(&summary));
    Ok(summary.fault.is_none()
        && summary.supervisor != stewart_core::controller::supervisor::SupervisorState::Fault)
}

/// The run's report as printed.
fn report(s: &RunSummary) -> String {
    let mut out = String::new();
    for (i, (vendor, product, revision, serial)) in s.identities.iter().enumerate() {
        out += &format!(
            "leg {}: vendor {vendor:#010x} product {product:#010x} revision {revision:#010x} serial {serial}\n",
            i + 1
        );
    }
    out += &format!(
        "rated current {} A; {} cycles, {} frames lost, {} short, {} overruns\n",
        s.rated_current_a, s.cycles, s.lost_frames, s.short_cycles, s.overruns
    );
    out += &markdown_table(std::slice::from_ref(&s.cycle_period));
    match &s.fault {
        Some(f) => {
            out += &format!(
                "drive fault: leg {} {:?}, error code {:#06x}, at {:.4} s\n",
                f.leg, f.kind, f.error_code, f.time_s
            )
        }
        None => out += "no drive fault\n",
    }
    out += &format!("supervisor at the end: {:?}\n", s.supervisor);
    for e in &s.events {
        out += &format!(
            "  event at {:.4} s: {:?} -> {:?} (detail {:#010x})\n",
            e.time_s, e.cause, e.state, e.detail
        );
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use stewart_core::platform_file::model_from_toml;

    /// The shipped reference platform.
    pub(crate) fn reference() -> Model {
        model_from_toml(include_str!("../../../../presets/reference.toml")).unwrap()
    }

    /// A scenario holding home (no reference given) for `duration` s at `period` s.
    pub(crate) fn hold_home(duration: f64, period: f64) -> Scenario {
        Scenario::from_json(&format!(
            r#"{{"duration": {duration}, "controller": {{"period": {period}}},
                "impedance": {{"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300],
                               "stiffness": [500,500,500,500,500,500]}}}}"#
        ))
        .unwrap()
    }

    #[test]
    fn a_scenario_builds_the_cycle_and_bad_settings_are_refused() {
        let model = reference();
        let c = build_cycle(&model, hold_home(1.0, 1e-3), None, 10.0).unwrap();
        assert_eq!(c.master().params().period_s, 1e-3);
        assert_eq!(c.duration_s(), 1.0);
        assert_eq!(
            c.master().units().params().offset_m,
            [model.min_length_m; 6]
        );
        let offsets = [1.1, 1.1, 1.1, 1.1, 1.1, 1.2];
        let c = build_cycle(&model, hold_home(1.0, 5e-4), Some(offsets), 10.0).unwrap();
        assert_eq!(c.master().units().params().offset_m, offsets);
        assert_eq!(c.master().params().period_s, 5e-4);
        let e = build_cycle(&model, hold_home(1.0, 1e-3), None, 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("rated_current"), "{e}");
        let mut bad = offsets;
        bad[2] = f64::NAN;
        let e = build_cycle(&model, hold_home(1.0, 1e-3), Some(bad), 10.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("leg 3"), "{e}");
    }
}
