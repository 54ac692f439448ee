//! Latency of the control tick: the full supervised update and each of its parts, one sample
//! at a time on one thread, over `STEWART_LATENCY_SAMPLES` samples (default 1,000,000), reported
//! as median, p99, p99.9 and max and as a histogram.
//!
//! Run: `cargo bench -p stewart-core --bench latency` (add `-- --json out.json` to keep the
//! histograms). The inputs are a machine following the paper's z sine at 1 kHz, pushed by
//! 100 N in x for the middle third (`tests/common`): encoders and currents consistent with the
//! dynamics, so the estimator, the admittance and the supervisor do their real work. Each
//! sample is timed with `Instant` around the call; the clock's own cost is measured and
//! reported, not subtracted.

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
    condition_number, leg_accelerations, update_position, update_velocity,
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

fn supervised(model: &Model, method: Method) -> SupervisedController {
    let mut params = ControllerParams::paper(PERIOD);
    params.estimator.method = method;
    SupervisedController::new(
        Controller::new(model.clone(), params).unwrap(),
        SupervisorParams::default(),
    )
    .unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let json = args
        .iter()
        .position(|a| a == "--json")
        .and_then(|i| args.get(i + 1).cloned());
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
    for (name, method) in methods {
        let mut running = 0usize;
        let s = time(
            &format!("full update, {name}"),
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
    // The parts, each on the same inputs.
    series.push(time(
        "forward kinematics (warm start)",
        n,
        (Tick::new(&model), model.data(), model.home),
        |(tick, _, _), k| tick.next(k, n),
        |(tick, data, last), _| {
            *last = forward_kinematics(&model, data, &tick.inputs.leg_lengths_m, last, &settings)
                .unwrap()
                .pose;
        },
    ));
    // A control: the same pure computation on the same input every time. Its tail is the
    // machine's (interrupts, the hypervisor), not the code's.
    let fixed = {
        let mut data = model.data();
        update_position(&model, &mut data, &model.home);
        data.leg_lengths_m
    };
    series.push(time(
        "control: forward kinematics, same input each time",
        n,
        model.data(),
        |_, _| {},
        |data, _| {
            let sol = forward_kinematics(&model, data, black_box(&fixed), &model.home, &settings);
            black_box(sol.unwrap());
        },
    ));
    for (name, method) in methods {
        let mut params = ControllerParams::paper(PERIOD);
        params.estimator.method = method;
        series.push(time(
            &format!("estimator, {name}"),
            n,
            (
                Tick::new(&model),
                model.data(),
                WrenchObserver::new(params.estimator, PERIOD, &model).unwrap(),
            ),
            |(tick, _, _), k| tick.next(k, n),
            |(tick, data, est), _| {
                let i = &tick.inputs;
                let input = EstimatorInput {
                    pose: i.pose_ref,
                    leg_lengths_m: i.leg_lengths_m,
                    leg_rates_m_s: Some(i.leg_rates_m_s),
                    currents_a: i.motor_currents_a,
                    dt_s: PERIOD,
                };
                black_box(est.update(&model, data, &input).unwrap());
            },
        ));
    }
    series.push(time(
        "admittance step",
        n,
        Admittance::new(&ImpedanceParams::uniform(20.0, 300.0, 500.0), PERIOD).unwrap(),
        |_, _| {},
        |adm, k| {
            let f = if k % 2000 < 1000 { 100.0 } else { 0.0 };
            adm.step(black_box(&Wrench::new(f, 0.0, -f / 2.0, 0.0, 0.0, 0.0)));
        },
    ));
    series.push(time(
        "inverse kinematics (legs, rates, accelerations)",
        n,
        (Tick::new(&model), model.data()),
        |(tick, _), k| tick.next(k, n),
        |(tick, data), _| {
            let i = &tick.inputs;
            update_position(&model, data, &i.pose_ref);
            update_velocity(&model, data, &i.pose_ref, &i.twist_ref);
            black_box(leg_accelerations(data, &i.twist_rate_ref));
        },
    ));
    series.push(time(
        "supervisor's condition number (eigenvalues of J^T J)",
        n,
        (Tick::new(&model), model.data()),
        |(tick, data), k| {
            tick.next(k, n);
            update_position(&model, data, &tick.inputs.pose_ref);
        },
        |(_, data), _| {
            black_box(condition_number(&model, data));
        },
    ));

    println!("samples per series: {n}; period {PERIOD} s; times in us");
    print!("{}", markdown_table(&series));
    if let Some(path) = json {
        let body: Vec<String> = series.iter().map(|s| s.to_json()).collect();
        std::fs::write(&path, format!("[\n{}\n]\n", body.join(",\n")))
            .expect("write the histogram file");
        println!("histograms: {path}");
    }
}
