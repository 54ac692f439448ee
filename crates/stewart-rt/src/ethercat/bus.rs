//! The EtherCAT bus on `ethercrab`: find the six drives, read and check them by SDO, map their
//! PDOs by SDO (`mapping.rs`), set up distributed clocks with SYNC0 at the controller's period
//! (`timing.rs`), go to OP, then cycle: one LRW of the process image with the DC time per
//! period (`tx_rx_dc`), the images through `image.rs` to the cycle (`cycle.rs`: the core's
//! master and the supervised controller), until the run is finished; then SAFE-OP, PRE-OP,
//! INIT. This is the only file that touches the wire; it cannot run without EtherCAT hardware
//! (raw sockets: root or CAP_NET_RAW).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ethercrab::std::ethercat_now;
use ethercrab::subdevice_group::DcConfiguration;
use ethercrab::{
    DcSync, MainDevice, MainDeviceConfig, PduStorage, RegisterAddress, SubDeviceState, Timeouts,
};
use stewart_core::cia402::{od, DriveFaultReport, RxPdo, TxPdo};
use stewart_core::controller::supervisor::{Event, SupervisorState};
use stewart_core::timing::LatencySeries;

use super::cycle::DriveCycle;
use super::device::{self, DriveInfo};
use super::error::{EthercatError, Result};
use super::image::{check_sizes, decode_input, encode_output, valid_inputs};
use super::mapping::{configuration_writes, SdoValue};
use super::timing::{dc_timing, system_time_difference_ns, DcTiming};
use crate::clock;

/// SubDevices the group holds: the six drives (a power of two above them).
const MAX_SUBDEVICES: usize = 8;
/// Process image bytes of the group: six drives' outputs and inputs, with room.
const PDI_LEN: usize = 256;
const MAX_FRAMES: usize = 16;
const MAX_PDU_DATA: usize = PduStorage::element_size(1100);
static PDU_STORAGE: PduStorage<MAX_FRAMES, MAX_PDU_DATA> = PduStorage::new();

/// Largest deviation of a drive's clock from the reference clock before SYNC0 starts, ns.
const DC_ALIGNED_NS: u32 = 1_000;
/// Time allowed for the clocks to align and for every drive to reach OP.
const SETTLE_TIMEOUT: Duration = Duration::from_secs(10);
/// Time after the scenario's duration after which the loop gives up waiting for the stop.
const STOP_GRACE_S: f64 = 30.0;

/// What the bus needs from the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct BusSettings {
    /// The network interface (`eth0`).
    pub interface: String,
    /// The controller's period: the cycle and SYNC0, s.
    pub period_s: f64,
    /// The motors' rated current, A, instead of 0x6075 read from the drives.
    pub rated_current_a: Option<f64>,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Each drive's identity: vendor id, product code, revision, serial (SII/EEPROM).
    pub identities: Vec<(u32, u32, u32, u32)>,
    /// The rated current used, A.
    pub rated_current_a: f64,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles whose exchange failed (a frame lost or timed out).
    pub lost_frames: u64,
    /// Cycles whose working counter or states left some drive's inputs out.
    pub short_cycles: u64,
    /// Cycles that started more than 1.5 periods after the one before (reported to the
    /// supervisor as overruns).
    pub overruns: u64,
    /// Time between the starts of consecutive cycles, ns.
    pub cycle_period: LatencySeries,
    /// The drive layer's latched fault, if any.
    pub fault: Option<DriveFaultReport>,
    /// The supervisor's state at the end and its events.
    pub supervisor: SupervisorState,
    /// The supervisor's events, oldest first.
    pub events: Vec<Event>,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigint(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Ctrl-C sets [`STOP`] (the operator's stop) instead of killing the process mid-cycle.
fn catch_sigint() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(
            libc::SIGINT,
            on_sigint as extern "C" fn(libc::c_int) as *const () as libc::sighandler_t,
        )
    };
}

fn bus_error(step: &'static str) -> impl Fn(ethercrab::error::Error) -> EthercatError {
    move |e| EthercatError::Bus {
        step,
        cause: e.to_string(),
    }
}

fn sdo_error(
    leg: usize,
    index: u16,
    subindex: u8,
) -> impl Fn(ethercrab::error::Error) -> EthercatError {
    move |e| EthercatError::Sdo {
        leg,
        index,
        subindex,
        cause: e.to_string(),
    }
}

/// Brings the bus up, runs `build(rated_current_a)`'s cycle to its end, brings the bus down.
pub fn run(
    settings: &BusSettings,
    build: impl FnOnce(f64) -> Result<DriveCycle>,
) -> Result<RunSummary> {
    let timing = dc_timing(settings.period_s)?;
    let (tx, rx, pdu_loop) = PDU_STORAGE.try_split().map_err(|()| EthercatError::Bus {
        step: "PDU storage",
        cause: "already in use".into(),
    })?;
    let task = ethercrab::std::tx_rx_task(&settings.interface, tx, rx).map_err(|e| {
        EthercatError::Bus {
            step: "open the interface",
            cause: format!(
                "{}: {e} (raw sockets need root or CAP_NET_RAW)",
                settings.interface
            ),
        }
    })?;
    std::thread::Builder::new()
        .name("ethercat-tx-rx".into())
        .spawn(move || futures_lite::future::block_on(task))
        .map_err(|e| EthercatError::Bus {
            step: "start the TX/RX thread",
            cause: e.to_string(),
        })?;
    let maindevice = MainDevice::new(
        pdu_loop,
        Timeouts {
            wait_loop_delay: Duration::from_millis(2),
            state_transition: Duration::from_secs(10),
            mailbox_response: Duration::from_millis(1000),
            ..Timeouts::default()
        },
        MainDeviceConfig {
            dc_static_sync_iterations: 10_000,
            ..MainDeviceConfig::default()
        },
    );
    futures_lite::future::block_on(bring_up_and_cycle(&maindevice, settings, timing, build))
}

async fn bring_up_and_cycle(
    maindevice: &MainDevice<'_>,
    settings: &BusSettings,
    timing: DcTiming,
    build: impl FnOnce(f64) -> Result<DriveCycle>,
) -> Result<RunSummary> {
    let mut group = maindevice
        .init_single_group::<MAX_SUBDEVICES, PDI_LEN>(ethercat_now)
        .await
        .map_err(bus_error("find the SubDevices (INIT -> PRE-OP)"))?;
    if group.len() != 6 {
        return Err(EthercatError::SubDeviceCount { found: group.len() });
    }

    // PRE-OP: read and check, then map, each drive by SDO.
    let mut infos = [DriveInfo {
        device_type: 0,
        supported_modes: 0,
        rated_current_ma: 0,
    }; 6];
    let mut identities = Vec::with_capacity(6);
    for (i, sd) in group.iter(maindevice).enumerate() {
        let leg = i + 1;
        let id = sd.identity();
        identities.push((id.vendor_id, id.product_id, id.revision, id.serial));
        infos[i] = DriveInfo {
            device_type: sd
                .sdo_read::<u32>(device::DEVICE_TYPE, 0)
                .await
                .map_err(sdo_error(leg, device::DEVICE_TYPE, 0))?,
            supported_modes: sd
                .sdo_read::<u32>(od::SUPPORTED_DRIVE_MODES.index, 0)
                .await
                .map_err(sdo_error(leg, od::SUPPORTED_DRIVE_MODES.index, 0))?,
            rated_current_ma: sd
                .sdo_read::<u32>(od::MOTOR_RATED_CURRENT.index, 0)
                .await
                .map_err(sdo_error(leg, od::MOTOR_RATED_CURRENT.index, 0))?,
        };
        device::check_drive(leg, &infos[i])?;
    }
    let rated_current_a = device::rated_current_a(&infos, settings.rated_current_a)?;
    for (i, mut sd) in group.iter_mut(maindevice).enumerate() {
        for w in configuration_writes() {
            let done = match w.value {
                SdoValue::U8(v) => sd.sdo_write(w.index, w.subindex, v).await,
                SdoValue::U16(v) => sd.sdo_write(w.index, w.subindex, v).await,
                SdoValue::U32(v) => sd.sdo_write(w.index, w.subindex, v).await,
                SdoValue::I8(v) => sd.sdo_write(w.index, w.subindex, v).await,
            };
            done.map_err(sdo_error(i + 1, w.index, w.subindex))?;
        }
        sd.set_dc_sync(DcSync::Sync0);
    }
    let mut cycle = build(rated_current_a)?;

    // PRE-OP with the process image: the sizes the mapping gives, then the clocks aligned.
    let group = group
        .into_pre_op_pdi(maindevice)
        .await
        .map_err(bus_error("map the process image (PRE-OP)"))?;
    for (i, sd) in group.iter(maindevice).enumerate() {
        let io = sd.io_raw();
        check_sizes(i + 1, io.outputs().len(), io.inputs().len())?;
    }
    let start = clock::now_ns();
    loop {
        group
            .tx_rx_sync_system_time(maindevice)
            .await
            .map_err(bus_error("align the clocks"))?;
        let mut worst = 0u32;
        for sd in group.iter(maindevice) {
            let raw = sd
                .register_read::<u32>(RegisterAddress::DcSystemTimeDifference)
                .await
                .map_err(bus_error("read a clock's deviation (0x092C)"))?;
            worst = worst.max(system_time_difference_ns(raw).unsigned_abs());
        }
        if worst < DC_ALIGNED_NS {
            break;
        }
        if Duration::from_nanos(clock::now_ns() - start) > SETTLE_TIMEOUT {
            return Err(EthercatError::Bus {
                step: "align the clocks",
                cause: format!("a drive's clock still {worst} ns off after 10 s"),
            });
        }
        clock::sleep_until(clock::now_ns() + timing.sync0_period.as_nanos() as u64);
    }
    let group = group
        .configure_dc_sync(
            maindevice,
            DcConfiguration {
                start_delay: timing.start_delay,
                sync0_period: timing.sync0_period,
                sync0_shift: timing.sync0_shift,
            },
        )
        .await
        .map_err(bus_error("start SYNC0"))?;
    let group = group
        .into_safe_op(maindevice)
        .await
        .map_err(bus_error("PRE-OP -> SAFE-OP"))?;
    // OP is only reached while the cycle runs (the drives' sync manager watchdogs): request it
    // and cycle with disabled drives (controlword 0) until all are there.
    let group = group
        .request_into_op(maindevice)
        .await
        .map_err(bus_error("SAFE-OP -> OP"))?;
    let idle = RxPdo {
        modes_of_operation: od::MODE_CSP,
        ..RxPdo::default()
    };
    let start = clock::now_ns();
    loop {
        let t = clock::now_ns();
        let response = group
            .tx_rx_dc(maindevice)
            .await
            .map_err(bus_error("SAFE-OP -> OP"))?;
        if response.all_op() {
            break;
        }
        for sd in group.iter(maindevice) {
            encode_output(&idle, sd.io_raw_mut().outputs());
        }
        if Duration::from_nanos(t - start) > SETTLE_TIMEOUT {
            return Err(EthercatError::Bus {
                step: "SAFE-OP -> OP",
                cause: format!(
                    "not every drive in OP after 10 s: {:?}",
                    response.subdevice_states
                ),
            });
        }
        clock::sleep_until(t + response.extra.next_cycle_wait.as_nanos() as u64);
    }

    // The cycle. From here Ctrl-C is the operator's stop (before, it ends the process: nothing
    // is enabled yet).
    catch_sigint();
    let period_ns = timing.sync0_period.as_nanos() as u64;
    // Set once the run starts: its duration and the grace for the stop after it.
    let mut give_up_s: Option<f64> = None;
    let origin = clock::now_ns();
    let mut summary_counts = (0u64, 0u64, 0u64, 0u64); // cycles, lost, short, overruns
                                                       // Room for the run's cycles, up to about an hour at 1 kHz (beyond, the series grows).
    let expected = ((cycle.duration_s() + 10.0) / settings.period_s).min(4e6);
    let mut periods = LatencySeries::with_capacity("cycle period", expected as usize);
    let mut last_start: Option<u64> = None;
    let mut stop_sent = false;
    loop {
        let t_ns = clock::now_ns();
        let late = last_start.is_some_and(|s| 2 * (t_ns - s) > 3 * period_ns);
        if let Some(s) = last_start {
            periods.record(u128::from(t_ns - s));
        }
        last_start = Some(t_ns);
        let time_s = (t_ns - origin) as f64 * 1e-9;
        let (wkc, in_op, wait) = match group.tx_rx_dc(maindevice).await {
            Ok(r) => {
                let in_op: [bool; 6] = core::array::from_fn(|i| {
                    r.subdevice_states.get(i) == Some(&SubDeviceState::Op)
                });
                (Some(r.working_counter), in_op, r.extra.next_cycle_wait)
            }
            Err(_) => {
                summary_counts.1 += 1;
                (None, [false; 6], timing.sync0_period)
            }
        };
        let valid = valid_inputs(wkc, &in_op);
        if wkc.is_some() && valid != [true; 6] {
            summary_counts.2 += 1;
        }
        let mut tx: [Option<TxPdo>; 6] = [None; 6];
        for (i, sd) in group.iter(maindevice).enumerate().take(6) {
            tx[i] = decode_input(sd.io_raw().inputs(), valid[i]);
        }
        if STOP.load(Ordering::SeqCst) && !stop_sent {
            cycle.request_stop();
            stop_sent = true;
        }
        let (rx, report) = cycle.step(time_s, &tx, late);
        if late {
            summary_counts.3 += 1;
        }
        for (i, sd) in group.iter(maindevice).enumerate().take(6) {
            encode_output(&rx[i], sd.io_raw_mut().outputs());
        }
        summary_counts.0 += 1;
        if let (Some(run_s), None) = (report.run_time_s, give_up_s) {
            give_up_s = Some(time_s - run_s + cycle.duration_s() + STOP_GRACE_S);
        }
        if cycle.finished(time_s) || give_up_s.is_some_and(|g| time_s > g) {
            break;
        }
        clock::sleep_until(t_ns + wait.as_nanos() as u64);
    }

    // Down: the drives are off (or in fault) by now; SAFE-OP stops their outputs.
    let group = group
        .into_safe_op(maindevice)
        .await
        .map_err(bus_error("OP -> SAFE-OP"))?;
    let group = group
        .into_pre_op(maindevice)
        .await
        .map_err(bus_error("SAFE-OP -> PRE-OP"))?;
    group
        .into_init(maindevice)
        .await
        .map_err(bus_error("PRE-OP -> INIT"))?;
    Ok(RunSummary {
        identities,
        rated_current_a,
        cycles: summary_counts.0,
        lost_frames: summary_counts.1,
        short_cycles: summary_counts.2,
        overruns: summary_counts.3,
        cycle_period: periods,
        fault: cycle.master().fault().copied(),
        supervisor: cycle.supervisor().state(),
        events: cycle.supervisor().events().copied().collect(),
    })
}
