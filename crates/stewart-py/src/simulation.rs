//! `Simulation`: a closed-loop scenario run in chunks, with the Python lock released.

use crate::arrays::arg;
use crate::errors::to_py;
use crate::platform::{platform_arg, Platform};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use stewart_core::controller::admittance::{step_response, ImpedanceParams, SecondOrder};
use stewart_core::sim::{log_columns, Scenario, Simulation as CoreSimulation};

/// A closed-loop run of a scenario on a platform (the controller's nominal model); the machine
/// is that platform with the scenario's mismatch.
///
/// Build it from the scenario as JSON text (`stewart.scenario` turns a TOML scenario into it),
/// then `advance(until)` in chunks and read `log()`. Raises `PlatformFileError` for a field that
/// is missing, unknown or of the wrong type, `ParameterError` for a value that breaks a rule.
#[pyclass(module = "stewart._core")]
pub struct Simulation {
    inner: CoreSimulation,
}

#[pymethods]
impl Simulation {
    #[new]
    fn new(
        #[pyo3(from_py_with = platform_arg)] platform: PyRef<'_, Platform>,
        #[pyo3(from_py_with = arg::string::scenario_json)] scenario_json: &str,
    ) -> PyResult<Self> {
        let scenario = Scenario::from_json(scenario_json).map_err(|e| to_py(&e, "scenario"))?;
        let inner =
            CoreSimulation::new(platform.model(), scenario).map_err(|e| to_py(&e, "scenario"))?;
        Ok(Self { inner })
    }

    /// Runs controller samples up to simulated time `until` (s) or the end, lock released.
    fn advance(
        &mut self,
        py: Python<'_>,
        #[pyo3(from_py_with = arg::num::until)] until: f64,
    ) -> PyResult<()> {
        let inner = &mut self.inner;
        py.detach(|| inner.advance_to(until))
            .map_err(|e| to_py(&e, "simulation"))
    }

    /// Simulated time of the next sample, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time_s()
    }

    /// Whether the run is complete.
    #[getter]
    fn done(&self) -> bool {
        self.inner.done()
    }

    /// `(samples run, samples in all)`.
    #[getter]
    fn progress(&self) -> (usize, usize) {
        self.inner.progress()
    }

    /// The supervisor's recorded events, oldest first (the last 64): `(time s, cause, state)`,
    /// cause and state as snake_case names (`"contact_force_limit"`, `"stopping"`).
    fn events(&self) -> Vec<(f64, String, String)> {
        events_py(self.inner.supervisor().events())
    }

    /// The log so far as a (rows, columns) float array; see `log_columns()`.
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.inner.columns();
        let rows = self.inner.log().len() / n;
        PyArray1::from_slice(py, self.inner.log()).reshape(vec![rows, n])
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
    Ok(())
}
