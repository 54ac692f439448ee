//! The machine from its own platform file (`plant.platform`, `Simulation::on_plant`): the
//! same file is the same run bit for bit, a file with more friction is the friction mismatch
//! bit for bit, a geometry the controller's file does not have starts where its legs are, and a
//! scenario naming a file no one loaded is refused.

mod common;

use stewart_core::error::Error;
use stewart_core::sim::{log_columns, Scenario, Simulation};
use stewart_core::Model;

const SCENARIO: &str = r#"{
  "duration": 3.0,
  "controller": {"period": 0.001},
  "plant": {"seed": 3},
  "reference": {"z": {"kind": "sine", "offset": 1.6, "amplitude": 0.1, "frequency_hz": 0.25}},
  "impedance": {"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300], "stiffness": [500,500,500,500,500,500]},
  "wrench": [{"start": 1.0, "end": 2.0, "value": [60, 0, -30, 0, 0, 0]}],
  "mismatch": {"friction_scale": FRICTION}
}"#;

fn scenario(friction_scale: f64) -> Scenario {
    Scenario::from_json(&SCENARIO.replace("FRICTION", &format!("{friction_scale:?}"))).unwrap()
}

fn run(sim: Result<Simulation, Error>) -> Vec<f64> {
    let mut sim = sim.unwrap();
    sim.advance_to(f64::INFINITY).unwrap();
    sim.into_log()
}

fn assert_names_plant_platform(err: &Error) {
    assert!(
        matches!(
            err,
            Error::InvalidInput {
                what: "plant.platform",
                ..
            }
        ),
        "{err}"
    );
}

fn refused(sim: Result<Simulation, Error>) -> Error {
    match sim {
        Ok(_) => panic!("not refused"),
        Err(e) => e,
    }
}

fn column(log: &[f64], name: &str) -> Vec<f64> {
    let cols = log_columns();
    let c = cols.iter().position(|x| x == name).unwrap();
    log.chunks(cols.len()).map(|r| r[c]).collect()
}

#[test]
fn the_controllers_own_file_as_the_machine_is_the_same_run_bit_for_bit() {
    let model = common::reference();
    let alone = run(Simulation::new(&model, scenario(1.05)));
    let on = run(Simulation::on_plant(&model, &model, scenario(1.05)));
    assert_eq!(alone, on);
}

#[test]
fn a_machine_file_with_more_friction_is_the_friction_mismatch_bit_for_bit() {
    let model = common::reference();
    let mut p = model.params.clone();
    p.actuator.coulomb_friction *= 1.3;
    p.actuator.viscous_friction *= 1.3;
    let machine = Model::new(p).unwrap();
    let mismatch = run(Simulation::new(&model, scenario(1.3)));
    let file = run(Simulation::on_plant(&model, &machine, scenario(1.0)));
    assert_eq!(mismatch, file);
    // And it is a different run from the controller's own file.
    let same = run(Simulation::new(&model, scenario(1.0)));
    assert_ne!(same, file);
}

#[test]
fn a_machine_with_another_geometry_starts_where_its_legs_are() {
    // The machine's base joints 2 mm further out than the controller's file says: its legs at
    // the controller's lengths for the start pose put its platform elsewhere (lower).
    let model = common::reference();
    let mut p = model.params.clone();
    let r = p
        .base
        .joints
        .radius
        .expect("the reference's base is a circle");
    p.base.joints.radius = Some(r + 0.002);
    let machine = Model::new(p).unwrap();
    let log = run(Simulation::on_plant(&model, &machine, scenario(1.05)));
    let (z_true, z_ref) = (column(&log, "true_z_m"), column(&log, "ref_z_m"));
    let start = z_true[0] - z_ref[0];
    assert!(start < -1e-4 && start > -5e-3, "start dz {start}");
    // The controller's model sees the reference (its own kinematics of the legs), and the
    // legs are where the commands put them: no jump at enable.
    let meas_z = column(&log, "meas_z_m");
    assert!(
        (meas_z[0] - z_ref[0]).abs() < 1e-6,
        "meas z {}",
        meas_z[0] - z_ref[0]
    );
    for leg in 1..=6 {
        let (l, c) = (
            column(&log, &format!("leg_length_{leg}_m")),
            column(&log, &format!("leg_cmd_{leg}_m")),
        );
        assert!(
            (l[0] - c[0]).abs() < 1e-6,
            "leg {leg}: {} vs {}",
            l[0],
            c[0]
        );
    }
}

#[test]
fn a_scenario_naming_a_machine_file_needs_its_model() {
    let model = common::reference();
    let mut sc = scenario(1.0);
    sc.plant.platform = Some("machine.toml".into());
    let err = refused(Simulation::new(&model, sc));
    assert_names_plant_platform(&err);
    // With its model given, it runs.
    let mut sc = scenario(1.0);
    sc.plant.platform = Some("machine.toml".into());
    assert!(Simulation::on_plant(&model, &model, sc).is_ok());
}

#[test]
fn a_machine_whose_legs_cannot_reach_the_start_is_refused_by_name() {
    let model = common::reference();
    let mut p = model.params.clone();
    // The machine's stroke ends 1 cm below the controller's legs at the start (z = 1.75 m),
    // above its home (1.6 m).
    let mut data = model.data();
    let start = stewart_core::Pose::from_euler_zxz([0.0, 0.0, 1.75], [0.0; 3]);
    stewart_core::kinematics::update_position(&model, &mut data, &start);
    p.legs.max_length = data.leg_lengths_m.min() - 0.01;
    let machine = Model::new(p).unwrap();
    let high = SCENARIO
        .replace("FRICTION", "1.0")
        .replace("\"offset\": 1.6", "\"offset\": 1.75");
    let err = refused(Simulation::on_plant(
        &model,
        &machine,
        Scenario::from_json(&high).unwrap(),
    ));
    assert_names_plant_platform(&err);
}
