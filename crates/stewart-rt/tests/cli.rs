//! `stewart-rt` as a user runs it: its outputs never onto its inputs nor lost, what the user
//! gave refused with exit status 2 and said as what it is (a hostile review, 2026-12-25).

use std::path::PathBuf;
use std::process::{Command, Output};

fn rt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stewart-rt"))
        .args(args)
        .output()
        .expect("stewart-rt runs")
}

fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stewart-rt-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn regression_json_onto_its_own_scenario_replaced_it() {
    let dir = folder("onto");
    let scenario = dir.join("s.toml");
    let text = "duration = 0.2\n";
    std::fs::write(&scenario, text).unwrap();
    let s = scenario.to_str().unwrap();
    let o = rt(&["--scenario", s, "--json", s]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("input of the run"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&scenario).unwrap(), text);
}

#[test]
fn regression_an_unwritable_json_was_found_only_after_the_run() {
    let start = std::time::Instant::now();
    let o = rt(&["--seconds", "3", "--json", "/nonexistent-folder/x.json"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot be written"), "{}", stderr(&o));
    // Refused before the loop: nothing ran (the run would take 3 s).
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(start.elapsed().as_secs_f64() < 3.0);
}

#[test]
fn regression_scenario_errors_were_said_as_a_platform_files_with_status_1() {
    let dir = folder("errors");
    let nan = dir.join("nan.toml");
    std::fs::write(&nan, "duration = 1.0\n[impedance]\ncenter = [0, nan, 0]\n").unwrap();
    let o = rt(&["--scenario", nan.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("scenario: `impedance.center[1]`") && !e.contains("platform file"),
        "{e}"
    );
    let csv = dir.join("csv.toml");
    std::fs::write(&csv, "duration = 1.0\n[reference]\ncsv = \"x.csv\"\n").unwrap();
    let e = stderr(&rt(&["--scenario", csv.to_str().unwrap()]));
    assert!(e.contains("reads no CSV references"), "{e}");
}

#[test]
fn regression_a_day_at_20_khz_aborted_on_its_log_reservation() {
    // 2.2 TB asked for the whole log, then 7 GB of latency samples: now the log stays one row
    // (cleared every cycle) and a run beyond the latency series' bound is refused by name.
    let o = rt(&["--rate", "20000", "--seconds", "86400"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cycles, more than"), "{}", stderr(&o));
}

#[test]
fn regression_an_interrupted_run_reported_and_wrote_nothing() {
    let dir = folder("interrupt");
    let json = dir.join("run.json");
    let child = Command::new(env!("CARGO_BIN_EXE_stewart-rt"))
        .args(["--rate", "1000", "--seconds", "60", "--json"])
        .arg(&json)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // SAFETY: plain system call on the child's pid.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("interrupted after"), "{out}");
    let text = std::fs::read_to_string(&json).unwrap();
    assert!(text.contains("\"interrupted\": true"), "{text}");
}

#[test]
fn regression_a_refused_move_did_not_name_the_scenario_file() {
    let dir = folder("move");
    let path = dir.join("move.toml");
    // The CI scenario with a move far too fast for the legs.
    let short = include_str!("short.toml").replace("../../../presets/reference.toml", "reference");
    let text = format!(
        "{short}\n[[reference.moves]]\nstart = 0.1\nduration = 0.01\nto = [0.3, 0, 1.7, 0, 0, 0]\n"
    );
    std::fs::write(&path, text).unwrap();
    let o = rt(&["--scenario", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("move.toml: scenario:") && e.contains("reference.moves"),
        "{e}"
    );
}
