//! The drive layer's cost per cycle for six CiA 402 drives: the master's checks and
//! measurement (`Master::receive`), its RxPDOs (`Master::send`) and the PDO images' byte
//! encoding both ways, on six drives in Operation enabled following a moving command. The
//! simulated drives and their plant are not timed (they stand for the bus and the machine).
//!
//! Run: `cargo bench -p stewart-core --bench cia402`. Figures go to docs/benchmarks.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;
use stewart_core::cia402::pdo::{RX_BYTES, TX_BYTES};
use stewart_core::cia402::sim_drive::{SimDriveParams, SimDrives};
use stewart_core::cia402::{Master, MasterParams, MasterState, RxPdo, TxPdo, Units, UnitsParams};
use stewart_core::platform_file::model_from_toml;
use stewart_core::sim::Plant;
use stewart_core::PerLeg;

const REFERENCE: &str = include_str!("../../../presets/reference.toml");
const PERIOD: f64 = 1e-3;

/// Six enabled drives on the reference plant and their master, a cycle count.
fn enabled() -> (SimDrives, Master, u32) {
    let model = model_from_toml(REFERENCE).unwrap();
    let units = Units::new(UnitsParams::from_model(&model, 10.0)).unwrap();
    let plant = Plant::at_home(model.clone(), 1, 1e-4).unwrap();
    let mut drives = SimDrives::new(plant, SimDriveParams::default(), units, PERIOD, 1e-4).unwrap();
    let params = MasterParams {
        period_s: PERIOD,
        ..Default::default()
    };
    let mut master = Master::new(params, units).unwrap();
    master.enable().unwrap();
    let mut k = 0;
    while master.state() != MasterState::Enabled {
        let tx = drives.read();
        master.receive(k as f64 * PERIOD, &tx);
        let rx = master.send(None);
        drives.write(&rx.map(Some));
        drives.advance(|_, _| Default::default()).unwrap();
        k += 1;
        assert!(k < 1000, "not enabled");
    }
    (drives, master, k)
}

fn bench(c: &mut Criterion) {
    let (mut drives, mut master, mut k) = enabled();
    // One set of TxPDO images as they come off the bus, and the commands of a slow sine.
    let tx = drives.read();
    let bytes: [[u8; TX_BYTES]; 6] = core::array::from_fn(|i| tx[i].unwrap().encode());
    let start = master.targets_m();
    c.bench_function(
        "six drives: decode TxPDOs, receive, send, encode RxPDOs",
        |b| {
            b.iter_batched(
                || {
                    k += 1;
                    let t = k as f64 * PERIOD;
                    let s = 1e-4 * (t * 2.0).sin();
                    (
                        t,
                        start.add_scalar(s),
                        PerLeg::from_element(2e-4 * (t * 2.0).cos()),
                    )
                },
                |(t, pos, vel)| {
                    let tx: [Option<TxPdo>; 6] =
                        core::array::from_fn(|i| Some(TxPdo::decode(black_box(&bytes[i]))));
                    let m = master.receive(t, &tx);
                    let rx: [RxPdo; 6] = master.send(Some((&pos, &vel)));
                    let out: [[u8; RX_BYTES]; 6] = core::array::from_fn(|i| rx[i].encode());
                    black_box((m, out))
                },
                BatchSize::SmallInput,
            )
        },
    );
    assert_eq!(master.state(), MasterState::Enabled, "{:?}", master.fault());
    c.bench_function("six drives: receive only (checks and SI units)", |b| {
        b.iter_batched(
            || {
                k += 1;
                k as f64 * PERIOD
            },
            |t| black_box(master.receive(t, black_box(&tx))),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
