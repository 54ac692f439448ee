//! Latency of the control tick: the full supervised update and each of its parts, one sample
//! at a time on one thread, over `STEWART_LATENCY_SAMPLES` samples (default 1,000,000), reported
//! as median, p99, p99.9 and max and as a histogram.
//!
//! Run: `cargo bench -p stewart-core --bench latency` (add `-- --json out.json` to keep the
//! histograms, `-- --only TEXT` to run only the series whose name contains TEXT, e.g. under
//! `perf record`). The inputs are a machine following the paper's z sine at 1 kHz, pushed by
//! 100 N in x for the middle third (`tests/common`): encoders and currents consistent with the
//! dynamics, so the estimator, the admittance and the supervisor do their real work. Each
//! sample is timed with `Instant` around the call; the clock's own cost is measured and
//! reported, not subtracted.
//!
//! The stages of the update are timed on their own over the same inputs, in the same run, so
//! that their ratios to the full update are comparable: the controller without its supervisor,
//! forward kinematics with and without its condition check, the three condition numbers
//! (exact, bound, estimate), each estimator front, the clone of its state the controller
//! commits, the admittance and inverse kinematics.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;
use stewart_core::controller::admittance::{Admittance, ImpedanceParams};
use stewart_core::controller::observer::{EstimatorInput, Method, WrenchObserver};
use stewart_core::controller::supervisor::{
    SupervisedController, SupervisorParams, SupervisorState,
};
use stewart_core::controller::{Controller, ControllerInputs, ControllerParams};
use stewart_core::forward_kinematics::{forward_kinematics, FkSettings};
use stewart_core::kinematics::{
    condition_bound, condition_estimate, condition_number, leg_accelerations, update_position,
    update_velocity,
};
use stewart_core::timing::{markdown_table, LatencySeries};
use stewart_core::{Model, Wrench};

const PERIOD: f64 = 1e-3;

/// Times `f(k)` for k in 0..n; `prepare(k)` runs before each, untimed.
fn time<P, F, S>(name: &str, n: usize, mut state: S, mut prepare: P, mut f: F) -> LatencySeries
where
    P: FnMut(&mut S, usize),
    F: FnMut(&mut S, usize),
{
    let mut series = LatencySeries::with_capacity(name, n);
    for k in 0..n {
        prepare(&mut state, k);
        let t0 = Instant::now();
        f(&mut state, k);
        series.record(t0.elapsed().as_nanos());
    }
    series
}

struct Tick {
    model: Model,
    gen: stewart_core::Data,
    inputs: ControllerInputs,
}

impl Tick {
    fn new(model: &Model) -> Self {
        Self {
            model: model.clone(),
            gen: model.data(),
            inputs: common::moving_machine_inputs(model, &mut model.data(), 0, 1, PERIOD),
        }
    }
    fn next(&mut self, k: usize, n: usize) {
        self.inputs = common::moving_machine_inputs(&self.model, &mut self.gen, k, n, PERIOD);
    }
}

fn controller(model: &Model, method: Method) -> Controller {
    let mut params = ControllerParams::paper(PERIOD);
    params.estimator.method = method;
    Controller::new(model.clone(), params).unwrap()
}

fn supervised(model: &Model, method: Method) -> SupervisedController {
    SupervisedController::new(controller(model, method), SupervisorParams::default()).unwrap()
}

/// [`supervised`] with the accelerations from the drives' velocities (the configuration's
/// default), whose lag the estimator measures every update (`controller::velocity_lag`).
fn supervised_drive_velocities(model: &Model, method: Method) -> SupervisedController {
    let mut params = ControllerParams::paper(PERIOD);
    params.estimator.method = method;
    params.estimator.use_drive_velocities = true;
    let c = Controller::new(model.clone(), params).unwrap();
    SupervisedController::new(c, SupervisorParams::default()).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let json = args
        .iter()
        .position(|a| a == "--json")
        .and_then(|i| args.get(i + 1).cloned());
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1).cloned());
    let want = |name: &str| only.as_ref().is_none_or(|o| name.contains(o.as_str()));
    let n: usize = std::env::var("STEWART_LATENCY_SAMPLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    let model = common::reference();
    let methods = [
        (
            "paper",
            Method::Paper {
                current_process_noise_a2_per_s: 1e-3,
            },
        ),
        (
            "momentum",
            Method::Momentum {
                bandwidth_rad_s: 50.0,
            },
        ),
        (
            "kalman",
            Method::Kalman {
                force_noise_n2_per_s: 3e3,
            },
        ),
    ];
    let mut series = vec![time(
        "clock (Instant::now twice)",
        n,
        (),
        |_, _| {},
        |_, _| {},
    )];
    let settings = FkSettings::default();
    let unchecked = FkSettings {
        condition_limit: f64::INFINITY,
        ..settings
    };
    for (name, method) in methods {
        let label = format!("full update, {name}");
        if !want(&label) {
            continue;
        }
        let mut running = 0usize;
        let s = time(
            &label,
            n,
            (Tick::new(&model), supervised(&model, method)),
            |(tick, _), k| tick.next(k, n),
            |(tick, sc), _| {
                let out = sc.update(black_box(&tick.inputs), false);
                running += usize::from(out.state == SupervisorState::Running);
                black_box(out);
            },
        );
        assert!(
            running > n - 10,
            "{name}: the controller stopped ({running} of {n})"
        );
        series.push(s);
    }
    // From the drives' velocities: their lag measured every update.
    for (name, method) in methods {
        let label = format!("full update from drive velocities, {name}");
        if !want(&label) {
            continue;
        }
        series.push(time(
            &label,
            n,
            (
                Tick::new(&model),
                supervised_drive_velocities(&model, method),
            ),
            |(tick, _), k| tick.next(k, n),
            |(tick, sc), _| {
                black_box(sc.update(black_box(&tick.inputs), false));
            },
        ));
    }
    // With a start tare that finds a weight: the tared load's inertia is followed and fitted
    // in every update after it (`controller::load_inertia::LoadInertia`).
    for ((name, method), inertia) in methods.into_iter().flat_map(|m| [(m, true), (m, false)]) {
        let label = if inertia {
            format!("full update with a start tare, {name}")
        } else {
            format!("full update with a start tare, no load inertia, {name}")
        };
        if !want(&label) {
            continue;
        }
        let mut params = ControllerParams::paper(PERIOD);
        params.estimator.method = method;
        params.estimator.start_tare_s = 0.3;
        params.estimator.tare_inertia = inertia;
        let c = Controller::new(model.clone(), params).unwrap();
        let sc = SupervisedController::new(c, SupervisorParams::default()).unwrap();
        series.push(time(
            &label,
            n,
            (Tick::new(&model), sc),
            |(tick, _), k| tick.next(k, n),
            |(tick, sc), _| {
                black_box(sc.update(black_box(&tick.inputs), false));
            },
        ));
    }
    // The stages, each on the same inputs. The controller without its supervisor: the
    // difference to the full update is the supervisor's share.
    for (name, method) in methods {
        let label = format!("controller update (no supervisor), {name}");
        if want(&label) {
            series.push(time(
                &label,
                n,
                (Tick::new(&model), controller(&model, method)),
                |(tick, _), k| tick.next(k, n),
                |(tick, c), _| {
                    black_box(c.update(black_box(&tick.inputs)).unwrap());
                },
            ));
        }
    }
    for (label, fk) in [
        (
            "forward kinematics (warm start, condition check as in the loop)",
            settings,
        ),
        (
            "forward kinematics (warm start, no condition check)",
            unchecked,
        ),
    ] {
        if want(label) {
            series.push(time(
                label,
                n,
                (Tick::new(&model), model.data(), model.home),
                |(tick, _, _), k| tick.next(k, n),
                |(tick, data, last), _| {
                    *last = forward_kinematics(&model, data, &tick.inputs.leg_lengths_m, last, &fk)
                        .unwrap()
                        .pose;
                },
            ));
        }
    }
    // A control: the same pure computation on the same input every time. Its tail is the
    // machine's (interrupts, the hypervisor), not the code's.
    let fixed = {
        let mut data = model.data();
        update_position(&model, &mut data, &model.home);
        data.leg_lengths_m
    };
    let label = "control: forward kinematics, same input each time";
    if want(label) {
        series.push(time(
            label,
            n,
            model.data(),
            |_, _| {},
            |data, _| {
                let sol =
                    forward_kinematics(&model, data, black_box(&fixed), &model.home, &settings);
                black_box(sol.unwrap());
            },
        ));
    }
    type Condition = fn(&Model, &stewart_core::Data) -> f64;
    let conditions: [(&str, Condition); 3] = [
        (
            "condition number, exact (eigenvalues of J^T J)",
            condition_number,
        ),
        (
            "condition bound (LU, ||A||_F ||A^-1||_F; the guard's)",
            condition_bound,
        ),
        (
            "condition estimate (LU, Hager-Higham 1-norm)",
            condition_estimate,
        ),
    ];
    for (label, f) in conditions {
        if want(label) {
            series.push(time(
                label,
                n,
                (Tick::new(&model), model.data()),
                |(tick, data), k| {
                    tick.next(k, n);
                    update_position(&model, data, &tick.inputs.pose_ref);
                },
                |(_, data), _| {
                    black_box(f(&model, black_box(data)));
                },
            ));
        }
    }
    for (name, method) in methods {
        let mut params = ControllerParams::paper(PERIOD);
        params.estimator.method = method;
        let observer = WrenchObserver::new(params.estimator, PERIOD, &model).unwrap();
        let label = format!("estimator front, {name}");
        if want(&label) {
            series.push(time(
                &label,
                n,
                (Tick::new(&model), model.data(), observer),
                |(tick, _, _), k| tick.next(k, n),
                |(tick, data, est), _| {
                    let i = &tick.inputs;
                    let input = EstimatorInput {
                        pose: i.pose_ref,
                        leg_lengths_m: i.leg_lengths_m,
                        leg_rates_m_s: Some(i.leg_rates_m_s),
                        currents_a: i.motor_currents_a,
                        dt_s: PERIOD,
                        reference_twist_base: None,
                    };
                    black_box(est.update(&model, data, &input).unwrap());
                },
            ));
        }
        let label = format!("clone of the estimator front's state, {name}");
        if want(&label) {
            series.push(time(
                &label,
                n,
                observer,
                |_, _| {},
                |est, _| {
                    black_box(*black_box(&*est));
                },
            ));
        }
    }
    let label = "admittance step";
    if want(label) {
        series.push(time(
            label,
            n,
            Admittance::new(&ImpedanceParams::uniform(20.0, 300.0, 500.0), PERIOD).unwrap(),
            |_, _| {},
            |adm, k| {
                let f = if k % 2000 < 1000 { 100.0 } else { 0.0 };
                adm.step(black_box(&Wrench::new(f, 0.0, -f / 2.0, 0.0, 0.0, 0.0)));
            },
        ));
    }
    let label = "inverse kinematics (legs, rates, accelerations)";
    if want(label) {
        series.push(time(
            label,
            n,
            (Tick::new(&model), model.data()),
            |(tick, _), k| tick.next(k, n),
            |(tick, data), _| {
                let i = &tick.inputs;
                update_velocity(&model, data, &i.pose_ref, &i.twist_ref);
                black_box(leg_accelerations(data, &i.twist_rate_ref));
            },
        ));
    }

    println!("samples per series: {n}; period {PERIOD} s; times in us");
    print!("{}", markdown_table(&series));
    if let Some(path) = json {
        let body: Vec<String> = series.iter().map(|s| s.to_json()).collect();
        std::fs::write(&path, format!("[\n{}\n]\n", body.join(",\n")))
            .expect("write the histogram file");
        println!("histograms: {path}");
    }
}
