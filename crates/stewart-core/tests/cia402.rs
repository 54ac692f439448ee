//! The drive layer (`cia402`): the profile's statusword table and state diagram, the process
//! images' bytes, the units against hand computations on the reference platform, the master
//! walking six simulated drives to Operation enabled, the supervised controller in closed loop
//! through them against the plain simulation, each injected fault reaching the supervisor, and
//! no allocation per cycle.

mod alloc_count;
mod common;

use alloc_count::{allocations, COUNTING};

use stewart_core::cia402::master::{FaultKind, ERROR_NO_RESPONSE};
use stewart_core::cia402::od::{ERROR_FOLLOWING, MODE_CSP};
use stewart_core::cia402::pdo::{RX_BYTES, TX_BYTES};
use stewart_core::cia402::sim_drive::{InjectedFault, SimDriveParams, SimDrives};
use stewart_core::cia402::state::{commanded, fault_reset_edge, Transition};
use stewart_core::cia402::{
    Command, CurrentSource, DriveFaultReport, DriveState, Master, MasterParams, MasterState, RxPdo,
    TxPdo, Units, UnitsParams,
};
use stewart_core::controller::supervisor::{Cause, SupervisedController, SupervisorState};
use stewart_core::controller::{Controller, ControllerInputs};
use stewart_core::sim::{log_columns, Plant, Scenario, Simulation};
use stewart_core::{Model, PerLeg};

// ---------------------------------------------------------------- allocation counting

// ---------------------------------------------------------------- the profile's tables

/// The statusword table of CiA 402 as printed (bit 15 first; `x`: don't care).
const PROFILE_TABLE: [(&str, DriveState); 8] = [
    ("xxxx xxxx x0xx 0000", DriveState::NotReadyToSwitchOn),
    ("xxxx xxxx x1xx 0000", DriveState::SwitchOnDisabled),
    ("xxxx xxxx x01x 0001", DriveState::ReadyToSwitchOn),
    ("xxxx xxxx x01x 0011", DriveState::SwitchedOn),
    ("xxxx xxxx x01x 0111", DriveState::OperationEnabled),
    ("xxxx xxxx x00x 0111", DriveState::QuickStopActive),
    ("xxxx xxxx x0xx 1111", DriveState::FaultReactionActive),
    ("xxxx xxxx x0xx 1000", DriveState::Fault),
];

fn matches_pattern(pattern: &str, word: u16) -> bool {
    let bits: Vec<char> = pattern.chars().filter(|c| *c != ' ').collect();
    assert_eq!(bits.len(), 16);
    bits.iter().enumerate().all(|(k, c)| {
        let bit = (word >> (15 - k)) & 1;
        match c {
            'x' => true,
            '0' => bit == 0,
            '1' => bit == 1,
            _ => unreachable!(),
        }
    })
}

#[test]
fn every_statusword_decodes_as_the_profiles_table_says_including_dont_care_bits() {
    let mut per_state = [0usize; 8];
    for word in 0..=u16::MAX {
        let by_table: Vec<DriveState> = PROFILE_TABLE
            .iter()
            .filter(|(p, _)| matches_pattern(p, word))
            .map(|&(_, s)| s)
            .collect();
        assert!(by_table.len() <= 1, "patterns overlap at {word:#06x}");
        assert_eq!(
            DriveState::from_statusword(word),
            by_table.first().copied(),
            "statusword {word:#06x}"
        );
        if let Some(s) = by_table.first() {
            per_state[*s as usize] += 1;
        }
    }
    // Each state has 2^(number of x) words: 11 free bits where the quick-stop bit is free, 10
    // where it is not.
    assert_eq!(per_state, [2048, 2048, 1024, 1024, 1024, 1024, 2048, 2048]);
    // Warning, remote, target reached, the mode bits and the manufacturer's bits change nothing.
    let oe = 0x0027u16;
    for extra in [
        0x0010, 0x0080, 0x0100, 0x0200, 0x0400, 0x0800, 0x1000, 0x2000, 0xC000,
    ] {
        assert_eq!(
            DriveState::from_statusword(oe | extra),
            Some(DriveState::OperationEnabled)
        );
    }
    // Undefined patterns: none (e.g. 0x0001 with bit 6 clear and bit 5 clear).
    assert_eq!(DriveState::from_statusword(0x0001), None);
    assert_eq!(DriveState::from_statusword(0x0041), None);
}

#[test]
fn controlwords_are_the_profiles_values() {
    assert_eq!(Command::Shutdown.controlword(), 0x0006);
    assert_eq!(Command::SwitchOn.controlword(), 0x0007);
    assert_eq!(Command::EnableOperation.controlword(), 0x000F);
    assert_eq!(Command::DisableVoltage.controlword(), 0x0000);
    assert_eq!(Command::QuickStop.controlword(), 0x0002);
    // The table's don't-care bits: disable voltage is `0xxx xx0x`, quick stop `0xxx x01x`.
    for cw in 0..0x80u16 {
        let c = Command::from_controlword(cw);
        let expected = if cw & 0b0010 == 0 {
            Command::DisableVoltage
        } else if cw & 0b0100 == 0 {
            Command::QuickStop
        } else if cw & 0b0001 == 0 {
            Command::Shutdown
        } else if cw & 0b1000 == 0 {
            Command::SwitchOn
        } else {
            Command::EnableOperation
        };
        assert_eq!(c, expected, "{cw:#06x}");
    }
}

/// The state diagram as the profile lists it: (number, from, controlword, to), quick stop
/// option codes 0-3 except 16 (5-8).
const DIAGRAM: [(u8, DriveState, u16, DriveState); 13] = {
    use DriveState as S;
    [
        (2, S::SwitchOnDisabled, 0x06, S::ReadyToSwitchOn),
        (3, S::ReadyToSwitchOn, 0x07, S::SwitchedOn),
        (4, S::SwitchedOn, 0x0F, S::OperationEnabled),
        (5, S::OperationEnabled, 0x07, S::SwitchedOn),
        (6, S::SwitchedOn, 0x06, S::ReadyToSwitchOn),
        (7, S::ReadyToSwitchOn, 0x00, S::SwitchOnDisabled),
        (8, S::OperationEnabled, 0x06, S::ReadyToSwitchOn),
        (9, S::OperationEnabled, 0x00, S::SwitchOnDisabled),
        (10, S::SwitchedOn, 0x02, S::SwitchOnDisabled),
        (11, S::OperationEnabled, 0x02, S::QuickStopActive),
        (12, S::QuickStopActive, 0x00, S::SwitchOnDisabled),
        (15, S::Fault, 0x80, S::SwitchOnDisabled),
        (16, S::QuickStopActive, 0x0F, S::OperationEnabled),
    ]
};

#[test]
fn commanded_transitions_follow_the_state_diagram() {
    for &(n, from, cw, to) in &DIAGRAM {
        let reset = fault_reset_edge(0, cw);
        let t = commanded(from, Command::from_controlword(cw), reset, n == 16);
        assert_eq!(t, Some(Transition { number: n, to }), "transition {n}");
    }
    // 7 and 10 also by quick stop; 12 also automatic at rest (quick_stop_done).
    use DriveState as S;
    assert_eq!(
        commanded(S::ReadyToSwitchOn, Command::QuickStop, false, false).map(|t| t.number),
        Some(7)
    );
    assert_eq!(
        commanded(S::SwitchedOn, Command::DisableVoltage, false, false).map(|t| t.number),
        Some(10)
    );
    // Nothing else moves: every other (state, command) pair is no transition.
    let commands = [
        Command::Shutdown,
        Command::SwitchOn,
        Command::EnableOperation,
        Command::DisableVoltage,
        Command::QuickStop,
    ];
    let mut transitions = 0;
    for &(_, _, s) in DriveState::TABLE.iter() {
        for c in commands {
            if let Some(t) = commanded(s, c, false, false) {
                transitions += 1;
                assert!(DIAGRAM
                    .iter()
                    .any(|&(n, from, _, to)| n == t.number && from == s && to == t.to));
            }
        }
        // Without the edge, Fault stays.
        assert_eq!(
            commanded(S::Fault, Command::DisableVoltage, false, true),
            None
        );
    }
    // 2, 3 (twice: switch on, and switch on + enable), 4, 5, 6, 7 (x2), 8, 9, 10 (x2), 11, 12.
    assert_eq!(transitions, 14);
    // Quick stop active with option codes 0-3 does not return on enable operation.
    assert_eq!(
        commanded(S::QuickStopActive, Command::EnableOperation, false, false),
        None
    );
}

#[test]
fn fault_reset_is_a_rising_edge_of_bit_7_only() {
    assert!(fault_reset_edge(0x0000, 0x0080));
    assert!(fault_reset_edge(0x0006, 0x0086));
    assert!(!fault_reset_edge(0x0080, 0x0080));
    assert!(!fault_reset_edge(0x0080, 0x0000));
    assert!(!fault_reset_edge(0x000F, 0x000F));
}

// ---------------------------------------------------------------- process images

#[test]
fn process_images_have_their_fixed_little_endian_layout_and_round_trip() {
    let rx = RxPdo {
        controlword: 0x000F,
        target_position: 0x1234_5678,
        velocity_offset: -2,
        modes_of_operation: MODE_CSP,
    };
    let bytes = rx.encode();
    assert_eq!(bytes.len(), RX_BYTES);
    assert_eq!(
        bytes,
        [0x0F, 0x00, 0x78, 0x56, 0x34, 0x12, 0xFE, 0xFF, 0xFF, 0xFF, 0x08]
    );
    assert_eq!(RxPdo::decode(&bytes), rx);
    let tx = TxPdo {
        statusword: 0x1637,
        modes_display: 8,
        position_actual: -1,
        velocity_actual: 0x0102_0304,
        current_actual: -1000,
        torque_actual: 0x0506,
        following_error: 0x7FFF_FFFF,
        error_code: 0x8611,
    };
    let b = tx.encode();
    assert_eq!(b.len(), TX_BYTES);
    assert_eq!(
        b,
        [
            0x37, 0x16, 0x08, 0xFF, 0xFF, 0xFF, 0xFF, 0x04, 0x03, 0x02, 0x01, 0x18, 0xFC, 0x06,
            0x05, 0xFF, 0xFF, 0xFF, 0x7F, 0x11, 0x86
        ]
    );
    assert_eq!(TxPdo::decode(&b), tx);
    // Round trips over many values (a simple LCG: every byte pattern decodes and re-encodes).
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    for _ in 0..2000 {
        let mut rb = [0u8; RX_BYTES];
        let mut tb = [0u8; TX_BYTES];
        for v in rb.iter_mut().chain(tb.iter_mut()) {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *v = (x >> 56) as u8;
        }
        assert_eq!(RxPdo::decode(&rb).encode(), rb);
        assert_eq!(TxPdo::decode(&tb).encode(), tb);
    }
}

// ---------------------------------------------------------------- units

fn reference_units(model: &Model) -> Units {
    Units::new(UnitsParams::from_model(model, 10.0)).unwrap()
}

#[test]
fn units_match_hand_computations_on_the_reference_platform_and_round_trip() {
    let model = common::reference();
    let u = reference_units(&model);
    // Lead 10 mm, 2^20 counts per revolution: 104 857 600 counts per metre.
    assert_eq!(u.counts_per_m(), 104_857_600.0);
    // One revolution is 10 mm above the offset (legs.min_length = 1.2 m at count 0).
    assert!((u.length_m(0, 1 << 20) - 1.21).abs() < 1e-15);
    // 1 mm: 104 857.6 counts, the nearest 104 858.
    assert_eq!(u.counts(2, 1.201), Some(104_858));
    // 0.1 m/s: 10 485 760 counts/s.
    assert_eq!(u.velocity_counts_s(0.1), Some(10_485_760));
    assert!((u.velocity_m_s(10_485_760) - 0.1).abs() < 1e-15);
    // 10 A rated: 123 per mille is 1.23 A; 5.5 A is 550 per mille; the i16 range saturates.
    assert!((u.current_a(123) - 1.23).abs() < 1e-12);
    assert_eq!(u.per_mille(5.5), 550);
    assert_eq!(u.per_mille(1e9), i16::MAX);
    assert_eq!(u.per_mille(f64::NAN), 0);
    // Torque actual on 9.5 N m rated (K_t 0.95 N m/A): 1000 per mille is 10 A.
    let mut p = UnitsParams::from_model(&model, 10.0);
    p.current = CurrentSource::Torque {
        rated_torque_nm: 9.5,
    };
    assert!((Units::new(p).unwrap().current_a(1000) - 10.0).abs() < 1e-12);
    // Out of the 32-bit range or not finite: no count.
    assert_eq!(u.counts(0, 100.0), None);
    assert_eq!(u.counts(0, f64::NAN), None);
    // Round trips: within half a count, and exact from counts.
    let q = 1.0 / u.counts_per_m();
    for k in 0..10_000 {
        let l = 1.2 + k as f64 * 1.0e-4 + 1.234e-9;
        let c = u.counts(k % 6, l).unwrap();
        assert!((u.length_m(k % 6, c) - l).abs() <= 0.5 * q + 1e-15);
        assert_eq!(u.counts(k % 6, u.length_m(k % 6, c)), Some(c));
    }
    // The plant's encoder (equation 27, floor to a count) reads back as counts exactly.
    let angle_q = std::f64::consts::TAU / (1u64 << 20) as f64;
    for n in [0i64, 1, 7, 104_857_599] {
        let l = stewart_core::actuator::motor_angle_to_leg_length(&model, n as f64 * angle_q);
        assert_eq!(u.counts(0, l), Some(n as i32));
    }
    // Refusals name the field.
    let mut bad = UnitsParams::from_model(&model, 0.0);
    let e = Units::new(bad).unwrap_err().to_string();
    assert!(e.contains("drives.rated_current"), "{e}");
    bad = UnitsParams::from_model(&model, 10.0);
    bad.offset_m[4] = f64::INFINITY;
    let e = Units::new(bad).unwrap_err().to_string();
    assert!(e.contains("drives.offset") && e.contains("leg 5"), "{e}");
}

// ---------------------------------------------------------------- one simulated drive

/// A bench: the reference plant at rest at home, six simulated drives, a clock.
fn drives_at_home(params: SimDriveParams) -> (SimDrives, Units) {
    let model = common::reference();
    let units = drive_units(&model);
    let plant = Plant::at_home(model.clone(), 1, 1e-4).unwrap();
    (
        SimDrives::new(plant, params, units, 1e-3, 1e-4).unwrap(),
        units,
    )
}

/// The drives' zero 5 cm below the shortest leg (a whole number of counts: 5 242 880).
fn drive_units(model: &Model) -> Units {
    let mut p = UnitsParams::from_model(model, 10.0);
    p.offset_m = [model.min_length_m - 0.05; 6];
    Units::new(p).unwrap()
}

/// One cycle of raw controlwords to all six: returns drive 1's state after it.
fn raw_cycle(d: &mut SimDrives, cw: u16, target: &mut [i32; 6]) -> DriveState {
    let tx = d.read();
    for i in 0..6 {
        if let Some(t) = tx[i] {
            if DriveState::from_statusword(t.statusword) != Some(DriveState::OperationEnabled) {
                target[i] = t.position_actual;
            }
        }
    }
    let rx = core::array::from_fn(|i| {
        Some(RxPdo {
            controlword: cw,
            target_position: target[i],
            velocity_offset: 0,
            modes_of_operation: MODE_CSP,
        })
    });
    d.write(&rx);
    d.advance(|_, _| Default::default()).unwrap();
    d.drive(1).state()
}

/// Sends `cw` until drive 1 reaches `to` (at most `limit` cycles); returns the cycles.
fn until(d: &mut SimDrives, cw: u16, to: DriveState, limit: u32, target: &mut [i32; 6]) -> u32 {
    for k in 1..=limit {
        if raw_cycle(d, cw, target) == to {
            return k;
        }
    }
    panic!("{to:?} not reached in {limit} cycles with {cw:#06x}");
}

#[test]
fn the_simulated_drive_runs_every_transition_of_the_diagram_and_they_take_cycles() {
    let p = SimDriveParams::default();
    let (mut d, _) = drives_at_home(p);
    let mut tg = [0; 6];
    use DriveState as S;
    assert_eq!(d.drive(1).state(), S::NotReadyToSwitchOn);
    // 1: boot, automatic.
    let n = until(&mut d, 0x00, S::SwitchOnDisabled, 50, &mut tg);
    assert!(n > p.boot_cycles);
    // Each transition of the diagram from the state before, and it takes cycles.
    let steps: [(u8, u16, S); 10] = [
        (2, 0x06, S::ReadyToSwitchOn),
        (3, 0x07, S::SwitchedOn),
        (4, 0x0F, S::OperationEnabled),
        (5, 0x07, S::SwitchedOn),
        (6, 0x06, S::ReadyToSwitchOn),
        (7, 0x00, S::SwitchOnDisabled),
        (2, 0x06, S::ReadyToSwitchOn),
        (3, 0x07, S::SwitchedOn),
        (10, 0x02, S::SwitchOnDisabled),
        (2, 0x06, S::ReadyToSwitchOn),
    ];
    for (number, cw, to) in steps {
        let n = until(&mut d, cw, to, 100, &mut tg);
        let expected = if number == 4 {
            p.enable_cycles
        } else {
            p.transition_cycles
        };
        assert_eq!(n, expected + 1, "transition {number}");
    }
    // 3+4 with one command (switch on + enable operation), then 8, then 9, then 11 and 12.
    until(&mut d, 0x0F, S::OperationEnabled, 100, &mut tg);
    until(&mut d, 0x06, S::ReadyToSwitchOn, 10, &mut tg); // 8
    until(&mut d, 0x0F, S::OperationEnabled, 100, &mut tg);
    until(&mut d, 0x00, S::SwitchOnDisabled, 10, &mut tg); // 9
    until(&mut d, 0x06, S::ReadyToSwitchOn, 10, &mut tg);
    until(&mut d, 0x0F, S::OperationEnabled, 100, &mut tg);
    until(&mut d, 0x02, S::QuickStopActive, 10, &mut tg); // 11
    until(&mut d, 0x02, S::SwitchOnDisabled, 100, &mut tg); // 12 at rest, option code 2
                                                            // 13, 14: a fault, from Switch on disabled; latched while bit 7 stays low or high.
    d.inject(1, InjectedFault::Fault { error_code: 0x2310 });
    until(&mut d, 0x00, S::FaultReactionActive, 3, &mut tg); // 13
    until(&mut d, 0x80, S::Fault, 10, &mut tg); // 14 (bit 7 already high: no edge later)
    d.clear(1);
    for _ in 0..20 {
        assert_eq!(
            raw_cycle(&mut d, 0x80, &mut tg),
            S::Fault,
            "held bit 7 resets nothing"
        );
    }
    assert_eq!(d.drive(1).error_code(), 0x2310);
    raw_cycle(&mut d, 0x00, &mut tg);
    until(&mut d, 0x80, S::SwitchOnDisabled, 10, &mut tg); // 15 on the edge
    assert_eq!(d.drive(1).error_code(), 0);
    // A reset while the cause is present is refused.
    d.inject(1, InjectedFault::Fault { error_code: 0x7500 });
    until(&mut d, 0x00, S::Fault, 20, &mut tg);
    raw_cycle(&mut d, 0x80, &mut tg);
    for _ in 0..10 {
        assert_eq!(raw_cycle(&mut d, 0x80, &mut tg), S::Fault);
    }
    d.clear(1);
    raw_cycle(&mut d, 0x00, &mut tg);
    until(&mut d, 0x80, S::SwitchOnDisabled, 10, &mut tg);
    // 16 with quick stop option codes 5-8.
    let (mut d, _) = drives_at_home(SimDriveParams {
        quick_stop_stays: true,
        ..p
    });
    until(&mut d, 0x00, S::SwitchOnDisabled, 50, &mut tg);
    until(&mut d, 0x06, S::ReadyToSwitchOn, 10, &mut tg);
    until(&mut d, 0x0F, S::OperationEnabled, 100, &mut tg);
    until(&mut d, 0x02, S::QuickStopActive, 10, &mut tg);
    for _ in 0..50 {
        assert_eq!(raw_cycle(&mut d, 0x02, &mut tg), S::QuickStopActive);
    }
    until(&mut d, 0x0F, S::OperationEnabled, 100, &mut tg); // 16
    until(&mut d, 0x02, S::QuickStopActive, 10, &mut tg);
    until(&mut d, 0x00, S::SwitchOnDisabled, 10, &mut tg); // 12 by disable voltage
}

// ---------------------------------------------------------------- the master

fn master(units: Units) -> Master {
    Master::new(MasterParams::default(), units).unwrap()
}

#[test]
fn the_master_walks_six_drives_to_operation_enabled_in_csp_without_a_jump() {
    let (mut d, units) = drives_at_home(SimDriveParams::default());
    let mut m = master(units);
    let start = d.plant().pose().position_base;
    let lengths0 = {
        let tx = d.read();
        units.lengths_m(&core::array::from_fn(|i| tx[i].unwrap().position_actual))
    };
    d.write(&[None; 6]);
    d.advance(|_, _| Default::default()).unwrap();
    let mut t = 0.0;
    let mut cycles = 0;
    let mut enable_cycle = None;
    while m.state() != MasterState::Enabled {
        let tx = d.read();
        let meas = m.receive(t, &tx);
        // Until all six are enabled, every target sent equals the measured position.
        if m.state() != MasterState::Enabled {
            for (i, p) in tx.iter().enumerate() {
                let p = p.unwrap();
                let s = DriveState::from_statusword(p.statusword).unwrap();
                if s != DriveState::OperationEnabled {
                    assert!(
                        (meas.leg_lengths_m[i] - units.length_m(i, p.position_actual)).abs()
                            < 1e-15
                    );
                }
            }
        }
        if cycles == 10 {
            m.enable().unwrap();
            enable_cycle = Some(cycles);
        }
        let rx = m.send(None);
        for (i, r) in rx.iter().enumerate() {
            assert_eq!(r.modes_of_operation, 8);
            let actual = tx[i].unwrap().position_actual;
            assert!(
                (r.target_position - actual).abs() <= 2,
                "a target away from the leg"
            );
        }
        d.write(&rx.map(Some));
        d.advance(|_, _| Default::default()).unwrap();
        t += 1e-3;
        cycles += 1;
        assert!(
            cycles < 200,
            "not enabled in 200 cycles: {:?}",
            m.drive_states()
        );
    }
    let walk = cycles - enable_cycle.unwrap();
    // Boot is over by cycle 10; then 2 + 2 + 20 cycles of transitions and a few of messages.
    assert!(walk <= 40, "walk {walk} cycles");
    assert!(m.fault().is_none());
    assert!(m
        .drive_states()
        .iter()
        .all(|s| *s == Some(DriveState::OperationEnabled)));
    // Held for half a second: the legs stay within a few counts of where they were.
    for _ in 0..500 {
        let tx = d.read();
        let meas = m.receive(t, &tx);
        let rx = m.send(None);
        d.write(&rx.map(Some));
        d.advance(|_, _| Default::default()).unwrap();
        t += 1e-3;
        assert!((meas.leg_lengths_m - lengths0).amax() < 2e-6);
    }
    assert_eq!(m.state(), MasterState::Enabled);
    assert!((d.plant().pose().position_base - start).amax() < 2e-6);
    // A drive left in Fault at start-up is reported, never reset, and enable is refused after.
    let (mut d, units) = drives_at_home(SimDriveParams::default());
    d.inject(4, InjectedFault::Fault { error_code: 0x3210 });
    let mut m = master(units);
    m.enable().unwrap();
    for k in 0..60 {
        let tx = d.read();
        m.receive(k as f64 * 1e-3, &tx);
        let rx = m.send(None);
        d.write(&rx.map(Some));
        d.advance(|_, _| Default::default()).unwrap();
    }
    assert_eq!(m.state(), MasterState::Fault);
    let f = m.fault().unwrap();
    assert_eq!(
        (f.leg, f.kind, f.error_code),
        (4, FaultKind::DriveFault, 0x3210)
    );
    assert!(m.enable().is_err());
    assert!(m
        .drive_states()
        .iter()
        .all(|s| *s != Some(DriveState::OperationEnabled)));
}

// ---------------------------------------------------------------- closed loop

/// The paper's reference (z = 1.6 + 0.2 sin(pi t / 4) m) started at its lowest point, where it
/// is at rest (phase -pi/2), with a 100 N push in x from 1 s to 2.5 s, 3 s in all.
const PAPER_AT_REST: &str = r#"{
  "duration": 3.0,
  "controller": {"period": 0.001},
  "plant": {"step": 0.0001, "seed": 7},
  "reference": {"z": {"kind": "sine", "offset": 1.6, "amplitude": 0.2, "frequency_hz": 0.125, "phase": -1.5707963267948966}},
  "impedance": {"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300], "stiffness": [500,500,500,500,500,500]},
  "wrench": [{"start": 1.0, "end": 2.5, "value": [100, 0, -50, 0, 0, 0]}],
  "mismatch": {"friction_scale": 1.05}
}"#;

/// The supervised controller, the master and six simulated drives on the scenario's plant,
/// built as `Simulation::new` builds its machine.
struct Bench {
    scenario: Scenario,
    home: [f64; 6],
    drives: SimDrives,
    master: Master,
    sup: SupervisedController,
    t: f64,
    period: f64,
    /// The supervisor's commands of each cycle it ran (time, legs).
    commands: Vec<(f64, PerLeg)>,
    log: bool,
}

impl Bench {
    fn new(json: &str, sim: SimDriveParams) -> Self {
        let nominal = common::reference();
        let scenario = Scenario::from_json(json).unwrap();
        scenario.validate().unwrap();
        let plant_model =
            Model::new(scenario.plant_params(&nominal.params, None).unwrap()).unwrap();
        let params = scenario.controller_params(&nominal.params);
        let sup = SupervisedController::new(
            Controller::new(nominal.clone(), params).unwrap(),
            scenario.supervisor_params(&nominal.params),
        )
        .unwrap();
        let h = nominal.params.home.position;
        let e = nominal.params.home.euler_zxz;
        let home = [h[0], h[1], h[2], e[0], e[1], e[2]];
        let (pose0, twist0, rate0) = scenario.reference_at(0.0, &home);
        let plant = Plant::new(
            plant_model,
            scenario.plant.drive,
            pose0,
            twist0,
            rate0,
            PerLeg::from(scenario.mismatch.current_offset),
            scenario.plant.seed,
            scenario.plant.step,
        )
        .unwrap();
        let units = drive_units(&nominal);
        let period = scenario.controller.period;
        let drives = SimDrives::new(plant, sim, units, period, scenario.plant.step).unwrap();
        let master = Master::new(
            MasterParams {
                period_s: period,
                ..Default::default()
            },
            units,
        )
        .unwrap();
        Self {
            scenario,
            home,
            drives,
            master,
            sup,
            t: -0.1,
            period,
            commands: Vec::new(),
            log: true,
        }
    }

    /// The drive layer and the controller of one cycle: the master's checks of the TxPDOs, the
    /// supervisor (from t = 0 on), the RxPDOs. What a machine runs every cycle.
    fn control(&mut self, t: f64, tx: &[Option<TxPdo>; 6]) -> [RxPdo; 6] {
        let meas = self.master.receive(t, tx);
        let mut cmds = None;
        if t > -0.5 * self.period {
            if meas.current_limited_legs != 0 {
                // Statusword bit 11, as stewart-rt and `stewart machine` pass it on.
                self.sup.report_current_limit(meas.current_limited_legs);
            }
            let (pose_ref, twist_ref, twist_rate_ref) = self.scenario.reference_at(t, &self.home);
            let inputs = ControllerInputs {
                time_s: t,
                leg_lengths_m: meas.leg_lengths_m,
                motor_currents_a: meas.currents_a,
                leg_rates_m_s: meas.leg_rates_m_s,
                pose_ref,
                twist_ref,
                twist_rate_ref,
            };
            let detail = self.master.fault().map(DriveFaultReport::detail);
            let out = self.sup.update_with_drive_fault(&inputs, detail);
            if out.commanding {
                cmds = Some((out.leg_position_cmd_m, out.leg_velocity_cmd_m_s));
                if self.log {
                    self.commands.push((t, out.leg_position_cmd_m));
                }
            }
            self.master.follow_supervisor(out.state);
        }
        self.master.send(cmds.as_ref().map(|(p, v)| (p, v)))
    }

    /// One cycle: TxPDOs, [`Bench::control`], RxPDOs, the plant over the cycle.
    fn cycle(&mut self) {
        let t = self.t;
        let tx = self.drives.read();
        let rx = self.control(t, &tx);
        self.drives.write(&rx.map(Some));
        let scenario = &self.scenario;
        self.drives
            .advance(|dt, plant| {
                scenario.profile_wrench(t + dt) + scenario.wall_wrench(plant.pose(), plant.twist())
            })
            .unwrap();
        self.t = ((t / self.period).round() + 1.0) * self.period;
    }

    /// Bring-up before t = 0: enable, and check it is done by then.
    fn bring_up(&mut self) {
        self.master.enable().unwrap();
        while self.t < -0.5 * self.period {
            self.cycle();
        }
        assert_eq!(self.master.state(), MasterState::Enabled);
    }

    fn run_until(&mut self, until: f64) {
        while self.t <= until + 1e-9 {
            self.cycle();
        }
    }
}

/// The plain simulation's log of `json` with the plant's noise seeded `seed`.
fn plain(json: &str, seed: u64) -> (Vec<f64>, usize) {
    let model = common::reference();
    let mut scenario = Scenario::from_json(json).unwrap();
    scenario.plant.seed = seed;
    let mut sim = Simulation::new(&model, scenario).unwrap();
    sim.advance_to(f64::INFINITY).unwrap();
    let n = sim.columns();
    (sim.into_log(), n)
}

fn col(name: &str) -> usize {
    log_columns().iter().position(|c| c == name).unwrap()
}

#[test]
fn the_supervised_controller_drives_six_simulated_cia402_drives_as_the_plain_simulation() {
    let mut b = Bench::new(PAPER_AT_REST, SimDriveParams::default());
    b.bring_up();
    b.run_until(2.5);
    let cia_dx = b.drives.plant().pose().position_base.x;
    b.run_until(3.0);
    assert!(b.master.fault().is_none(), "{:?}", b.master.fault());
    assert_eq!(b.sup.state(), SupervisorState::Running);
    assert!(
        b.sup.events().all(|e| e.cause == Cause::Reset),
        "{:?}",
        b.sup.events().collect::<Vec<_>>()
    );
    assert_eq!(b.commands.len(), 3001);
    // The plain simulation of the same scenario, and again with other noise: the drive layer
    // (its units, per-mille currents, its own noise sequence) may differ from the first no more
    // than another noise realisation does (the admittance turns 1 N of estimate noise into
    // 2 mm at 500 N/m).
    let (log, n) = plain(PAPER_AT_REST, 7);
    let (other, _) = plain(PAPER_AT_REST, 8);
    let (mut cia, mut noise) = (0.0f64, 0.0f64);
    for &(t, cmd) in &b.commands {
        let r = (t / 1e-3).round() as usize;
        for i in 0..6 {
            let c = col(&format!("leg_cmd_{}_m", i + 1));
            cia = cia.max((cmd[i] - log[r * n + c]).abs());
            noise = noise.max((other[r * n + c] - log[r * n + c]).abs());
        }
    }
    eprintln!("largest difference of the leg commands: drive layer {cia:.3e} m, other noise {noise:.3e} m");
    assert!(
        cia < noise,
        "commands differ by {cia} m, noise alone {noise} m"
    );
    // The push yields as in the plain simulation: x at the end of the push within 2 %.
    let r = 2500;
    let plain_dx = log[r * n + col("true_x_m")] - log[r * n + col("ref_x_m")];
    eprintln!("x at the end of the push: drive layer {cia_dx:.4} m, plain {plain_dx:.4} m");
    assert!(plain_dx > 0.1);
    assert!((cia_dx - plain_dx).abs() < 0.02 * plain_dx);
}

#[test]
fn regression_the_master_did_not_pass_on_a_drive_at_its_current_limit() {
    // The simulated drives at 1 A (the push needs more): statusword bit 11 reaches the
    // supervisor through the master, and it reacts as in the plain simulation, which tells it
    // directly: the event `CurrentLimit`, then `PersistentFault` after five samples in a row.
    // Before, the master dropped bit 11 and the bench ran on with saturated currents.
    let json = PAPER_AT_REST.replace(
        r#""plant": {"step": 0.0001, "seed": 7}"#,
        r#""plant": {"step": 0.0001, "seed": 7, "drive": {"current_limit": 1.0}}"#,
    );
    assert_ne!(json, PAPER_AT_REST);
    let mut b = Bench::new(&json, SimDriveParams::default());
    b.bring_up();
    b.run_until(1.5);
    let causes = |events: Vec<(f64, Cause, u32)>| {
        events
            .into_iter()
            .filter(|e| e.1 != Cause::Reset)
            .take(2)
            .collect::<Vec<_>>()
    };
    let cia = causes(
        b.sup
            .events()
            .map(|e| (e.time_s, e.cause, e.detail))
            .collect(),
    );
    let mut scenario = Scenario::from_json(&json).unwrap();
    scenario.duration = 1.5;
    let model = common::reference();
    let mut sim = Simulation::new(&model, scenario).unwrap();
    sim.advance_to(f64::INFINITY).unwrap();
    let plain = causes(
        sim.supervisor()
            .events()
            .map(|e| (e.time_s, e.cause, e.detail))
            .collect(),
    );
    eprintln!("over CiA 402: {cia:?}; plain: {plain:?}");
    assert_eq!(plain.len(), 2);
    assert_eq!(cia.len(), 2, "{cia:?}");
    for (c, p) in cia.iter().zip(&plain) {
        assert_eq!(c.1, p.1);
        assert!((c.0 - p.0).abs() < 0.02, "{c:?} against {p:?}");
    }
    assert_eq!(cia[0].1, Cause::CurrentLimit);
    assert!(cia[0].2 != 0 && cia[0].2 < 64, "the legs: {:#b}", cia[0].2);
    assert_eq!(cia[1].1, Cause::PersistentFault);
}

#[test]
fn the_master_reports_bit_11_only_for_a_drive_that_answered_in_operation_enabled() {
    let mut b = Bench::new(PAPER_AT_REST, SimDriveParams::default());
    b.bring_up();
    b.run_until(0.1);
    let mut tx = b.drives.read();
    assert_eq!(b.master.receive(b.t, &tx).current_limited_legs, 0);
    let oe = tx[0].unwrap().statusword;
    for (i, p) in tx.iter_mut().enumerate() {
        let p = p.as_mut().unwrap();
        match i {
            // Leg 1 and leg 3 at an internal limit; leg 5 also, but its TxPDO is missing.
            0 | 2 => p.statusword |= 0x0800,
            _ => {}
        }
    }
    tx[4] = None;
    assert_eq!(
        b.master.receive(b.t + b.period, &tx).current_limited_legs,
        0b101
    );
    // A drive not in Operation enabled: its bit 11 means nothing here.
    let mut off = tx;
    off[1] = Some(TxPdo {
        statusword: (oe & !0x006f) | 0x0040 | 0x0800,
        ..tx[0].unwrap()
    });
    assert_eq!(
        DriveState::from_statusword(off[1].unwrap().statusword),
        Some(DriveState::SwitchOnDisabled)
    );
    assert_eq!(
        b.master
            .receive(b.t + 2.0 * b.period, &off)
            .current_limited_legs
            & 0b10,
        0
    );
}

/// Runs the bench enabled to 0.5 s, injects `fault` into drive 3, runs 0.5 s more; returns the
/// bench after checking the fault reached the supervisor with `kind` and `code`, and that
/// nothing re-enabled.
fn injected(fault: InjectedFault, kind: FaultKind, code: u16, sim: SimDriveParams) -> Bench {
    let mut b = Bench::new(PAPER_AT_REST, sim);
    b.bring_up();
    b.run_until(0.5);
    assert_eq!(b.sup.state(), SupervisorState::Running);
    b.drives.inject(3, fault);
    let injected_at = b.t;
    b.run_until(1.0);
    let f = *b.master.fault().expect("a fault latched");
    assert_eq!((f.leg, f.kind, f.error_code), (3, kind, code), "{f:?}");
    assert!(
        f.time_s - injected_at < 0.05,
        "found after {} s",
        f.time_s - injected_at
    );
    assert_eq!(b.master.state(), MasterState::Fault);
    assert_eq!(b.sup.state(), SupervisorState::Fault);
    let e = b
        .sup
        .events()
        .find(|e| e.cause == Cause::DriveFault)
        .expect("a drive fault event");
    assert_eq!(e.state, SupervisorState::Fault);
    assert_eq!(
        DriveFaultReport::from_detail(e.detail),
        Some((3, kind, code))
    );
    assert!(
        e.time_s - f.time_s < 1.5e-3,
        "the supervisor heard of it late"
    );
    // The others were quick-stopped and are off; nobody is enabled; the platform has stopped.
    for leg in 1..=6 {
        let s = b.drives.drive(leg).state();
        assert!(!s.powered(), "drive {leg} still powered: {s:?}");
    }
    assert!(b.drives.plant().twist().amax() < 1e-3, "still moving");
    b
}

#[test]
fn an_injected_drive_fault_reaches_the_supervisor_with_its_code_and_nothing_re_enables() {
    let mut b = injected(
        InjectedFault::Fault { error_code: 0x2310 },
        FaultKind::DriveFault,
        0x2310,
        SimDriveParams::default(),
    );
    // Cleared at the drive, it stays latched: no reset without the operator.
    b.drives.clear(3);
    b.run_until(1.5);
    assert_eq!(b.drives.drive(3).state(), DriveState::Fault);
    assert_eq!(b.master.state(), MasterState::Fault);
    // The operator resets: the drives come out of Fault disabled, nothing enables.
    b.master.fault_reset().unwrap();
    b.run_until(1.6);
    assert_eq!(b.master.state(), MasterState::Disabled);
    assert!(b.master.fault().is_none());
    assert_eq!(b.drives.drive(3).state(), DriveState::SwitchOnDisabled);
    assert_eq!(b.sup.state(), SupervisorState::Fault);
    b.run_until(2.0);
    assert!(b
        .master
        .drive_states()
        .iter()
        .all(|s| *s == Some(DriveState::SwitchOnDisabled)));
    // And an explicit enable brings them back, at the measured positions.
    b.master.enable().unwrap();
    b.run_until(2.1);
    assert_eq!(b.master.state(), MasterState::Enabled);
}

#[test]
fn a_following_error_beyond_its_limit_reaches_the_supervisor_as_a_drive_fault() {
    // 10 mm more following error than there is, against the master's 5 mm limit.
    injected(
        InjectedFault::FollowingError { counts: 1_048_576 },
        FaultKind::FollowingError,
        ERROR_FOLLOWING,
        SimDriveParams::default(),
    );
    // The drive's own window (0x6065, 1 mm for 10 cycles) faults it first, with 0x8611.
    let b = injected(
        InjectedFault::FollowingError { counts: 1_048_576 },
        FaultKind::FollowingError,
        ERROR_FOLLOWING,
        SimDriveParams {
            following_error_window_counts: 104_858,
            ..Default::default()
        },
    );
    let _ = b;
}

#[test]
fn a_drive_that_stops_answering_reaches_the_supervisor_as_a_drive_fault() {
    let b = injected(
        InjectedFault::Silent,
        FaultKind::NoResponse,
        ERROR_NO_RESPONSE,
        SimDriveParams::default(),
    );
    // Found on the third cycle in a row without its TxPDO.
    let f = b.master.fault().unwrap();
    assert!(f.time_s > 0.5);
}

#[test]
fn a_drive_faulted_by_its_own_watchdog_is_reset_once_it_hears_the_master_again() {
    let mut b = injected(
        InjectedFault::Silent,
        FaultKind::NoResponse,
        ERROR_NO_RESPONSE,
        SimDriveParams::default(),
    );
    // Its frames back, the drive reports the fault its watchdog latched (0x8130).
    b.drives.clear(3);
    b.run_until(1.1);
    assert_eq!(b.drives.drive(3).state(), DriveState::Fault);
    assert_eq!(b.drives.drive(3).error_code(), ERROR_NO_RESPONSE);
    assert_eq!(b.master.state(), MasterState::Fault);
    // The operator's reset clears it (the cause is gone), and nothing enables.
    b.master.fault_reset().unwrap();
    b.run_until(1.2);
    assert_eq!(b.master.state(), MasterState::Disabled);
    assert_eq!(b.drives.drive(3).state(), DriveState::SwitchOnDisabled);
    assert_eq!(b.drives.drive(3).error_code(), 0);
    b.run_until(1.4);
    assert_eq!(b.master.state(), MasterState::Disabled);
}

#[test]
fn a_pause_while_disabled_is_not_a_missed_cycle_but_one_while_enabling_is() {
    let mut b = Bench::new(PAPER_AT_REST, SimDriveParams::default());
    // Cycles while disabled, then a pause of 50 periods (the operator between two steps).
    for _ in 0..10 {
        b.cycle();
    }
    b.t += 50.0 * b.period;
    b.master.enable().unwrap();
    b.bring_up();
    assert!(b.master.fault().is_none(), "{:?}", b.master.fault());
    // Enabled, the same pause is a missed cycle.
    b.t += 50.0 * b.period;
    b.cycle();
    let f = b.master.fault().expect("a missed cycle");
    assert_eq!(f.kind, FaultKind::MissedCycle);
}

#[test]
fn a_reset_is_refused_while_an_injected_fault_is_present() {
    let mut b = injected(
        InjectedFault::Fault { error_code: 0x2310 },
        FaultKind::DriveFault,
        0x2310,
        SimDriveParams::default(),
    );
    b.master.fault_reset().unwrap();
    b.run_until(1.3);
    assert_eq!(b.drives.drive(3).state(), DriveState::Fault);
    assert_eq!(b.master.state(), MasterState::Fault);
}

#[test]
fn a_controlled_stop_ends_with_the_drives_quick_stop() {
    let mut b = Bench::new(PAPER_AT_REST, SimDriveParams::default());
    b.bring_up();
    b.run_until(0.7);
    b.sup.request_stop(b.t);
    b.run_until(1.5);
    assert_eq!(b.sup.state(), SupervisorState::Stopped);
    assert_eq!(b.master.state(), MasterState::Disabled);
    assert!(b.master.fault().is_none());
    assert!(b
        .master
        .drive_states()
        .iter()
        .all(|s| *s == Some(DriveState::SwitchOnDisabled)));
}

#[test]
fn the_master_and_the_supervisor_allocate_nothing_per_cycle() {
    let mut b = Bench::new(PAPER_AT_REST, SimDriveParams::default());
    b.log = false;
    b.bring_up();
    b.run_until(0.2);
    let mut count = 0;
    for _ in 0..1000 {
        // The simulated drives may allocate (std); the master and supervisor may not.
        let t = b.t;
        let tx = b.drives.read();
        COUNTING.with(|c| c.set(true));
        let before = allocations();
        let rx = b.control(t, &tx);
        let bytes: [[u8; RX_BYTES]; 6] = core::array::from_fn(|i| rx[i].encode());
        let back: [TxPdo; 6] = core::array::from_fn(|i| TxPdo::decode(&tx[i].unwrap().encode()));
        count += allocations() - before;
        COUNTING.with(|c| c.set(false));
        assert_eq!(back[0], tx[0].unwrap());
        assert_eq!(RxPdo::decode(&bytes[0]), rx[0]);
        b.drives.write(&rx.map(Some));
        b.drives.advance(|_, _| Default::default()).unwrap();
        b.t += b.period;
    }
    assert_eq!(b.master.state(), MasterState::Enabled);
    assert_eq!(count, 0, "allocations per 1000 cycles");
}

// ---------------------------------------------------------------- the ninth hostile review

/// Six scripted drives for the master's own rules (the ninth hostile review's drives, which
/// the simulated ones do not behave like): each takes a commanded transition at once; in
/// Operation enabled it reports bit 12 (follows) when `follows`, and then takes the target.
struct Scripted {
    state: [DriveState; 6],
    follows: [bool; 6],
    mode: [i8; 6],
    /// 0x606C, counts/s.
    velocity: [i32; 6],
    position: [i32; 6],
    quick_stop_stays: bool,
}

impl Scripted {
    fn new(position: i32) -> Self {
        Self {
            state: [DriveState::SwitchOnDisabled; 6],
            follows: [true; 6],
            mode: [MODE_CSP; 6],
            velocity: [0; 6],
            position: [position; 6],
            quick_stop_stays: true,
        }
    }

    fn tx(&self) -> [Option<TxPdo>; 6] {
        core::array::from_fn(|i| {
            let oe = self.state[i] == DriveState::OperationEnabled;
            let follows = if oe && self.follows[i] { 0x1000 } else { 0 };
            Some(TxPdo {
                statusword: self.state[i].statusword_bits() | follows,
                modes_display: self.mode[i],
                position_actual: self.position[i],
                velocity_actual: self.velocity[i],
                ..TxPdo::default()
            })
        })
    }

    fn apply(&mut self, rx: &[RxPdo; 6]) {
        for (i, r) in rx.iter().enumerate() {
            let command = Command::from_controlword(r.controlword);
            if let Some(t) = commanded(self.state[i], command, false, self.quick_stop_stays) {
                self.state[i] = t.to;
            }
            if self.state[i] == DriveState::OperationEnabled && self.follows[i] {
                self.position[i] = r.target_position;
            }
        }
    }

    /// One cycle at `t`: the master receives, then sends `commands`; the drives take them.
    fn cycle(&mut self, m: &mut Master, t: f64, commands: Option<(&PerLeg, &PerLeg)>) {
        m.receive(t, &self.tx());
        let rx = m.send(commands);
        self.apply(&rx);
    }
}

fn scripted_master() -> (Master, Units, i32) {
    let model = common::reference();
    let units = drive_units(&model);
    let home = units.counts(0, 1.7).unwrap();
    let params = MasterParams {
        period_s: 0.01,
        ..MasterParams::default()
    };
    (Master::new(params, units).unwrap(), units, home)
}

#[test]
fn regression_a_drive_staying_in_quick_stop_with_a_jittering_velocity_was_left_powered() {
    // Before: disable voltage only at 0x606C == 0 exactly; an encoder's +-2 counts/s at rest
    // left six drives in Quick stop active (powered) for good, the command reporting them
    // disabled. Now at rest within `standstill_velocity`, or after `quick_stop_timeout`.
    for (jitter, cycles_at_most) in [(2, 3), (-2_000_000, 205)] {
        let (mut m, _, home) = scripted_master();
        let mut d = Scripted::new(home);
        m.enable().unwrap();
        for k in 0..20 {
            d.cycle(&mut m, 0.01 * k as f64, None);
        }
        assert_eq!(m.state(), MasterState::Enabled);
        m.quick_stop();
        let mut off = None;
        for k in 20..400 {
            d.velocity = [if k % 2 == 0 { jitter } else { -jitter }; 6];
            d.cycle(&mut m, 0.01 * k as f64, None);
            if d.state.iter().all(|s| *s == DriveState::SwitchOnDisabled) {
                off = Some(k - 20);
                break;
            }
        }
        let off = off.expect("left powered");
        assert!(
            off <= cycles_at_most,
            "jitter {jitter}: off after {off} cycles"
        );
        // One cycle more: the master has seen it.
        d.cycle(&mut m, 0.01 * (off + 21) as f64, None);
        assert_eq!(m.state(), MasterState::Disabled);
    }
}

#[test]
fn regression_a_drive_in_operation_enabled_that_did_not_follow_yet_got_a_step() {
    // Before: Operation enabled counted as following, bit 12 unread: a drive ignoring its
    // target for 30 cycles (a brake releasing) while the platform sagged got the whole 35 mm
    // back in one cycle. Now enabling waits for bit 12 with the target at the measured
    // position, and a drive that stops following while enabled is a fault.
    let (mut m, units, home) = scripted_master();
    let mut d = Scripted::new(home);
    d.follows = [false; 6];
    m.enable().unwrap();
    let sag = units.counts(0, 1.7 - 1e-3).unwrap() - home; // -1 mm a cycle, not following
    for k in 0..30 {
        d.cycle(&mut m, 0.01 * k as f64, None);
        if d.state[0] == DriveState::OperationEnabled {
            d.position = [d.position[0] + sag; 6];
        }
        assert_ne!(m.state(), MasterState::Enabled, "cycle {k}");
    }
    d.follows = [true; 6];
    let before = d.position[0];
    for k in 30..40 {
        d.cycle(&mut m, 0.01 * k as f64, None);
    }
    assert_eq!(m.state(), MasterState::Enabled);
    let step = units.distance_m(d.position[0] - before).abs();
    assert!(step < 2e-3, "stepped {step} m on following");
    // Enabled, a drive that stops following: a fault naming it, the drives quick-stopped.
    d.follows[3] = false;
    d.cycle(&mut m, 0.40, None);
    let f = m.fault().copied().unwrap();
    assert_eq!((f.leg, f.kind), (4, FaultKind::NotFollowing));
}

/// A master enabling drives whose 0x6061 reads 0 until Operation enabled, then `shown`.
fn enabled_showing(shown: [i8; 6]) -> Master {
    let (mut m, _, home) = scripted_master();
    let mut d = Scripted::new(home);
    d.mode = [0; 6];
    m.enable().unwrap();
    for k in 0..20 {
        d.cycle(&mut m, 0.01 * k as f64, None);
        if d.state[0] == DriveState::OperationEnabled {
            d.mode = shown;
        }
    }
    m
}

#[test]
fn a_drive_showing_its_mode_only_once_enabled_is_enabled_and_a_wrong_one_refused() {
    // A drive may apply 0x6060 on the enable transition, 0x6061 reading 0 before: before, the
    // master waited for 8 in Switched on until the enable timeout.
    assert_eq!(enabled_showing([MODE_CSP; 6]).state(), MasterState::Enabled);
    // One that shows another mode once in Operation enabled (9: cyclic synchronous
    // velocity): refused at once.
    let mut shown = [MODE_CSP; 6];
    shown[2] = 9;
    let f = enabled_showing(shown).fault().copied().unwrap();
    assert_eq!((f.leg, f.kind), (3, FaultKind::WrongMode));
}

#[test]
fn a_stroke_beyond_32_bit_counts_is_told_and_a_period_above_a_second_refused() {
    let model = common::reference();
    let units = drive_units(&model);
    let m = Master::new(MasterParams::default(), units).unwrap();
    assert_eq!(
        m.stroke_in_range(model.min_length_m, model.max_length_m),
        [true; 6]
    );
    // Offsets that put 0x6064 near 2^31 at home: the stroke's top wraps.
    let far = Units::new(UnitsParams {
        offset_m: [1.7 - (i32::MAX as f64 - 1000.0) / units.counts_per_m(); 6],
        ..*units.params()
    })
    .unwrap();
    let m = Master::new(MasterParams::default(), far).unwrap();
    assert_eq!(
        m.stroke_in_range(model.min_length_m, model.max_length_m),
        [false; 6]
    );
    let slow = MasterParams {
        period_s: 1e300,
        ..MasterParams::default()
    };
    assert!(format!("{}", Master::new(slow, units).unwrap_err()).contains("drives.period"));
}
