//! Runs scenario TOML files through the core's `sim::Simulation` (each with its own platform
//! file, the default integrator) and writes each closed-loop log as little-endian f64 to
//! `OUT/NAME.bin`, the column names to `OUT/columns.txt`. Built once per tree, it compares two
//! builds of the core with `compare.py` (bit for bit, and the largest differences in poses,
//! commands and estimates):
//!
//! ```text
//! git archive BASE crates/stewart-core presets scenarios Cargo.toml Cargo.lock | tar -x -C /tmp/base
//! cp -r scripts/compare-runs /tmp/base/scripts-compare-runs   # then point its path at /tmp/base/crates/stewart-core
//! CARGO_TARGET_DIR=/tmp/cmp-target cargo build --release --offline   # in each copy; keep each binary
//! ./compare-runs-base /tmp/runs-base scenarios/*.toml
//! ./compare-runs-new  /tmp/runs-new  scenarios/*.toml
//! python3 scripts/compare-runs/compare.py /tmp/runs-base /tmp/runs-new
//! ```
//!
//! For the momentum and Kalman methods, copies of the scenarios with `method = "momentum"` or
//! `"kalman"` in their `[estimator]` table (the shipped ones all use the paper's).
use std::io::Write;
use stewart_core::sim::scenario::Scenario;
use stewart_core::sim::{log_columns, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = &args[1];
    std::fs::write(format!("{out}/columns.txt"), log_columns().join("\n")).unwrap();
    for path in &args[2..] {
        let text = std::fs::read_to_string(path).unwrap();
        let table: toml::Table = text.parse().unwrap();
        let dir = std::path::Path::new(path).parent().unwrap();
        let platform = dir.join(table["platform"].as_str().unwrap());
        let model = stewart_core::platform_file::model_from_toml(
            &std::fs::read_to_string(&platform).unwrap(),
        )
        .unwrap();
        let scenario = Scenario::from_toml(&text).unwrap();
        let mut sim = Simulation::new(&model, scenario).unwrap();
        sim.advance_to(f64::INFINITY).unwrap();
        let log = sim.into_log();
        let name = std::path::Path::new(path)
            .file_stem()
            .unwrap()
            .to_str()
            .unwrap();
        let mut bytes = Vec::with_capacity(8 * log.len());
        for v in &log {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        std::fs::File::create(format!("{out}/{name}.bin"))
            .and_then(|mut f| f.write_all(&bytes))
            .unwrap();
        eprintln!("{name}: {} values", log.len());
    }
}
