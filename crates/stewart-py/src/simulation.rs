//! `Simulation`: a closed-loop scenario run in chunks, with the Python lock released.

use crate::arrays::arg;
use crate::errors::to_py;
use crate::platform::{platform_arg, Platform};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::sync::{Mutex, MutexGuard, PoisonError, TryLockError};
use stewart_core::controller::admittance::{
    slowest_time_constant_s, step_response, ImpedanceParams, SecondOrder,
};
use stewart_core::sim::{log_columns, Scenario, Simulation as CoreSimulation};

/// A closed-loop run of a scenario on a platform (the controller's nominal model); the machine
/// is that platform with the scenario's mismatch.
///
/// Build it from the scenario as JSON text (`stewart.scenario` turns a TOML scenario into it),
/// then `advance(until)` in chunks and read `log()`. Raises `ParameterError` naming the
/// scenario's field (`` scenario: `controller.period`: invalid type ... ``) for a field that is
/// missing, unknown or of the wrong type, and for a value that breaks a rule.
///
/// `advance` releases the Python lock: other threads may read `time`, `done` and `progress`
/// meanwhile (as of the last chunk finished); `advance`, `events`, `log` and `take_log` from
/// another thread wait for it to return (the Python lock released).
#[pyclass(module = "stewart._core", frozen)]
pub struct Simulation {
    /// The run, locked by `advance` for its chunk (the Python lock released).
    state: Mutex<State>,
    /// `time`, `done` and `progress` as of the last chunk, readable while a chunk runs.
    snapshot: Mutex<Snapshot>,
}

struct State {
    inner: CoreSimulation,
    /// The log's rows, moved out of `inner` after each `advance`: a (samples in all, columns)
    /// array in numpy's memory, filled to `rows`. Numpy advises huge pages for large arrays,
    /// so the whole log costs a few page faults instead of one per 4 kB page; `inner` then
    /// writes only one chunk's worth of its own buffer, again and again.
    log: Option<Py<PyArray2<f64>>>,
    rows: usize,
}

#[derive(Clone, Copy)]
struct Snapshot {
    time_s: f64,
    done: bool,
    progress: (usize, usize),
}

impl Snapshot {
    fn of(sim: &CoreSimulation) -> Self {
        Self {
            time_s: sim.time_s(),
            done: sim.done(),
            progress: sim.progress(),
        }
    }
}

#[pymethods]
impl Simulation {
    /// `plant_platform`: the machine's own platform (the file `plant.platform` names), or None: the
    /// machine is `platform` with the scenario's mismatch.
    #[new]
    #[pyo3(signature = (platform, scenario_json, plant_platform=None))]
    fn new(
        #[pyo3(from_py_with = platform_arg)] platform: PyRef<'_, Platform>,
        #[pyo3(from_py_with = arg::string::scenario_json)] scenario_json: &str,
        #[pyo3(from_py_with = plant_platform_arg)] plant_platform: Option<PyRef<'_, Platform>>,
    ) -> PyResult<Self> {
        let scenario = Scenario::from_json(scenario_json)
            .map_err(|e| crate::errors::reading_error(&e, "scenario"))?;
        let machine = plant_platform.as_ref().map(|m| m.model());
        let inner = CoreSimulation::with_machine(platform.model(), machine, scenario)
            .map_err(|e| to_py(&e, "scenario"))?;
        Ok(Self {
            snapshot: Mutex::new(Snapshot::of(&inner)),
            state: Mutex::new(State {
                inner,
                log: None,
                rows: 0,
            }),
        })
    }

    /// Runs controller samples up to simulated time `until` (s; inf: to the end; NaN refused)
    /// or the end, lock released.
    fn advance(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = arg::num::until)] until: f64,
    ) -> PyResult<()> {
        // NaN compared false with every time and did nothing, silently; +inf runs to the end.
        if until.is_nan() {
            return Err(crate::errors::input(
                "`until` must be a time in s (inf: to the end), got nan".to_string(),
            ));
        }
        let mut state = self.lock(py);
        let inner = &mut state.inner;
        let result = py.detach(|| inner.advance_to(until));
        *self.snapshot() = Snapshot::of(&state.inner);
        // The rows logged before an error are the log so far too.
        state.collect_log(py)?;
        result.map_err(|e| to_py(&e, "simulation"))
    }

    /// Simulated time of the next sample, s (as of the last chunk while `advance` runs in
    /// another thread).
    #[getter]
    fn time(&self) -> f64 {
        self.snapshot().time_s
    }

    /// Whether the run is complete.
    #[getter]
    fn done(&self) -> bool {
        self.snapshot().done
    }

    /// `(samples run, samples in all)` (as of the last chunk while `advance` runs in another
    /// thread).
    #[getter]
    fn progress(&self) -> (usize, usize) {
        self.snapshot().progress
    }

    /// The supervisor's recorded events, oldest first (the last 64): `(time s, cause, state)`,
    /// cause and state as snake_case names (`"contact_force_limit"`, `"stopping"`).
    fn events(&self, py: Python<'_>) -> Vec<(f64, String, String)> {
        events_py(self.lock(py).inner.supervisor().events())
    }

    /// The log so far as a (rows, columns) float array (a new one each call); see
    /// `log_columns()`.
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.lock(py).log(py)
    }

    /// The whole log as a (rows, columns) float array, handed over without a copy once the
    /// run is done (`log()` copies: 17.6 MB for 15 s at 1 kHz); the simulation's log is empty
    /// after. Raises `InputError` before the run is done.
    fn take_log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let mut state = self.lock(py);
        let state = &mut *state;
        if !state.inner.done() {
            return Err(crate::errors::input(
                "take_log: the run is not done (advance it to the end first)".to_string(),
            ));
        }
        let n = state.inner.columns();
        match state.log.take() {
            Some(log) if state.rows == log.bind(py).shape()[0] => {
                state.rows = 0;
                Ok(log.into_bound(py).to_dyn().clone())
            }
            Some(log) => {
                state.log = Some(log);
                let whole = state.log(py)?;
                state.log = None;
                state.rows = 0;
                Ok(whole)
            }
            None => PyArray1::from_slice(py, &[]).reshape(vec![0, n]),
        }
    }
}

impl Simulation {
    /// The run, once `advance` in another thread (if any) returned.
    fn lock(&self, py: Python<'_>) -> MutexGuard<'_, State> {
        lock_released(py, &self.state)
    }

    /// The progress snapshot (never held across a call that releases the Python lock).
    fn snapshot(&self) -> MutexGuard<'_, Snapshot> {
        self.snapshot.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl State {
    /// The log so far as a (rows, columns) array, a copy.
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.inner.columns();
        let rows = match &self.log {
            Some(log) => {
                let log = log.bind(py).try_readonly()?;
                let filled = log.as_slice()?.get(..self.rows * n).ok_or_else(|| {
                    crate::errors::input(
                        "the simulation's log is shorter than its rows".to_string(),
                    )
                })?;
                PyArray1::from_slice(py, filled)
            }
            None => PyArray1::from_slice(py, self.inner.log()),
        };
        let len = rows.len();
        rows.reshape(vec![len / n, n])
    }

    /// Moves the rows `inner` logged since the last call into `self.log` (made on the first
    /// call, as large as the whole run), and clears `inner`'s.
    fn collect_log(&mut self, py: Python<'_>) -> PyResult<()> {
        let new = self.inner.log();
        if new.is_empty() {
            return Ok(());
        }
        let n = self.inner.columns();
        let log = match &self.log {
            Some(log) => log.bind(py).clone(),
            None => {
                let total = self.inner.progress().1;
                let log = PyArray2::<f64>::zeros(py, [total, n], false);
                self.log = Some(log.clone().unbind());
                log
            }
        };
        let mut log = log.try_readwrite()?;
        let start = self.rows * n;
        let slot = log
            .as_slice_mut()?
            .get_mut(start..start + new.len())
            .ok_or_else(|| {
                crate::errors::input("the simulation logged more rows than samples".to_string())
            })?;
        slot.copy_from_slice(new);
        self.rows += new.len() / n;
        self.inner.clear_log();
        Ok(())
    }
}

/// `mutex` locked. While another thread holds it (in a call that released the Python lock), waits
/// for it with the Python lock released: the holder may need the Python lock back to finish, so
/// blocking with it held could deadlock. A poisoned lock (a panic, which the bindings never let
/// happen) is taken as is.
pub(crate) fn lock_released<'a, T: Send>(py: Python<'_>, mutex: &'a Mutex<T>) -> MutexGuard<'a, T> {
    loop {
        match mutex.try_lock() {
            Ok(guard) => return guard,
            Err(TryLockError::Poisoned(p)) => return p.into_inner(),
            Err(TryLockError::WouldBlock) => py.detach(|| drop(mutex.lock())),
        }
    }
}

/// Supervisor events as Python tuples `(time s, cause, state)`, names in snake_case.
pub(crate) fn events_py<'a>(
    events: impl Iterator<Item = &'a stewart_core::controller::supervisor::Event>,
) -> Vec<(f64, String, String)> {
    events
        .map(|e| {
            (
                e.time_s,
                snake(&format!("{:?}", e.cause)),
                snake(&format!("{:?}", e.state)),
            )
        })
        .collect()
}

/// `ContactForceLimit` -> `contact_force_limit`.
pub(crate) fn snake(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 4);
    for (k, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() && k > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_lowercase());
    }
    out
}

/// Names of the log columns, units in their suffixes (`_m`, `_rad`, `_n`, `_nm`, `_a`, `_m_s`,
/// `_s`; flags 0/1).
#[pyfunction]
fn simulation_log_columns() -> Vec<String> {
    log_columns()
}

/// Response at time `t` (s) of `M e'' + C e' + K e = F` to a step F applied at 0 from rest: the
/// reference the paper's figures 7-8 are compared with.
#[pyfunction]
fn admittance_step_response(
    #[pyo3(from_py_with = arg::num::mass)] mass: f64,
    #[pyo3(from_py_with = arg::num::damping)] damping: f64,
    #[pyo3(from_py_with = arg::num::stiffness)] stiffness: f64,
    #[pyo3(from_py_with = arg::num::force)] force: f64,
    #[pyo3(from_py_with = arg::num::t)] t: f64,
) -> PyResult<f64> {
    if !(mass > 0.0
        && damping >= 0.0
        && stiffness >= 0.0
        && [force, t].iter().all(|v| v.is_finite()))
    {
        return Err(crate::errors::input(format!(
            "need mass > 0, damping >= 0, stiffness >= 0 and finite force and time; got {mass}, {damping}, {stiffness}, {force}, {t}"
        )));
    }
    Ok(step_response(mass, damping, stiffness, force, t))
}

/// The slowest decay time constant (s) of `M e'' + C e' + K e = F`: how long a push's response
/// takes to die out (infinite without stiffness or damping).
#[pyfunction]
fn admittance_time_constant(
    #[pyo3(from_py_with = arg::num::mass)] mass: f64,
    #[pyo3(from_py_with = arg::num::damping)] damping: f64,
    #[pyo3(from_py_with = arg::num::stiffness)] stiffness: f64,
) -> PyResult<f64> {
    let p = ImpedanceParams {
        mass: [mass; 6],
        damping: [damping; 6],
        stiffness: [stiffness; 6],
    };
    p.validate().map_err(|e| to_py(&e, ""))?;
    Ok(slowest_time_constant_s(mass, damping, stiffness))
}

/// `(natural frequency rad/s, damping ratio, static compliance m/N)` of one impedance axis
/// `(M, C, K)` (equation 41). K = 0 gives frequency 0 and infinite ratio and compliance.
#[pyfunction]
fn impedance_to_second_order(
    #[pyo3(from_py_with = arg::num::mass)] mass: f64,
    #[pyo3(from_py_with = arg::num::damping)] damping: f64,
    #[pyo3(from_py_with = arg::num::stiffness)] stiffness: f64,
) -> PyResult<(f64, f64, f64)> {
    let p = ImpedanceParams {
        mass: [mass; 6],
        damping: [damping; 6],
        stiffness: [stiffness; 6],
    };
    p.validate().map_err(|e| to_py(&e, ""))?;
    let s = p.second_order(0);
    Ok((s.natural_frequency_rad_s, s.damping_ratio, s.compliance))
}

/// `(M, C, K)` of one impedance axis from natural frequency (rad/s), damping ratio and static
/// compliance (m/N): `K = 1/Z`, `M = K / w^2`, `C = 2 xi M w` (equation 41).
#[pyfunction]
fn impedance_from_second_order(
    #[pyo3(from_py_with = arg::num::natural_frequency)] natural_frequency: f64,
    #[pyo3(from_py_with = arg::num::damping_ratio)] damping_ratio: f64,
    #[pyo3(from_py_with = arg::num::compliance)] compliance: f64,
) -> PyResult<(f64, f64, f64)> {
    ImpedanceParams::axis_from_second_order(&SecondOrder {
        natural_frequency_rad_s: natural_frequency,
        damping_ratio,
        compliance,
    })
    .map_err(|e| to_py(&e, ""))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(impedance_to_second_order, m)?)?;
    m.add_function(wrap_pyfunction!(impedance_from_second_order, m)?)?;
    m.add_class::<Simulation>()?;
    m.add_function(wrap_pyfunction!(simulation_log_columns, m)?)?;
    m.add_function(wrap_pyfunction!(admittance_step_response, m)?)?;
    m.add_function(wrap_pyfunction!(admittance_time_constant, m)?)?;
    Ok(())
}

/// The `plant_platform` argument: a `Platform` or None, or `ArgumentTypeError` naming it.
pub(crate) fn plant_platform_arg<'py>(
    obj: &Bound<'py, PyAny>,
) -> PyResult<Option<PyRef<'py, Platform>>> {
    crate::platform::optional_platform(obj, "plant_platform")
}
