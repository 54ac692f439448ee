//! The fast plant integrator against the fine one (the reference, `plant.integrator = "fine"`)
//! on the shipped scenarios, with the same seed: the noise is drawn the same way by both (six
//! normals per controller sample, from the scenario's seed), so the runs differ by the
//! integration alone. Issue 15's bounds: platform trajectories within 1e-5 m, estimates within
//! 0.1 N (and 0.1 N m).
//!
//! The sensors' quantization is off here (current resolution 0, 2^40 encoder counts): with the
//! reference platform's 1 mA and 2^20 counts, a difference of 1e-12 m or 1e-12 A anywhere moves
//! a reading across a step now and then (1 mA is 0.54 N of leg force, 2 mm of compliant motion
//! at 500 N/m), and from there the runs differ by what one reading does, however close the
//! integrators (docs/model.md, "Integrators", has the figures for both).

mod common;

use stewart_core::sim::scenario::Integrator;
use stewart_core::sim::{log_columns, Plant, Scenario, Simulation};

fn shipped(name: &str) -> Scenario {
    let path = format!(
        "{}/../../python/stewart/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The reference platform with its sensors' quantization off (its noise kept).
fn unquantized() -> stewart_core::Model {
    let mut p = common::reference().params;
    p.sensing.current_resolution = 0.0;
    p.sensing.encoder_counts_per_rev = 1 << 40;
    stewart_core::Model::new(p).unwrap()
}

fn run(
    model: &stewart_core::Model,
    mut scenario: Scenario,
    integrator: Integrator,
) -> (Vec<f64>, usize) {
    scenario.plant.integrator = integrator;
    let mut sim = Simulation::new(model, scenario).unwrap();
    sim.advance_to(f64::INFINITY).unwrap();
    let n = sim.columns();
    (sim.into_log(), n)
}

/// The largest differences between the two runs: platform position (m), orientation (rad),
/// estimated force (N) and moment (N m).
fn differences(model: &stewart_core::Model, scenario: &Scenario) -> [f64; 4] {
    let (fine, n) = run(model, scenario.clone(), Integrator::Fine);
    let (fast, _) = run(model, scenario.clone(), Integrator::Fast);
    assert_eq!(fine.len(), fast.len());
    let cols = log_columns();
    let col = |c: &str| cols.iter().position(|x| x == c).unwrap();
    let groups: [&[&str]; 4] = [
        &["true_x_m", "true_y_m", "true_z_m"],
        &["true_rx_rad", "true_ry_rad", "true_rz_rad"],
        &["est_fx_n", "est_fy_n", "est_fz_n"],
        &["est_mx_nm", "est_my_nm", "est_mz_nm"],
    ];
    let mut out = [0.0f64; 4];
    for (g, names) in groups.iter().enumerate() {
        for c in names.iter().map(|c| col(c)) {
            for r in 0..fine.len() / n {
                let (a, b) = (fine[r * n + c], fast[r * n + c]);
                if a.is_nan() && b.is_nan() {
                    continue;
                }
                out[g] = out[g].max((a - b).abs());
            }
        }
    }
    out
}

fn check(name: &str) {
    let [p, r, f, m] = differences(&unquantized(), &shipped(name));
    println!(
        "{name}: position {p:.2e} m, orientation {r:.2e} rad, force {f:.2e} N, moment {m:.2e} N m"
    );
    assert!(p < 1e-5, "{name}: position differs by {p} m");
    // 1e-5 m at the platform joints' radius (0.7 m).
    assert!(r < 1e-5 / 0.7, "{name}: orientation differs by {r} rad");
    assert!(f < 0.1, "{name}: force estimate differs by {f} N");
    assert!(m < 0.1, "{name}: moment estimate differs by {m} N m");
}

#[test]
fn fast_matches_fine_on_the_paper_scenario() {
    check("paper");
}

#[test]
fn fast_matches_fine_on_the_paper_scenario_at_1khz() {
    check("paper-1khz");
}

#[test]
fn fast_matches_fine_on_the_push_scenario() {
    check("push");
}

#[test]
fn fast_matches_fine_on_the_mismatch_scenario() {
    check("paper-mismatch");
}

#[test]
fn fast_matches_fine_with_a_wrench_away_from_the_origin() {
    // The tool push's force acts at the tool tip: the fast plant follows the pose every step.
    check("tool-push");
}

#[test]
fn fast_is_the_default_and_unknown_integrators_are_refused_by_name() {
    assert_eq!(shipped("paper").plant.integrator, Integrator::Fast);
    let text = r#"{
      "duration": 1.0,
      "controller": {"period": 0.001},
      "plant": {"step": 0.0001, "seed": 1, "integrator": "rk45"},
      "impedance": {"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300],
                    "stiffness": [500,500,500,500,500,500]}
    }"#;
    let err = Scenario::from_json(text).unwrap_err().to_string();
    assert!(err.contains("plant.integrator"), "{err}");
    assert!(err.contains("fast") && err.contains("fine"), "{err}");
}

#[test]
fn a_body_step_must_divide_the_controller_period() {
    let mut s = shipped("paper-1khz");
    for (bad, ok) in [
        (3e-4, false),
        (5e-4, true),
        (1e-3, true),
        (2e-3, false),
        (1.5e-4, false),
    ] {
        s.plant.body_step = Some(bad);
        let r = s.validate();
        assert_eq!(r.is_ok(), ok, "{bad}: {r:?}");
        if let Err(e) = r {
            assert!(e.to_string().contains("plant.body_step"), "{e}");
        }
    }
    s.plant.body_step = None;
    assert_eq!(s.plant.body_ticks(1e-3), 10);
    assert_eq!(s.plant.body_ticks(2e-2), 10);
    assert_eq!(s.plant.body_ticks(5e-4), 5);
    assert_eq!(s.plant.body_ticks(1e-4), 1);
    s.plant.body_step = Some(5e-4);
    assert_eq!(s.plant.body_ticks(1e-3), 5);
}

#[test]
fn the_fast_plant_reports_what_the_fine_one_does_at_rest() {
    // At rest at home under gravity: both hold the platform where it is, the drives report the
    // same encoders and currents (the same noise), to rounding.
    let model = common::reference();
    let fine = Plant::at_home(model.clone(), 3, 1e-4).unwrap();
    let fast = fine
        .clone()
        .with_integrator(Integrator::Fast, 10, true)
        .unwrap();
    assert_eq!(fast.integrator(), Integrator::Fast);
    let (mut a, mut b) = (fine, fast);
    let (cmd, zero) = (a.encoder(), stewart_core::pose::PerLeg::zeros());
    let w = stewart_core::pose::Wrench::zeros();
    for k in 0..1000 {
        a.step(1e-4, &cmd, &zero, &w).unwrap();
        b.step(1e-4, &cmd, &zero, &w).unwrap();
        if k % 10 == 9 {
            let (ma, mb) = (a.measure(), b.measure());
            assert_eq!(ma.leg_lengths_m, mb.leg_lengths_m);
            assert!((ma.currents_a - mb.currents_a).amax() <= 1e-3 + 1e-12);
        }
    }
    let dp = (a.pose().position_base - b.pose().position_base).norm();
    assert!(dp < 1e-9, "{dp}");
}

/// The measurement behind the default body step (docs/model.md, "Integrators"): the largest
/// differences from the fine plant against the body step, noise and quantization off, and
/// with the shipped sensors. Run: `cargo test --release -p stewart-core --test
/// plant_integrators -- --ignored --nocapture`.
#[test]
#[ignore]
fn differences_against_the_body_step() {
    let mut quiet = unquantized().params;
    quiet.sensing.current_noise_std = 0.0;
    let quiet = stewart_core::Model::new(quiet).unwrap();
    for name in ["paper", "paper-1khz", "push", "paper-mismatch"] {
        let s = shipped(name);
        for body in [1e-4, 2e-4, 5e-4, 1e-3, 2e-3] {
            let mut b = s.clone();
            b.plant.body_step = Some(body);
            if b.validate().is_err() {
                continue;
            }
            for (label, model) in [
                ("quiet", &quiet),
                ("noise", &unquantized()),
                ("shipped", &common::reference()),
            ] {
                let [p, r, f, m] = differences(model, &b);
                println!(
                    "{name} body {body:e} s {label}: {p:.1e} m, {r:.1e} rad, {f:.1e} N, {m:.1e} N m"
                );
            }
        }
    }
}

/// One run of paper-1khz with the default integrator, for a profiler (`valgrind --tool=callgrind
/// <test binary> one_paper_1khz_run --ignored --exact`).
#[test]
#[ignore]
fn one_paper_1khz_run() {
    let (log, n) = run(
        &common::reference(),
        shipped("paper-1khz"),
        Integrator::Fast,
    );
    assert_eq!(log.len() / n, 15001);
}
