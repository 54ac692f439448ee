//! The closed loop on the paper's scenario (section 3) at 1 kHz, in Rust.

mod common;

use stewart_core::sim::{log_columns, Scenario, Simulation};

pub const PAPER_1KHZ: &str = r#"{
  "duration": 15.0,
  "controller": {"period": 0.001},
  "plant": {"step": 0.0001, "seed": 7},
  "reference": {"z": {"kind": "sine", "offset": 1.6, "amplitude": 0.2, "frequency_hz": 0.125}},
  "impedance": {"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300], "stiffness": [500,500,500,500,500,500]},
  "wrench": [{"start": 6.0, "end": 8.0, "value": [100, 0, -50, 0, 0, 0]}],
  "mismatch": {"friction_scale": 1.05}
}"#;

#[test]
fn paper_scenario_yields_and_returns() {
    let model = common::reference();
    let scenario = Scenario::from_json(PAPER_1KHZ).unwrap();
    let mut sim = Simulation::new(&model, scenario).unwrap();
    sim.advance_to(f64::INFINITY).unwrap();
    let cols = log_columns();
    let n = sim.columns();
    let log = sim.log();
    let rows = log.len() / n;
    let col = |name: &str| cols.iter().position(|c| c == name).unwrap();
    let at = |t: f64, name: &str| {
        let r = (t / 0.001).round() as usize;
        log[r * n + col(name)]
    };
    // At 8 s (end of the push) x has yielded along the 100 N push as the admittance says.
    let dx = at(7.999, "true_x_m") - at(7.999, "ref_x_m");
    assert!((dx - 0.1949).abs() < 0.01, "dx {dx}");
    // And it is back 7 s after release.
    assert!((at(14.99, "true_x_m") - at(14.99, "ref_x_m")).abs() < 0.005);
    // The estimate of fx during the push (after the filter settles) is within 15 N.
    let fx = at(7.5, "est_fx_n");
    assert!((fx - 100.0).abs() < 15.0, "fx {fx}");
    assert_eq!(rows, 15001);
}

#[test]
fn the_shipped_toml_scenarios_parse_in_rust_as_in_python() {
    // stewart-rt reads TOML scenarios directly: every shipped one parses and validates.
    for name in ["paper", "paper-1khz", "push", "identify"] {
        let path = format!(
            "{}/../../python/stewart/scenarios/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(&path).unwrap();
        let s = Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        s.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    // A CSV reference is the Python front end's: refused by name here.
    let err = Scenario::from_toml(
        "duration = 1.0\n[controller]\nperiod = 0.001\n[impedance]\nmass = [1,1,1,1,1,1]\ndamping = [1,1,1,1,1,1]\nstiffness = [1,1,1,1,1,1]\n[reference]\ncsv = \"r.csv\"\n",
    )
    .unwrap_err();
    assert!(format!("{err}").contains("reference"), "{err}");
}

#[test]
fn regression_a_toml_scenario_array_longer_than_its_field_was_read_truncated() {
    // Scenario::from_toml (stewart-rt's reader) kept the first six of seven impedance masses.
    let path = format!(
        "{}/../../python/stewart/scenarios/paper-1khz.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).unwrap();
    let from = "mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]";
    assert!(text.contains(from));
    let long = text.replacen(from, "mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0, 20.0]", 1);
    let err = Scenario::from_toml(&long).unwrap_err();
    assert!(format!("{err}").contains("impedance.mass"), "{err}");
    // `inf` still means no limit, as from Python; NaN is refused by name.
    let inf = format!("{text}\n[supervisor]\nmeasurement_acceleration_limit = inf\n");
    Scenario::from_toml(&inf).unwrap().validate().unwrap();
    let nan = format!("{text}\n[supervisor]\nstop_time = nan\n");
    let err = Scenario::from_toml(&nan).unwrap_err();
    assert!(format!("{err}").contains("supervisor.stop_time"), "{err}");
}

#[test]
fn a_log_moved_out_chunk_by_chunk_holds_the_rows_of_one_run() {
    // `Simulation::clear_log` after each chunk (what the Python binding does, so that the core
    // writes one chunk's worth of its buffer): the rows moved out, put together, are the log
    // of one uninterrupted run, bit for bit, across the push's start at 6 s.
    let model = common::reference();
    let mut scenario = Scenario::from_json(PAPER_1KHZ).unwrap();
    scenario.duration = 6.5;
    let mut whole = Simulation::new(&model, scenario.clone()).unwrap();
    whole.advance_to(f64::INFINITY).unwrap();
    let mut chunked = Simulation::new(&model, scenario).unwrap();
    let mut rows = Vec::new();
    for until in [0.0, 0.0004, 0.0004, 1.2345, 5.9995, 6.0, 6.25, 100.0] {
        chunked.advance_to(until).unwrap();
        assert_eq!(
            rows.len() + chunked.log().len(),
            chunked.progress().0 * chunked.columns()
        );
        rows.extend_from_slice(chunked.log());
        chunked.clear_log();
        assert!(chunked.log().is_empty());
    }
    assert!(chunked.done());
    assert_eq!(rows.len(), whole.log().len());
    for (k, (a, b)) in rows.iter().zip(whole.log()).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "entry {k}: {a} against {b}");
    }
}
