//! `Cia402Master` and `SimulatedCia402Drives`: the core's CiA 402 drive layer for a bus driven
//! from Python (`stewart.drives.canopen`). Python moves the process images as `bytes` (the
//! core's byte layout, `pdo.rs`); the state machine, units and checks are the core's.

use crate::arrays::{arg, count, float_array, number, text, wrong_type};
use crate::errors::{input, to_py};
use crate::platform::{platform_arg, Platform};
use crate::simulation::snake;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyString};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};
use stewart_core::cia402::pdo::{RX_BYTES, RX_MAPPING, TX_BYTES, TX_MAPPING};
use stewart_core::cia402::sim_drive::{InjectedFault, SimDriveParams, SimDrives};
use stewart_core::cia402::{Master, MasterParams, RxPdo, TxPdo, Units, UnitsParams};
use stewart_core::controller::supervisor::SupervisorState;
use stewart_core::sim::{Plant, Scenario};
use stewart_core::{Model, PerLeg, Wrench};

/// The drives' units: the platform's encoder and screw, current actual 0x6078 at
/// `rated_current` A, and the offsets (count 0 at `legs.min_length` when `None`).
fn units(model: &Model, rated_current: f64, offsets: Option<&Bound<'_, PyAny>>) -> PyResult<Units> {
    let mut p = UnitsParams::from_model(model, rated_current);
    if let Some(obj) = offsets.filter(|o| !o.is_none()) {
        p.offset_m = six(obj, "offsets")?;
    }
    Units::new(p).map_err(|e| to_py(&e, "drives"))
}

/// Six floats (a (6,) array); NaN passes (the master holds on it).
fn six(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 6]> {
    let arr = float_array(obj, name)?;
    if arr.shape() != [6] {
        return Err(input(format!(
            "`{name}` must have shape (6,), got {:?}",
            arr.shape()
        )));
    }
    let ro = arr.readonly();
    let v = ro.as_array();
    Ok(core::array::from_fn(|i| v[i]))
}

/// The motor rated current when none is given, A.
const RATED_CURRENT_A: f64 = 10.0;

/// An optional number: `default` when `None`.
fn or(obj: Option<&Bound<'_, PyAny>>, name: &str, default: f64) -> PyResult<f64> {
    match obj.filter(|o| !o.is_none()) {
        Some(o) => number(o, name),
        None => Ok(default),
    }
}

/// A leg number 1-6.
fn leg_arg(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    let leg = count(obj, "leg")?;
    if !(1..=6).contains(&leg) {
        return Err(input(format!("`leg` must be 1-6, got {leg}")));
    }
    Ok(leg)
}

/// Six process images (`bytes` of `N` each, or `None`), without allocating.
fn images<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[Option<[u8; N]>; 6]> {
    let what = "a sequence of six bytes or None";
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(wrong_type(obj, name, what));
    }
    let n = obj.len().map_err(|_| wrong_type(obj, name, what))?;
    if n != 6 {
        return Err(input(format!("`{name}` must hold 6 images, got {n}")));
    }
    let mut out = [None; 6];
    for (i, slot) in out.iter_mut().enumerate() {
        let item = obj.get_item(i)?;
        if item.is_none() {
            continue;
        }
        let b = item
            .cast::<PyBytes>()
            .map_err(|_| wrong_type(&item, &format!("{name}[{i}]"), "bytes or None"))?
            .as_bytes();
        let image: [u8; N] = b
            .try_into()
            .map_err(|_| input(format!("`{name}[{i}]` must be {N} bytes, got {}", b.len())))?;
        *slot = Some(image);
    }
    Ok(out)
}

/// A (6,) float array returned to Python.
type Array<'py> = Bound<'py, PyArray1<f64>>;

fn mapping(entries: &[stewart_core::cia402::od::Entry]) -> Vec<(u16, u8, u8)> {
    entries
        .iter()
        .map(|e| (e.index, e.subindex, e.bits))
        .collect()
}

fn name<T: core::fmt::Debug>(v: T) -> String {
    snake(&format!("{v:?}"))
}

/// The six-drive CiA 402 master (cyclic synchronous position): bring-up to Operation enabled
/// at the measured positions, holding, the checks of every cycle, quick stop, fault reports.
///
/// `Cia402Master(platform, period, rated_current=10.0, offsets=None, ...)`: `period` s (the
/// cycle), the drives' motor rated current 0x6075 in A, each leg's length at count 0 in m
/// (default: `legs.min_length`), and the master's limits (`None`: the core's defaults, 5 mm
/// following error, 2 missed cycles, 2 s to enable, 2 mm per cycle, 3 periods' watchdog). A cycle is `receive(time,
/// tx_images)`, the controller, then `send(...)`. It never re-enables by itself: after a fault
/// it stays in `"fault"` until `fault_reset()` and then `enable()`.
#[pyclass(module = "stewart._core")]
pub struct Cia402Master {
    inner: Master,
    /// The last `receive`'s drives at an internal limit (bit `i` for leg `i + 1`).
    current_limited: u8,
}

#[pymethods]
impl Cia402Master {
    /// Bytes of one RxPDO image (master to drive).
    #[classattr]
    const RX_BYTES: usize = RX_BYTES;
    /// The longest cycle period the master takes, s (`cia402::master::MAX_PERIOD_S`).
    #[classattr]
    const MAX_PERIOD: f64 = stewart_core::cia402::master::MAX_PERIOD_S;
    /// Bytes of one TxPDO image (drive to master).
    #[classattr]
    const TX_BYTES: usize = TX_BYTES;

    #[new]
    #[pyo3(signature = (platform, period, *, rated_current = None, offsets = None, following_error_limit = None, max_missed_cycles = None, enable_timeout = None, max_step = None, watchdog_periods = None, standstill_velocity = None, quick_stop_timeout = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = platform_arg)] platform: PyRef<'_, Platform>,
        period: &Bound<'_, PyAny>,
        rated_current: Option<&Bound<'_, PyAny>>,
        offsets: Option<&Bound<'_, PyAny>>,
        following_error_limit: Option<&Bound<'_, PyAny>>,
        max_missed_cycles: Option<&Bound<'_, PyAny>>,
        enable_timeout: Option<&Bound<'_, PyAny>>,
        max_step: Option<&Bound<'_, PyAny>>,
        watchdog_periods: Option<&Bound<'_, PyAny>>,
        standstill_velocity: Option<&Bound<'_, PyAny>>,
        quick_stop_timeout: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let units = units(
            platform.model(),
            or(rated_current, "rated_current", RATED_CURRENT_A)?,
            offsets,
        )?;
        let d = MasterParams::default();
        let missed = match max_missed_cycles.filter(|o| !o.is_none()) {
            Some(o) => {
                let n = count(o, "max_missed_cycles")?;
                u32::try_from(n)
                    .map_err(|_| input(format!("`max_missed_cycles` too large: {n}")))?
            }
            None => d.max_missed_cycles,
        };
        let params = MasterParams {
            period_s: number(period, "period")?,
            following_error_limit_m: or(
                following_error_limit,
                "following_error_limit",
                d.following_error_limit_m,
            )?,
            max_missed_cycles: missed,
            enable_timeout_s: or(enable_timeout, "enable_timeout", d.enable_timeout_s)?,
            max_step_m: or(max_step, "max_step", d.max_step_m)?,
            watchdog_periods: or(watchdog_periods, "watchdog_periods", d.watchdog_periods)?,
            standstill_velocity_m_s: or(
                standstill_velocity,
                "standstill_velocity",
                d.standstill_velocity_m_s,
            )?,
            quick_stop_timeout_s: or(
                quick_stop_timeout,
                "quick_stop_timeout",
                d.quick_stop_timeout_s,
            )?,
        };
        let inner = Master::new(params, units).map_err(|e| to_py(&e, ""))?;
        Ok(Self {
            inner,
            current_limited: 0,
        })
    }

    /// The RxPDO image's entries in byte order: `(index, subindex, bits)`.
    #[staticmethod]
    fn rx_mapping() -> Vec<(u16, u8, u8)> {
        mapping(&RX_MAPPING)
    }

    /// The TxPDO image's entries in byte order: `(index, subindex, bits)`.
    #[staticmethod]
    fn tx_mapping() -> Vec<(u16, u8, u8)> {
        mapping(&TX_MAPPING)
    }

    /// The cycle's six TxPDO images at `time` s (`bytes` of `TX_BYTES`, `None` for a drive whose
    /// image did not arrive or is stale): the checks, and the measurement
    /// `(leg_lengths m, leg_rates m/s, motor_currents A)`, (6,) each, NaN for a missing drive.
    fn receive<'py>(
        &mut self,
        py: Python<'py>,
        time: &Bound<'py, PyAny>,
        tx_images: &Bound<'py, PyAny>,
    ) -> PyResult<(Array<'py>, Array<'py>, Array<'py>)> {
        let t = number(time, "time")?;
        let raw = images::<TX_BYTES>(tx_images, "tx_images")?;
        let tx: [Option<TxPdo>; 6] = core::array::from_fn(|i| raw[i].as_ref().map(TxPdo::decode));
        let m = self.inner.receive(t, &tx);
        self.current_limited = m.current_limited_legs;
        let arr = |v: &PerLeg| PyArray1::from_slice(py, v.as_slice());
        Ok((
            arr(&m.leg_lengths_m),
            arr(&m.leg_rates_m_s),
            arr(&m.currents_a),
        ))
    }

    /// The cycle's six RxPDO images (`bytes` of `RX_BYTES`). `leg_positions` (6,) m and
    /// `leg_velocities` (6,) m/s are the supervised controller's commands; `None` holds the
    /// targets. A command further than `max_step` from the last target is refused (the fault
    /// `"target_jump"`).
    #[pyo3(signature = (leg_positions = None, leg_velocities = None))]
    fn send<'py>(
        &mut self,
        py: Python<'py>,
        leg_positions: Option<&Bound<'py, PyAny>>,
        leg_velocities: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Vec<Bound<'py, PyBytes>>> {
        let pos = leg_positions.filter(|o| !o.is_none());
        let vel = leg_velocities.filter(|o| !o.is_none());
        let commands = match (pos, vel) {
            (Some(p), Some(v)) => Some((
                PerLeg::from_column_slice(&six(p, "leg_positions")?),
                PerLeg::from_column_slice(&six(v, "leg_velocities")?),
            )),
            (None, None) => None,
            _ => {
                return Err(input(
                    "give both `leg_positions` and `leg_velocities`, or neither".into(),
                ))
            }
        };
        let rx = self.inner.send(commands.as_ref().map(|(p, v)| (p, v)));
        Ok(rx.iter().map(|r| PyBytes::new(py, &r.encode())).collect())
    }

    /// Operator: walk the drives to Operation enabled at their measured positions. Raises
    /// `InputError` in `"fault"` (reset first) or while quick stopping.
    fn enable(&mut self) -> PyResult<()> {
        self.inner.enable().map_err(|e| to_py(&e, ""))
    }

    /// Operator: reset the drives' faults (a rising edge of controlword bit 7); the report
    /// clears once every drive answers out of Fault, and the drives stay disabled. Raises
    /// `InputError` outside `"fault"`.
    fn fault_reset(&mut self) -> PyResult<()> {
        self.inner.fault_reset().map_err(|e| to_py(&e, ""))
    }

    /// Operator or supervisor: the drives' quick stop, then `"disabled"`.
    fn quick_stop(&mut self) {
        self.inner.quick_stop();
    }

    /// After the supervised controller's sample: its `state` (`Controller.update`'s
    /// `"state"`, e.g. `"running"`); when its controlled stop has completed (`"stopped"`), the
    /// drives' quick stop. Raises `InputError` for an unknown state.
    fn follow_supervisor(&mut self, state: &str) -> PyResult<()> {
        use SupervisorState as S;
        let known = [
            S::Ready,
            S::Running,
            S::Holding,
            S::Stopping,
            S::Stopped,
            S::Fault,
        ];
        let s = known
            .into_iter()
            .find(|k| name(*k) == state)
            .ok_or_else(|| input(format!("`state`: unknown supervisor state {state:?}")))?;
        self.inner.follow_supervisor(s);
        Ok(())
    }

    /// Operator: disable voltage on every drive (not in `"fault"`).
    fn disable(&mut self) {
        self.inner.disable();
    }

    /// `"disabled"`, `"enabling"`, `"enabled"`, `"quick_stopping"` or `"fault"`.
    #[getter]
    fn state(&self) -> String {
        name(self.inner.state())
    }

    /// The latched fault `(leg, kind, error_code, time)` or `None`: leg 1-6 (0: not one
    /// drive's), kind in snake_case (`"drive_fault"`, `"no_response"`, ...), the drive's 0x603F
    /// code (or the profile's code of what the master saw), the cycle's time s.
    #[getter]
    fn fault(&self) -> Option<(u8, String, u16, f64)> {
        self.inner
            .fault()
            .map(|f| (f.leg, name(f.kind), f.error_code, f.time_s))
    }

    /// Each drive's CiA 402 state as last reported, snake_case (`"operation_enabled"`), `None`
    /// when never received or undefined.
    #[getter]
    fn drive_states(&self) -> Vec<Option<String>> {
        self.inner
            .drive_states()
            .iter()
            .map(|s| s.map(name))
            .collect()
    }

    /// Per leg, leg 1 first: whether both ends of the stroke `min_length .. max_length` (m)
    /// are 32-bit position counts with the offsets (else 0x6064 wraps inside the stroke).
    fn stroke_in_range(&self, min_length: f64, max_length: f64) -> [bool; 6] {
        self.inner.stroke_in_range(min_length, max_length)
    }

    /// Per drive, leg 1 first: its last statusword 0x6041 and modes of operation display
    /// 0x6061 as `(statusword, mode)`, `None` when never received (for an operator's message).
    #[getter]
    fn drive_reports(&self) -> Vec<Option<(u16, i8)>> {
        self.inner
            .last_reports()
            .iter()
            .map(|r| r.map(|p| (p.statusword, p.modes_display)))
            .collect()
    }

    /// Per drive, leg 1 first: whether the last `receive` had its statusword bit 11 (internal
    /// limit active) set in Operation enabled: its current is at the limit and does not tell the
    /// force. Pass it to `Controller.report_current_limit` before the update.
    #[getter]
    fn current_limited(&self) -> [bool; 6] {
        core::array::from_fn(|i| self.current_limited & (1 << i) != 0)
    }

    /// The targets last sent, (6,) m.
    #[getter]
    fn targets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.targets_m().as_slice())
    }
}

/// Six simulated CiA 402 drives on a simulated platform (the plant at home, at rest), leg `i`
/// on drive `i`, answering RxPDO images with TxPDO images, for a bus test without hardware.
///
/// `SimulatedCia402Drives(platform, period, seed=0, step=1e-4, rated_current=10.0,
/// offsets=None, scenario=None)`: the cycle `period` s (a whole number of plant steps `step`
/// s), the plant's noise seed, the drives' rated current A and offsets m (as `Cia402Master`'s).
/// With `scenario` (a scenario's JSON, `Scenario.to_json()`), the plant is the scenario's
/// machine as `Simulation` builds it (its mismatch, drive gains, noise seed and step unless
/// given, starting on the reference at t = 0), pushed by its walls and, at each `step` given
/// a time, its wrench profile.
///
/// `step` releases the Python lock: meanwhile `time` reads the cycles run so far, and the other
/// methods called from another thread wait for it to return (the Python lock released).
#[pyclass(module = "stewart._core", frozen)]
pub struct SimulatedCia402Drives {
    /// The drives, locked by `step` for its period (the Python lock released).
    inner: Mutex<SimDrives>,
    scenario: Option<Scenario>,
    period_s: f64,
    cycles: AtomicU64,
}

/// A scenario's JSON, checked as `Simulation` checks it.
fn scenario_arg(json: &str, model: &Model) -> PyResult<Scenario> {
    let mut scenario =
        Scenario::from_json(json).map_err(|e| crate::errors::reading_error(&e, "scenario"))?;
    // A reference in the platform file's work or tool frame needs them.
    scenario
        .bind_frames(model)
        .map_err(|e| to_py(&e, "scenario"))?;
    scenario.validate().map_err(|e| to_py(&e, "scenario"))?;
    Ok(scenario)
}

/// The home pose as the scenario's axes: position m, ZXZ angles rad.
fn home_axes(model: &Model) -> [f64; 6] {
    let (h, e) = (model.params.home.position, model.params.home.euler_zxz);
    [h[0], h[1], h[2], e[0], e[1], e[2]]
}

#[pymethods]
impl SimulatedCia402Drives {
    #[new]
    #[pyo3(signature = (platform, period, *, seed = None, step = None, rated_current = None, offsets = None, scenario = None, plant_platform = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = platform_arg)] platform: PyRef<'_, Platform>,
        period: &Bound<'_, PyAny>,
        seed: Option<&Bound<'_, PyAny>>,
        step: Option<&Bound<'_, PyAny>>,
        rated_current: Option<&Bound<'_, PyAny>>,
        offsets: Option<&Bound<'_, PyAny>>,
        scenario: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::simulation::plant_platform_arg)] plant_platform: Option<
            PyRef<'_, Platform>,
        >,
    ) -> PyResult<Self> {
        let model = platform.model();
        let units = units(
            model,
            or(rated_current, "rated_current", RATED_CURRENT_A)?,
            offsets,
        )?;
        let scenario = scenario
            .map(|j| scenario_arg(text(j, "scenario")?, model))
            .transpose()?;
        let seed = match seed.filter(|o| !o.is_none()) {
            Some(o) => count(o, "seed")? as u64,
            None => scenario.as_ref().map_or(0, |s| s.plant.seed),
        };
        let default_step = scenario.as_ref().map_or(1e-4, |s| s.plant.step);
        let (period_s, step_s) = (number(period, "period")?, or(step, "step", default_step)?);
        let plant = match &scenario {
            None => Plant::at_home(model.clone(), seed, step_s),
            Some(sc) => {
                let (pose0, twist0, rate0) = sc.reference_at(0.0, &home_axes(model));
                let (machine, pose_machine) = sc
                    .plant_start(model, plant_platform.as_ref().map(|p| p.model()), &pose0)
                    .map_err(|e| to_py(&e, "scenario"))?;
                Plant::new(
                    machine,
                    sc.plant.drive,
                    pose_machine,
                    twist0,
                    rate0,
                    PerLeg::from(sc.mismatch.current_offset),
                    seed,
                    step_s,
                )
                .and_then(|p| Ok(p.with_stribeck(sc.plant_stribeck()?)))
            }
        }
        .map_err(|e| to_py(&e, "sim_drive"))?;
        let inner = SimDrives::new(plant, SimDriveParams::default(), units, period_s, step_s)
            .map_err(|e| to_py(&e, ""))?;
        Ok(Self {
            inner: Mutex::new(inner),
            scenario,
            period_s,
            cycles: AtomicU64::new(0),
        })
    }

    /// One cycle at a SYNC: the six TxPDO images sampled now (`None` for a silent drive), then
    /// the RxPDO images received before it (`bytes` of `Cia402Master.RX_BYTES`, `None` for a
    /// frame that did not arrive) taken on, then the plant over one period (lock released).
    /// With a scenario, its walls push the platform, and its wrench profile too when `time`
    /// (s, the scenario's time at this SYNC) is given.
    #[pyo3(signature = (rx_images, time = None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        rx_images: &Bound<'py, PyAny>,
        time: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Vec<Option<Bound<'py, PyBytes>>>> {
        let raw = images::<RX_BYTES>(rx_images, "rx_images")?;
        let rx: [Option<RxPdo>; 6] = core::array::from_fn(|i| raw[i].as_ref().map(RxPdo::decode));
        let t0 = match time.filter(|o| !o.is_none()) {
            Some(o) => Some(number(o, "time")?),
            None => None,
        };
        let mut drives = self.lock(py);
        let (inner, scenario) = (&mut *drives, self.scenario.as_ref());
        let tx = py
            .detach(|| {
                let tx = inner.read();
                inner.write(&rx);
                inner
                    .advance(|dt, plant| match scenario {
                        None => Wrench::zeros(),
                        Some(s) => {
                            let walls = s.wall_wrench(plant.pose(), plant.twist());
                            t0.map_or(walls, |t| walls + s.profile_wrench(t + dt))
                        }
                    })
                    .map(|()| tx)
            })
            .map_err(|e| to_py(&e, "sim_drive"))?;
        self.cycles.fetch_add(1, Ordering::Relaxed);
        Ok(tx
            .iter()
            .map(|t| t.map(|t| PyBytes::new(py, &t.encode())))
            .collect())
    }

    /// Drive `leg` (1-6) faults with the 0x603F `error_code`, until `clear(leg)` (and a reset).
    fn inject_fault(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = leg_arg)] leg: usize,
        error_code: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let code = count(error_code, "error_code")?;
        let error_code = u16::try_from(code)
            .map_err(|_| input(format!("`error_code` must be a u16, got {code}")))?;
        self.lock(py)
            .inject(leg, InjectedFault::Fault { error_code });
        Ok(())
    }

    /// Drive `leg` (1-6) reports `counts` more following error 0x60F4 while enabled.
    fn inject_following_error(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = leg_arg)] leg: usize,
        counts: i32,
    ) {
        self.lock(py)
            .inject(leg, InjectedFault::FollowingError { counts });
    }

    /// Drive `leg` (1-6) stops answering and ignores its RxPDOs.
    fn silence(&self, py: Python<'_>, #[pyo3(from_py_with = leg_arg)] leg: usize) {
        self.lock(py).inject(leg, InjectedFault::Silent);
    }

    /// Removes drive `leg`'s injected fault (a latched Fault stays until reset).
    fn clear(&self, py: Python<'_>, #[pyo3(from_py_with = leg_arg)] leg: usize) {
        self.lock(py).clear(leg);
    }

    /// Each drive's CiA 402 state, snake_case.
    #[getter]
    fn drive_states(&self, py: Python<'_>) -> Vec<String> {
        let drives = self.lock(py);
        (1..=6).map(|l| name(drives.drive(l).state())).collect()
    }

    /// Each drive's error code 0x603F.
    #[getter]
    fn error_codes(&self, py: Python<'_>) -> Vec<u16> {
        let drives = self.lock(py);
        (1..=6).map(|l| drives.drive(l).error_code()).collect()
    }

    /// The platform's true position, (3,) m (base frame).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let drives = self.lock(py);
        PyArray1::from_slice(py, drives.plant().pose().position_base.as_slice())
    }

    /// Simulated time, s (cycles run times the period).
    #[getter]
    fn time(&self) -> f64 {
        self.cycles.load(Ordering::Relaxed) as f64 * self.period_s
    }
}

impl SimulatedCia402Drives {
    /// The drives, once `step` in another thread (if any) returned.
    fn lock(&self, py: Python<'_>) -> MutexGuard<'_, SimDrives> {
        crate::simulation::lock_released(py, &self.inner)
    }
}

/// A scenario's reference as a machine follows it: `ScenarioReference(platform,
/// scenario_json)`, `at(time)`. Axes the scenario leaves out stay at the platform's home. Its
/// point-to-point moves (`[[reference.moves]]`) are checked when it is built, as the
/// simulation checks them (`validate_move` against the platform file's, the machine's and the
/// scenario's limits): a move that would be refused raises before the machine is enabled.
#[pyclass(module = "stewart._core")]
pub struct ScenarioReference {
    scenario: Scenario,
    home: [f64; 6],
}

#[pymethods]
impl ScenarioReference {
    #[new]
    fn new(
        #[pyo3(from_py_with = platform_arg)] platform: PyRef<'_, Platform>,
        #[pyo3(from_py_with = arg::string::scenario_json)] scenario_json: &str,
    ) -> PyResult<Self> {
        let model = platform.model();
        let scenario = scenario_arg(scenario_json, model)?;
        let home = home_axes(model);
        scenario
            .check_moves(model, &home, scenario.controller.period)
            .map_err(|e| to_py(&e, "scenario"))?;
        Ok(Self { scenario, home })
    }

    /// The reference at `time` s: `(position (3,) m, rotation (3, 3), twist (6,) m/s and
    /// rad/s, twist_rate (6,) m/s^2 and rad/s^2)`, base frame, as `Controller.update` takes
    /// them.
    #[allow(clippy::type_complexity)]
    fn at<'py>(
        &self,
        py: Python<'py>,
        time: &Bound<'py, PyAny>,
    ) -> PyResult<(Array<'py>, Bound<'py, PyAny>, Array<'py>, Array<'py>)> {
        let t = number(time, "time")?;
        let (pose, twist, rate) = self.scenario.reference_at(t, &self.home);
        let r = pose.rotation.matrix().transpose();
        let rot = PyArray1::from_slice(py, r.as_slice()).reshape(vec![3, 3])?;
        Ok((
            PyArray1::from_slice(py, pose.position_base.as_slice()),
            rot.into_any(),
            PyArray1::from_slice(py, twist.as_slice()),
            PyArray1::from_slice(py, rate.as_slice()),
        ))
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Cia402Master>()?;
    m.add_class::<SimulatedCia402Drives>()?;
    m.add_class::<ScenarioReference>()?;
    Ok(())
}
