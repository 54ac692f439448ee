//! The simulated machine's cost: one millisecond of the plant (ten steps of 0.1 ms on a moving
//! command, the drives' loops included) by each integrator, and the whole `paper-1khz`
//! scenario (15 s, the controller at 1 kHz) by each (docs/benchmarks.md, issue 15).
//!
//! Run: `cargo bench -p stewart-core --bench plant`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use stewart_core::platform_file::model_from_toml;
use stewart_core::pose::{PerLeg, Wrench};
use stewart_core::sim::scenario::Integrator;
use stewart_core::sim::{Plant, Scenario, Simulation};

const REFERENCE: &str = include_str!("../../../presets/reference.toml");
const PAPER_1KHZ: &str = include_str!("../../../python/stewart/scenarios/paper-1khz.toml");
const STEP: f64 = 1e-4;

fn plant_ms(c: &mut Criterion) {
    let model = model_from_toml(REFERENCE).unwrap();
    for integrator in [Integrator::Fine, Integrator::Fast] {
        let mut plant = Plant::at_home(model.clone(), 1, STEP)
            .unwrap()
            .with_integrator(integrator, 10, false)
            .unwrap();
        let home = plant.encoder();
        let mut k = 0u64;
        let name = format!("plant, 1 ms (10 steps of 0.1 ms), {integrator:?}");
        c.bench_function(&name, |b| {
            b.iter(|| {
                for _ in 0..10 {
                    // Each leg follows a 0.5 Hz sine of 1 mm, the commands in step.
                    let t = k as f64 * STEP;
                    let w = std::f64::consts::TAU * 0.5;
                    let pos = home + PerLeg::repeat(1e-3 * (w * t).sin());
                    let vel = PerLeg::repeat(1e-3 * w * (w * t).cos());
                    plant.step(STEP, &pos, &vel, &Wrench::zeros()).unwrap();
                    k += 1;
                }
                black_box(plant.pose().position_base)
            })
        });
    }
}

fn scenario(c: &mut Criterion) {
    let model = model_from_toml(REFERENCE).unwrap();
    let mut group = c.benchmark_group("paper-1khz, 15 s");
    group.sample_size(10);
    for integrator in [Integrator::Fine, Integrator::Fast] {
        let mut s = Scenario::from_toml(PAPER_1KHZ).unwrap();
        s.plant.integrator = integrator;
        group.bench_function(format!("{integrator:?}"), |b| {
            b.iter(|| {
                let mut sim = Simulation::new(&model, s.clone()).unwrap();
                sim.advance_to(f64::INFINITY).unwrap();
                black_box(sim.into_log().len())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, plant_ms, scenario);
criterion_main!(benches);
