//! Criterion benchmarks of the per-sample model functions: one sample and batches of 10,000.
//!
//! Run: `cargo bench -p stewart-core --bench model`. Figures go to docs/benchmarks.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use nalgebra::{Rotation3, Vector3};
use std::hint::black_box;
use stewart_core::dynamics::inverse_dynamics;
use stewart_core::forward_kinematics::{forward_kinematics, FkSettings};
use stewart_core::kinematics::{condition_number, update_position, update_velocity};
use stewart_core::platform_file::model_from_toml;
use stewart_core::{Pose, Twist, TwistRate, Wrench};

const REFERENCE: &str = include_str!("../../../presets/reference.toml");

/// Deterministic poses along a smooth path through the workspace (no RNG dependency).
fn poses(n: usize) -> Vec<Pose> {
    (0..n)
        .map(|k| {
            let t = k as f64 * 1e-3;
            Pose::new(
                Vector3::new(
                    0.1 * (1.3 * t).sin(),
                    0.1 * (0.7 * t).cos(),
                    1.6 + 0.2 * (0.8 * t).sin(),
                ),
                Rotation3::new(Vector3::new(
                    0.1 * (0.9 * t).sin(),
                    0.1 * (1.1 * t).cos(),
                    0.1 * (0.5 * t).sin(),
                )),
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let model = model_from_toml(REFERENCE).unwrap();
    let mut data = model.data();
    let path = poses(10_000);
    let pose = path[1234];
    let twist = Twist::new(0.1, -0.05, 0.2, 0.05, -0.1, 0.08);
    let accel = TwistRate::new(0.5, 0.2, -0.4, 0.3, 0.1, -0.2);
    let wrench = Wrench::new(100.0, 0.0, -50.0, 5.0, -3.0, 1.0);
    update_position(&model, &mut data, &pose);
    let lengths = data.leg_lengths_m;
    // Warm start as on a machine: the previous sample's pose (1 ms earlier on the path).
    let previous = path[1233];
    let settings = FkSettings {
        condition_limit: f64::INFINITY,
        ..FkSettings::default()
    };
    let lengths_path: Vec<_> = path
        .iter()
        .map(|p| {
            update_position(&model, &mut data, p);
            data.leg_lengths_m
        })
        .collect();

    let mut g = c.benchmark_group("single");
    g.bench_function("ik_and_jacobian", |b| {
        b.iter(|| update_position(&model, &mut data, black_box(&pose)))
    });
    g.bench_function("ik_jacobian_and_leg_rates", |b| {
        b.iter(|| update_velocity(&model, &mut data, black_box(&pose), black_box(&twist)))
    });
    g.bench_function("condition_number", |b| {
        update_position(&model, &mut data, &pose);
        b.iter(|| condition_number(&model, black_box(&data)))
    });
    g.bench_function("fk_warm_start", |b| {
        b.iter(|| {
            forward_kinematics(
                &model,
                &mut data,
                black_box(&lengths),
                black_box(&previous),
                &settings,
            )
            .unwrap()
        })
    });
    g.bench_function("fk_from_home", |b| {
        b.iter(|| {
            forward_kinematics(
                &model,
                &mut data,
                black_box(&lengths),
                black_box(&model.home),
                &settings,
            )
            .unwrap()
        })
    });
    g.bench_function("fk_warm_start_with_condition_check", |b| {
        let s = FkSettings::default();
        b.iter(|| {
            forward_kinematics(
                &model,
                &mut data,
                black_box(&lengths),
                black_box(&previous),
                &s,
            )
            .unwrap()
        })
    });
    g.bench_function("inverse_dynamics", |b| {
        b.iter(|| {
            inverse_dynamics(&model, &mut data, black_box(&pose), &twist, &accel, &wrench).unwrap()
        })
    });
    g.finish();

    let mut g = c.benchmark_group("batch_10000");
    g.throughput(Throughput::Elements(path.len() as u64));
    g.bench_function("ik_and_jacobian", |b| {
        b.iter(|| {
            for p in &path {
                update_position(&model, &mut data, black_box(p));
            }
        })
    });
    g.bench_function("fk_streaming_warm_start", |b| {
        b.iter_batched(
            || path[0],
            |mut last| {
                for l in &lengths_path {
                    last = forward_kinematics(&model, &mut data, black_box(l), &last, &settings)
                        .unwrap()
                        .pose;
                }
                last
            },
            BatchSize::SmallInput,
        )
    });
    g.bench_function("inverse_dynamics", |b| {
        b.iter(|| {
            for p in &path {
                black_box(
                    inverse_dynamics(&model, &mut data, black_box(p), &twist, &accel, &wrench)
                        .unwrap(),
                );
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
