//! `Batch`: many closed-loop runs on Rust worker threads (`stewart_core::sim::Batch`), waited
//! on with the Python lock released, results taken one by one.

use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use crate::arrays::arg;
use crate::errors::{input, to_py, StewartError};
use crate::platform::{platforms_arg, Platform};
use crate::simulation::events_py;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use stewart_core::sim::batch::RunResult;
use stewart_core::sim::{log_columns, Batch as CoreBatch, Scenario};
use stewart_core::Model;

/// Closed-loop runs of many scenarios in parallel, on Rust threads.
///
/// `Batch(platforms, scenario_jsons, threads=0)`: one platform per scenario (the controller's
/// nominal model; the machine adds each scenario's mismatch), `threads = 0` for one per core.
/// Every scenario is checked before anything runs (`ParameterError` naming its index). The
/// runs start at once; `wait(timeout)` blocks with the Python lock released, `take(i)` returns a
/// finished run's `(log, events)` once (and raises `StewartError` if that run failed).
///
/// Any thread may call any method while another waits (`wait`, `take_next`, `close`): `close()`
/// during another thread's wait cancels the runs not started and returns; the runs under way
/// are then waited for by the last of those calls to return.
#[pyclass(module = "stewart._core", frozen)]
pub struct Batch {
    /// Shared with the calls waiting on it (the Python lock released), None once closed.
    inner: Mutex<Option<Arc<CoreBatch>>>,
    /// Runs in all, kept after `close()` so that `take` checks its index the same way.
    runs: usize,
    columns: usize,
}

#[pymethods]
impl Batch {
    #[new]
    /// `plant_platforms`: each run's machine from its own platform (the file its
    /// `plant.platform` names), None for a run whose machine is its platform; None: every run's.
    #[pyo3(signature = (platforms, scenario_jsons, threads = 0, plant_platforms = None))]
    fn new(
        py: Python<'_>,
        #[pyo3(from_py_with = platforms_arg)] platforms: Vec<PyRef<'_, Platform>>,
        #[pyo3(from_py_with = arg::string::scenario_jsons)] scenario_jsons: Vec<String>,
        #[pyo3(from_py_with = arg::whole::threads)] threads: usize,
        #[pyo3(from_py_with = plant_platforms_arg)] plant_platforms: Option<
            Vec<Option<PyRef<'_, Platform>>>,
        >,
    ) -> PyResult<Self> {
        if platforms.len() != scenario_jsons.len() {
            return Err(input(format!(
                "need one platform per scenario: {} platforms, {} scenarios",
                platforms.len(),
                scenario_jsons.len()
            )));
        }
        let plants: Vec<Option<Model>> = match &plant_platforms {
            None => (0..platforms.len()).map(|_| None).collect(),
            Some(list) if list.len() != platforms.len() => {
                return Err(input(format!(
                "need one plant platform (or None) per scenario: {} plant platforms, {} scenarios",
                list.len(),
                platforms.len()
            )))
            }
            Some(list) => list
                .iter()
                .map(|p| p.as_ref().map(|p| p.model().clone()))
                .collect(),
        };
        let models = platforms.iter().map(|p| p.model().clone()).collect();
        let mut scenarios = Vec::with_capacity(scenario_jsons.len());
        for (i, text) in scenario_jsons.iter().enumerate() {
            scenarios.push(
                Scenario::from_json(text)
                    .map_err(|e| crate::errors::reading_error(&e, &format!("scenario {i}")))?,
            );
        }
        let inner = py
            .detach(|| CoreBatch::start_on_plants(models, plants, scenarios, threads))
            .map_err(|e| to_py(&e, ""))?;
        Ok(Self {
            runs: inner.total(),
            inner: Mutex::new(Some(Arc::new(inner))),
            columns: log_columns().len(),
        })
    }

    /// Runs in all.
    #[getter]
    fn total(&self) -> usize {
        self.get().map_or(0, |b| b.total())
    }

    /// Worker threads.
    #[getter]
    fn threads(&self) -> usize {
        self.get().map_or(0, |b| b.threads())
    }

    /// Runs finished so far.
    #[getter]
    fn finished(&self) -> usize {
        self.get().map_or(0, |b| b.finished())
    }

    /// Waits up to `timeout` seconds for every run to finish, the Python lock released;
    /// returns the runs finished.
    fn wait(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = arg::num::timeout)] timeout: f64,
    ) -> PyResult<usize> {
        if !(timeout >= 0.0 && timeout.is_finite()) {
            return Err(input(format!(
                "timeout must be finite and >= 0, got {timeout}"
            )));
        }
        let Some(b) = self.get() else {
            return Ok(0);
        };
        // Dropped here, the lock released: the last owner after `close()` joins the workers.
        Ok(py.detach(move || b.wait(duration(timeout))))
    }

    /// Run `i`'s `(log, events)` if it finished and was not taken yet, else None. The log is a
    /// (rows, columns) array as `Simulation.log()`, the events as `Simulation.events()`.
    /// Raises `StewartError` with the run's message if it failed, `InputError` for an index out
    /// of range (closed or not); a run of a closed batch not taken before is None.
    fn take<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = arg::whole::i)] i: usize,
    ) -> PyResult<Option<Taken<'py>>> {
        if i >= self.runs {
            return Err(input(format!(
                "run {i} out of range: the batch has {}",
                self.runs
            )));
        }
        let Some(b) = self.get() else {
            return Ok(None);
        };
        let taken = b.take(i);
        py.detach(move || drop(b));
        taken.map(|r| self.convert(py, i, r)).transpose()
    }

    /// The next finished run not yet taken, `(i, (log, events), error)`, waiting up to
    /// `timeout` seconds (the Python lock released); None if none finished meanwhile. A failed
    /// run comes as `(i, None, message)`, not raised, so that the caller knows which.
    #[allow(clippy::type_complexity)]
    fn take_next<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = arg::num::timeout)] timeout: f64,
    ) -> PyResult<Option<(usize, Option<Taken<'py>>, Option<String>)>> {
        if !(timeout >= 0.0 && timeout.is_finite()) {
            return Err(input(format!(
                "timeout must be finite and >= 0, got {timeout}"
            )));
        }
        let Some(b) = self.get() else {
            return Ok(None);
        };
        match py.detach(move || b.take_next(duration(timeout))) {
            None => Ok(None),
            Some((i, Err(msg))) => Ok(Some((i, None, Some(format!("run {i}: {msg}"))))),
            Some((i, r)) => Ok(Some((i, Some(self.convert(py, i, r)?), None))),
        }
    }

    /// Runs not yet started will not start; those under way finish.
    fn cancel(&self) {
        if let Some(b) = self.get() {
            b.cancel();
        }
    }

    /// Cancels and waits for the runs under way, the Python lock released (unless another
    /// thread is waiting on the batch: its call waits for them when it returns).
    fn close(&self, py: Python<'_>) {
        let taken = self.lock().take();
        if let Some(b) = taken {
            b.cancel();
            py.detach(move || drop(b));
        }
    }
}

type Taken<'py> = (Bound<'py, PyArrayDyn<f64>>, Vec<(f64, String, String)>);

impl Batch {
    /// The slot of the core batch; held only to copy or take it, never while waiting.
    fn lock(&self) -> MutexGuard<'_, Option<Arc<CoreBatch>>> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The core batch, None once closed.
    fn get(&self) -> Option<Arc<CoreBatch>> {
        self.lock().clone()
    }

    /// A finished run's result as Python values, or its error.
    fn convert<'py>(&self, py: Python<'py>, i: usize, r: RunResult) -> PyResult<Taken<'py>> {
        match r {
            Err(msg) => Err(StewartError::new_err(format!("run {i}: {msg}"))),
            Ok((log, events)) => {
                let rows = log.len() / self.columns;
                let array = PyArray1::from_vec(py, log).reshape(vec![rows, self.columns])?;
                Ok((array, events_py(events.iter())))
            }
        }
    }
}

/// A checked (finite, >= 0) timeout in seconds as a `Duration`, capped at `Duration::MAX`
/// (`from_secs_f64` panics above it, about 1.8e19 s).
fn duration(timeout: f64) -> Duration {
    Duration::try_from_secs_f64(timeout).unwrap_or(Duration::MAX)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Batch>()
}

/// The `plant_platforms` argument: None, or a list of `Platform` or None, one per scenario.
fn plant_platforms_arg<'py>(
    obj: &Bound<'py, PyAny>,
) -> PyResult<Option<Vec<Option<PyRef<'py, Platform>>>>> {
    if obj.is_none() {
        return Ok(None);
    }
    crate::arrays::list_of(
        obj,
        "plant_platforms",
        "a list of Platform or None",
        crate::platform::optional_platform,
    )
    .map(Some)
}
