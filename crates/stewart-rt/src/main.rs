//! `stewart-rt`: the supervised controller driven at a fixed rate against the simulated
//! machine, with absolute deadlines (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`),
//! optional `SCHED_FIFO` and `mlockall`, recording histograms of the wake-up latency, the
//! controller's compute time and the whole cycle (controller and simulated machine). A cycle
//! that ends after the next deadline is an overrun: reported to the supervisor before the next
//! update (five in a row stop the platform) and counted.
//!
//! With the `ethercat` feature, `--ethercat IFACE` runs a scenario's supervised loop on six
//! CiA 402 drives on EtherCAT instead (the `ethercat` module; docs/machine.md, "EtherCAT").
//!
//! Run `stewart-rt --help`; docs/realtime.md says how to use it with cyclictest on a
//! PREEMPT_RT kernel. Timings are reported, never asserted.

mod args;
mod clock;
#[cfg(feature = "ethercat")]
mod ethercat;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use args::{Args, USAGE};
use stewart_core::controller::supervisor::{Cause, SupervisorState};
use stewart_core::platform_file::model_from_toml;
use stewart_core::sim::{Scenario, Simulation};
use stewart_core::timing::{markdown_table, LatencySeries};

const REFERENCE: &str = include_str!("../../../presets/reference.toml");

/// The most cycles a run may have: the three latency series keep every sample (4 bytes each)
/// for exact quantiles, reserved before the loop (240 MB at this bound; 41 min at 8 kHz).
const MAX_CYCLES: usize = 20_000_000;

/// Why a run failed, and its exit status: 2 for what the user gave (flags, files, a scenario,
/// a platform file), 1 for what happened while running.
struct Failure {
    status: u8,
    message: String,
}

impl From<String> for Failure {
    fn from(message: String) -> Self {
        Self { status: 1, message }
    }
}

/// A failure of what the user gave (exit status 2).
fn input(message: String) -> Failure {
    Failure { status: 2, message }
}

/// A scenario reader's error, said as a scenario's (the core's reader reports a platform
/// file's: the same TOML reader), with what `stewart-rt` does not read named.
fn scenario_error(path: &str, e: stewart_core::Error) -> String {
    match e {
        stewart_core::Error::File {
            path: field,
            message,
        } => {
            let csv = field == "reference.csv";
            let why = if csv {
                ": stewart-rt reads no CSV references (`stewart simulate` does); give profiles"
            } else {
                ""
            };
            format!("{path}: scenario: `{field}`: {message}{why}")
        }
        e => format!("{path}: scenario: {e}"),
    }
}

/// Refuses `--json` onto an input, and one that cannot be written, before any work (a run's
/// results written nowhere after minutes of it). Returns whether the file was created here
/// (to remove if the run fails).
fn check_output(args: &Args) -> Result<bool, Failure> {
    let Some(out) = &args.json else {
        return Ok(false);
    };
    let same = |input: &Option<String>| {
        input.as_ref().is_some_and(|i| {
            let (a, b) = (Path::new(i), Path::new(out));
            a == b || matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
        })
    };
    if same(&args.scenario) || same(&args.platform) {
        return Err(input(format!(
            "--json {out}: that is an input of the run; give another file"
        )));
    }
    let existed = Path::new(out).exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(out)
        .map_err(|e| input(format!("--json {out}: cannot be written: {e}")))?;
    Ok(!existed)
}

/// The paper's scenario (section 3) at the runner's rate: the z sine, a 100 N / -50 N push over
/// the middle fifth of the run, 5 % friction mismatch. The machine steps at most 100 us.
fn scenario_json(args: &Args) -> String {
    let period = 1.0 / args.rate_hz;
    let substeps = (period / 1e-4).ceil().max(1.0);
    let (start, end) = (0.4 * args.seconds, 0.6 * args.seconds);
    format!(
        r#"{{
  "duration": {seconds},
  "controller": {{"period": {period}}},
  "plant": {{"step": {step}, "seed": 7}},
  "estimator": {{"method": "{method}", "accelerations": "drive_velocities"}},
  "reference": {{"z": {{"kind": "sine", "offset": 1.6, "amplitude": 0.2, "frequency_hz": 0.125}}}},
  "impedance": {{"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300], "stiffness": [500,500,500,500,500,500]}},
  "wrench": [{{"start": {start}, "end": {end}, "value": [100, 0, -50, 0, 0, 0]}}],
  "mismatch": {{"friction_scale": 1.05}}
}}"#,
        seconds = args.seconds,
        step = period / substeps,
        method = args.estimator,
    )
}

/// `file`, a path the scenario at `scenario_path` names, resolved against the scenario's folder.
fn beside_scenario(scenario_path: &str, file: &str) -> PathBuf {
    Path::new(scenario_path)
        .parent()
        .unwrap_or(Path::new("."))
        .join(file)
}

/// The text of the platform file a scenario at `scenario_path` names in `field` (`platform`,
/// `plant.platform`): `"reference"`, or a `.toml` file resolved against the scenario's folder,
/// as the Python front end reads them.
fn named_platform(scenario_path: &str, field: &str, name: &str) -> Result<String, String> {
    match name {
        "reference" => Ok(REFERENCE.to_string()),
        p if p.ends_with(".toml") => {
            let path = beside_scenario(scenario_path, p);
            std::fs::read_to_string(&path).map_err(|e| format!("{field}: {}: {e}", path.display()))
        }
        other => Err(format!(
            "{scenario_path}: {field} {other:?}: give a path to a .toml file (or \"reference\")"
        )),
    }
}

/// The scenario to run and the text of the platform file it names, if any.
fn load_scenario(args: &Args) -> Result<(Scenario, Option<String>), String> {
    let Some(path) = &args.scenario else {
        let s = Scenario::from_json(&scenario_json(args)).map_err(|e| format!("scenario: {e}"))?;
        return Ok((s, None));
    };
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let parsed = if path.ends_with(".json") {
        Scenario::from_json(&text)
    } else {
        Scenario::from_toml(&text)
    };
    let scenario = parsed.map_err(|e| scenario_error(path, e))?;
    let platform = match scenario.platform.as_deref() {
        None => None,
        Some(name) => Some(named_platform(path, "platform", name)?),
    };
    Ok((scenario, platform))
}

fn run(args: &Args) -> Result<(), Failure> {
    let created = check_output(args)?;
    match run_checked(args) {
        Ok(false) => Ok(()),
        Ok(true) => Err(Failure {
            status: 130,
            message: "interrupted (what ran is reported above)".into(),
        }),
        Err(f) => {
            if created {
                if let Some(out) = &args.json {
                    let _ = std::fs::remove_file(out);
                }
            }
            Err(f)
        }
    }
}

/// The run; whether it was interrupted (SIGINT, SIGTERM: what ran is reported and written).
fn run_checked(args: &Args) -> Result<bool, Failure> {
    let (scenario, named) = load_scenario(args).map_err(input)?;
    let platform = match (&args.platform, named) {
        (Some(path), _) => {
            std::fs::read_to_string(path).map_err(|e| input(format!("{path}: {e}")))?
        }
        (None, Some(text)) => text,
        (None, None) => REFERENCE.to_string(),
    };
    let model = model_from_toml(&platform).map_err(|e| input(format!("platform: {e}")))?;
    if let Some(interface) = &args.ethercat {
        return run_ethercat(args, interface, &model, scenario)
            .map(|()| false)
            .map_err(Failure::from);
    }
    let period = scenario.controller.period;
    let seconds = scenario.duration;
    let estimator = format!("{:?}", scenario.estimator.method).to_lowercase();
    // The machine's own platform file (`plant.platform`), read as `platform` is.
    let machine = match scenario.plant.platform.as_deref() {
        None => None,
        Some(name) => {
            let scenario_path = args.scenario.as_deref().unwrap_or(".");
            let text = named_platform(scenario_path, "plant.platform", name).map_err(input)?;
            Some(model_from_toml(&text).map_err(|e| input(format!("plant.platform: {e}")))?)
        }
    };
    let cycles = (seconds / period).ceil();
    if cycles.is_nan() || cycles > MAX_CYCLES as f64 {
        return Err(input(format!(
            "{seconds} s at {} Hz is {cycles} cycles, more than {MAX_CYCLES}: the latency \
             series keep every cycle (4 bytes each, three series); run shorter",
            1.0 / period
        )));
    }
    let source = args.scenario.as_deref().unwrap_or("the built-in scenario");
    let mut sim = Simulation::with_machine(&model, machine.as_ref(), scenario)
        .map_err(|e| input(format!("{source}: scenario: {e}")))?;
    let (_, samples) = sim.progress();

    // Real-time settings before the loop; refusals are reported, and the run goes on.
    if args.mlock {
        println!("mlockall: {}", clock::lock_memory());
    }
    if let Some(priority) = args.fifo_priority {
        println!("SCHED_FIFO {priority}: {}", clock::set_fifo(priority));
    }

    let mut wake = LatencySeries::with_capacity("wake-up latency", samples);
    let mut compute = LatencySeries::with_capacity("controller update (while it ran)", samples);
    let mut cycle = LatencySeries::with_capacity("cycle (controller + simulated machine)", samples);
    let period_ns = (1e9 * period).round() as u64;
    let mut overruns = 0usize;
    let mut late = false;
    clock::catch_interrupts();
    let mut deadline = clock::now_ns() + period_ns;
    while !sim.done() && !clock::interrupted() {
        clock::sleep_until(deadline);
        let woke = clock::now_ns();
        wake.record(u128::from(woke.saturating_sub(deadline)));
        if late {
            let t = sim.time_s();
            sim.supervisor_mut().report_overrun(t);
        }
        sim.step_with(|controller, inputs, drive_fault| {
            let t0 = clock::now_ns();
            let out = controller.update(inputs, drive_fault);
            // Only samples on which the controller ran (not the cheap ones after a stop).
            if out.controller.is_some() {
                compute.record(u128::from(clock::now_ns() - t0));
            }
            out
        })
        .map_err(|e| format!("simulation: {e}"))?;
        // Nothing reads the log here: forgotten every cycle, so that it stays one row (it
        // grew 10 MB/s at 8 kHz, page faults inside the timed cycle, all of it locked).
        sim.clear_log();
        let end = clock::now_ns();
        cycle.record(u128::from(end - woke));
        deadline += period_ns;
        late = end > deadline;
        if late {
            overruns += 1;
            // Skip the deadlines already missed: the next cycle starts on the period grid.
            while deadline < end {
                deadline += period_ns;
            }
        }
    }

    let series = [wake, compute, cycle];
    let (ran, _) = sim.progress();
    let interrupted = clock::interrupted();
    if interrupted {
        println!(
            "interrupted after {ran} of {samples} cycles ({:.3} s)",
            sim.time_s()
        );
    }
    println!(
        "{ran} cycles at {} Hz ({} s), estimator {}; times in us",
        1.0 / period,
        ran as f64 * period,
        estimator
    );
    print!("{}", markdown_table(&series));
    let state = sim.supervisor().state();
    println!("overruns: {overruns}; supervisor state at the end: {state:?}");
    let overrun_events = sim
        .supervisor()
        .events()
        .filter(|e| e.cause == Cause::Overrun)
        .count();
    for e in sim
        .supervisor()
        .events()
        .filter(|e| e.cause != Cause::Overrun)
    {
        println!(
            "  event at {:.4} s: {:?} -> {:?}",
            e.time_s, e.cause, e.state
        );
    }
    println!(
        "  ({overrun_events} overrun events kept; {} overruns reported in all)",
        sim.supervisor().overrun_count()
    );
    if let Some(path) = &args.json {
        let body: Vec<String> = series.iter().map(|s| s.to_json()).collect();
        let text = format!(
            "{{\"rate_hz\": {}, \"seconds\": {}, \"estimator\": \"{}\", \"overruns\": {overruns}, \"final_state\": \"{state:?}\", \"interrupted\": {interrupted}, \"series\": [\n{}\n]}}\n",
            1.0 / period,
            ran as f64 * period,
            estimator,
            body.join(",\n")
        );
        std::fs::write(path, text).map_err(|e| format!("{path}: {e}"))?;
        println!("histograms: {path}");
    }
    if state != SupervisorState::Running {
        println!("note: the supervisor left Running (see the events above)");
    }
    Ok(interrupted)
}

/// The scenario on six EtherCAT drives (real-time settings first, as for the simulation).
#[cfg(feature = "ethercat")]
fn run_ethercat(
    args: &Args,
    interface: &str,
    model: &stewart_core::Model,
    scenario: Scenario,
) -> Result<(), String> {
    if args.mlock {
        println!("mlockall: {}", clock::lock_memory());
    }
    if let Some(priority) = args.fifo_priority {
        println!("SCHED_FIFO {priority}: {}", clock::set_fifo(priority));
    }
    let machine = ethercat::machine::MachineArgs {
        interface: interface.to_string(),
        rated_current_a: args.rated_current,
        offsets_m: args.offsets,
    };
    match ethercat::machine::run(model, scenario, &machine) {
        Ok(true) => Ok(()),
        Ok(false) => Err("the run ended in a fault (see above)".into()),
        Err(e) => Err(format!("ethercat: {e}")),
    }
}

/// Without the feature `Args::parse` refuses `--ethercat`.
#[cfg(not(feature = "ethercat"))]
fn run_ethercat(_: &Args, _: &str, _: &stewart_core::Model, _: Scenario) -> Result<(), String> {
    Err("built without the `ethercat` feature".into())
}

fn main() -> ExitCode {
    let args = match Args::parse(std::env::args().skip(1)) {
        Ok(Some(a)) => a,
        Ok(None) => {
            print!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("stewart-rt: {e}\n\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("stewart-rt: {}", f.message);
            ExitCode::from(f.status)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_plant_platform_named_a_preset_was_read_as_a_file() {
        // `plant.platform = "reference"` is the preset in the Python front end; the runner
        // read it as a file beside the scenario. Both fields now resolve alike.
        for field in ["platform", "plant.platform"] {
            assert_eq!(
                named_platform("some/scenario.toml", field, "reference").unwrap(),
                REFERENCE
            );
            let e = named_platform("some/scenario.toml", field, "machine.txt").unwrap_err();
            assert!(e.contains(field) && e.contains(".toml"), "{e}");
        }
        let folder = std::env::temp_dir().join("stewart_rt_named_platform");
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::write(folder.join("machine.toml"), "# a machine\n").unwrap();
        let scenario = folder.join("scenario.toml");
        let text = named_platform(scenario.to_str().unwrap(), "plant.platform", "machine.toml");
        assert_eq!(text.unwrap(), "# a machine\n");
        let missing = named_platform(scenario.to_str().unwrap(), "plant.platform", "none.toml");
        assert!(missing.unwrap_err().starts_with("plant.platform: "));
    }
}
