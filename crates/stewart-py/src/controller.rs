//! `Controller`: the supervised compliance controller, one sample per call, for a machine
//! driven from Python (or a recording replayed). The supervisor, not this wrapper, reacts to
//! NaN or implausible measurements: only their shapes are checked here. References are the
//! caller's own values and are refused (`InputError`) when not finite or not a rotation.

use crate::arrays::{arg, flag, float_array, list_of, wrong_type, Arg};
use crate::errors::{input, reading_error, to_py};
use crate::orientation::rotation_row;
use crate::platform::{platform_arg, Platform};
use crate::simulation::{events_py, snake};
use nalgebra::{Vector3, Vector6};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use stewart_core::config::ControllerConfig;
use stewart_core::controller::supervisor::SupervisedController;
use stewart_core::controller::ControllerInputs;
use stewart_core::{PerLeg, Pose};

/// Reads a float array of exactly `shape`; NaN and infinity pass (the supervisor reacts).
fn values(obj: &Bound<'_, PyAny>, name: &str, shape: &[usize]) -> PyResult<Vec<f64>> {
    let arr = float_array(obj, name)?;
    if arr.shape() != shape {
        return Err(input(format!(
            "`{name}` must have shape {shape:?}, got {:?}",
            arr.shape()
        )));
    }
    Ok(arr.readonly().as_array().iter().copied().collect())
}

/// The supervised compliance controller of a platform, one sample per `update`.
///
/// `Controller(platform, config_json)`: `config_json` holds the `controller`, `impedance`,
/// `estimator` and `supervisor` sections of a scenario (`stewart.controller.load_controller`
/// reads them from a TOML file). Raises `ParameterError` naming the field.
#[pyclass(module = "stewart._core")]
pub struct Controller {
    inner: SupervisedController,
}

#[pymethods]
impl Controller {
    #[new]
    fn new(
        #[pyo3(from_py_with = platform_arg)] platform: PyRef<'_, Platform>,
        #[pyo3(from_py_with = arg::string::config_json)] config_json: &str,
    ) -> PyResult<Self> {
        // A field the reader could not take is the configuration's, not a platform file's.
        let config = ControllerConfig::from_json(config_json)
            .map_err(|e| reading_error(&e, "controller config"))?;
        let inner = config
            .supervised(platform.model())
            .map_err(|e| to_py(&e, "controller config"))?;
        Ok(Self { inner })
    }

    /// One sample. `time` s (finite, >= 0); `leg_lengths` (6,) m from the encoders; `motor_currents` (6,) A
    /// averaged over the period; `leg_rates` (6,) m/s, the drives' velocities at the sample
    /// (required with `estimator.accelerations = "drive_velocities"`; else zeros if absent,
    /// read as legs at rest by the enable check);
    /// the reference `position` (3,) m and `rotation` (3, 3) (default: home), `twist` and
    /// `twist_rate` (6,) (default: zero); `drive_fault` the drives' fault flag.
    ///
    /// Returns a dict: `leg_position_cmd`, `leg_velocity_cmd` and `leg_acceleration_cmd` (6,)
    /// for the drives,
    /// `commanding` (false, and the commands NaN, only before the first valid measurement:
    /// then send nothing), `state`
    /// (the supervisor's), `ran` (whether the controller ran this sample), and when it ran
    /// `wrench_est` (6,) N and N m (base frame, about the platform origin),
    /// `position_measured` (3,), `rotation_measured` (3, 3), `contact`, `warming_up` (the
    /// adaptation's warm-up: compliance off, the estimate's limits not yet acting), `clamped`, and
    /// `wrench_gated` (6,): the estimate through the contact gate, what the admittance saw, and
    /// `wrench_sigma` (6,): one standard deviation of the estimate (inf until it is ready);
    /// on the sample an estimate limit stopped the platform, `stop_wrench` (6,) N and N m: the
    /// estimate that tripped it (`ran` is false then).
    #[pyo3(signature = (time, leg_lengths, motor_currents, leg_rates = None, position = None, rotation = None, twist = None, twist_rate = None, drive_fault = false))]
    #[allow(clippy::too_many_arguments)]
    fn update<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        #[pyo3(from_py_with = arg::num::time)] time: f64,
        leg_lengths: &Bound<'py, PyAny>,
        motor_currents: &Bound<'py, PyAny>,
        leg_rates: Option<&Bound<'py, PyAny>>,
        position: Option<&Bound<'py, PyAny>>,
        rotation: Option<&Bound<'py, PyAny>>,
        twist: Option<&Bound<'py, PyAny>>,
        twist_rate: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = arg::yes_no::drive_fault)] drive_fault: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        // (The core takes a non-finite time as a sample that did not arrive, as a machine's
        // clock fault would be; from Python it is a mistake to name.) The one rule of every
        // time the controller takes: a negative one passed here, and then the controller could
        // not be stopped, reset or told of an overrun at its own clock's time.
        finite_time(time)?;
        let reference =
            |o: Option<&Bound<'py, PyAny>>, name: &'static str| -> PyResult<Vector6<f64>> {
                Ok(match o {
                    Some(v) => Vector6::from_column_slice(Arg::single(v, name, &[6])?.row(0)),
                    None => Vector6::zeros(),
                })
            };
        // Every argument is read before the controller is borrowed for the sample: reading one
        // can run Python code (an `__array__`, a pandas Series), during which another thread's
        // `request_stop` found the controller borrowed and raised, the stop lost.
        let (home, needs_rates) = {
            let this = slf.borrow();
            let c = this.inner.controller();
            (c.model().home, c.params().estimator.use_drive_velocities)
        };
        let pos = match position {
            Some(p) => Vector3::from_column_slice(Arg::single(p, "position", &[3])?.row(0)),
            None => home.position_base,
        };
        let rot = match rotation {
            Some(r) => rotation_row(&Arg::single(r, "rotation", &[3, 3])?, 0, false)?,
            None => home.rotation,
        };
        let inputs = ControllerInputs {
            time_s: time,
            leg_lengths_m: PerLeg::from_column_slice(&values(leg_lengths, "leg_lengths", &[6])?),
            motor_currents_a: PerLeg::from_column_slice(&values(
                motor_currents,
                "motor_currents",
                &[6],
            )?),
            leg_rates_m_s: match leg_rates {
                Some(v) => PerLeg::from_column_slice(&values(v, "leg_rates", &[6])?),
                // The estimator would read zeros as the drives' velocities, and every motion
                // as a force.
                None if needs_rates => {
                    return Err(input(
                        "leg_rates: required: the estimator takes its accelerations from the \
                         drives' velocities (estimator.accelerations = \"drive_velocities\")"
                            .to_string(),
                    ))
                }
                None => PerLeg::zeros(),
            },
            pose_ref: Pose::new(pos, rot),
            twist_ref: reference(twist, "twist")?,
            twist_rate_ref: reference(twist_rate, "twist_rate")?,
        };
        // No Python code runs while borrowed: no other thread can find it so.
        let out = slf.borrow_mut().inner.update(&inputs, drive_fault);
        let d = PyDict::new(py);
        d.set_item(
            "leg_position_cmd",
            PyArray1::from_slice(py, out.leg_position_cmd_m.as_slice()),
        )?;
        d.set_item(
            "leg_velocity_cmd",
            PyArray1::from_slice(py, out.leg_velocity_cmd_m_s.as_slice()),
        )?;
        d.set_item(
            "leg_acceleration_cmd",
            PyArray1::from_slice(py, out.leg_acceleration_cmd_m_s2.as_slice()),
        )?;
        d.set_item("commanding", out.commanding)?;
        let limited = PyDict::new(py);
        let l = out.limited;
        for (k, v) in [
            ("rate", l.rate),
            ("position", l.position),
            ("velocity", l.velocity),
            ("acceleration", l.acceleration),
            ("emergency_brake", l.emergency_brake),
        ] {
            limited.set_item(k, v)?;
        }
        d.set_item("limited", limited)?;
        d.set_item("state", snake(&format!("{:?}", out.state)))?;
        d.set_item("ran", out.controller.is_some())?;
        if let Some(w) = out.stop_wrench {
            d.set_item("stop_wrench", PyArray1::from_slice(py, w.as_slice()))?;
        }
        if let Some(c) = out.controller {
            d.set_item(
                "wrench_est",
                PyArray1::from_slice(py, c.wrench_est.as_slice()),
            )?;
            d.set_item(
                "position_measured",
                PyArray1::from_slice(py, c.pose_measured.position_base.as_slice()),
            )?;
            let r = c.pose_measured.rotation.matrix().transpose();
            let rows: Vec<f64> = r.as_slice().to_vec();
            d.set_item(
                "rotation_measured",
                PyArray1::from_vec(py, rows).reshape(vec![3, 3])?,
            )?;
            d.set_item("contact", c.contact)?;
            d.set_item("warming_up", c.warming_up)?;
            d.set_item("clamped", c.clamped)?;
            d.set_item(
                "wrench_gated",
                PyArray1::from_slice(py, c.wrench_gated.as_slice()),
            )?;
            d.set_item(
                "wrench_sigma",
                PyArray1::from_slice(py, c.wrench_sigma.as_slice()),
            )?;
        }
        Ok(d)
    }

    /// The supervisor's state (`"ready"`, `"running"`, `"holding"`, `"stopping"`,
    /// `"stopped"`, `"fault"`).
    #[getter]
    fn state(&self) -> String {
        snake(&format!("{:?}", self.inner.state()))
    }

    /// The controller's period, s.
    #[getter]
    fn period(&self) -> f64 {
        self.inner.controller().params().period_s
    }

    /// Whether `update` needs `leg_rates`: the estimator takes its accelerations from the
    /// drives' velocities (`estimator.accelerations = "drive_velocities"`).
    #[getter]
    fn needs_leg_rates(&self) -> bool {
        self.inner
            .controller()
            .params()
            .estimator
            .use_drive_velocities
    }

    /// What the estimator's online adaptation has learnt per leg, beyond the platform file:
    /// `coulomb` (6,) N, `viscous` (6,) N s/m, `offset` (6,) N (a constant leg force), `stribeck` (6,) N (a
    /// Stribeck friction at the file's Stribeck velocity), and `static_split` (6,) N (the tare's share that is a constant leg force, not a wrench), and
    /// `load_mass` (3,) kg (the inertia of the load the start tare found, along the base axes).
    #[getter]
    fn adaptation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let estimator = self.inner.controller().estimator();
        crate::estimation::adaptation_dict(
            py,
            &estimator.corrections(),
            &estimator.static_split(),
            &estimator.load_inertia_kg().into(),
        )
    }

    /// The lag of the drives' velocities behind their positions (`estimator.velocity_lag`,
    /// docs/estimation.md): `applied` (s, what the last update corrected), `measured` (s, the
    /// online least-squares lag, NaN before any motion) and `std` (s, its standard error).
    #[getter]
    fn velocity_lag<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let lag = self.inner.controller().estimator().velocity_lag();
        let (measured, std) = lag.measured_s();
        let d = PyDict::new(py);
        d.set_item("applied", lag.applied_s())?;
        d.set_item("measured", measured)?;
        d.set_item("std", std)?;
        Ok(d)
    }

    /// Overruns reported in all.
    #[getter]
    fn overrun_count(&self) -> u64 {
        self.inner.overrun_count()
    }

    /// The bounds every command sent is kept inside: `min_length`, `max_length` (m, the
    /// stroke less the margin), `velocity` (m/s), `acceleration` (m/s^2).
    #[getter]
    fn command_bounds(&self) -> std::collections::HashMap<&'static str, f64> {
        let b = self.inner.command_bounds();
        [
            ("min_length", b.min_length_m),
            ("max_length", b.max_length_m),
            ("velocity", b.velocity_m_s),
            ("acceleration", b.acceleration_m_s2),
        ]
        .into_iter()
        .collect()
    }

    /// Samples each limit acted on since construction: `rate`, `position`, `velocity`,
    /// `acceleration`, `emergency_brake`, `reference_unreachable`.
    #[getter]
    fn limit_counts(&self) -> std::collections::HashMap<&'static str, u64> {
        let c = self.inner.limit_counts();
        [
            ("rate", c.rate),
            ("position", c.position),
            ("velocity", c.velocity),
            ("acceleration", c.acceleration),
            ("emergency_brake", c.emergency_brake),
            ("reference_unreachable", c.reference_unreachable),
        ]
        .into_iter()
        .collect()
    }

    /// The recorded events, oldest first (the last 64): `(time s, cause, state)`.
    fn events(&self) -> Vec<(f64, String, String)> {
        events_py(self.inner.events())
    }

    /// Requests a controlled stop at `time` (s).
    fn request_stop(
        slf: &Bound<'_, Self>,
        #[pyo3(from_py_with = arg::num::time)] time: f64,
    ) -> PyResult<()> {
        finite_time(time)?;
        slf.borrow_mut().inner.request_stop(time);
        Ok(())
    }

    /// Reports the drives at their current limit over the period the next sample's currents
    /// cover (call before that update): `legs`, six `True`/`False`, leg 1 first, e.g.
    /// `Cia402Master.current_limited` (each drive's statusword bit 11, internal limit active).
    /// A saturated drive's current does not tell the force: the supervisor records the event
    /// `current_limit` at the first of a run of them, and `max_consecutive_faults` in a row stop
    /// the platform (`persistent_fault`).
    fn report_current_limit(slf: &Bound<'_, Self>, legs: &Bound<'_, PyAny>) -> PyResult<()> {
        if legs.is_instance_of::<pyo3::types::PyDict>() {
            // (A dict iterates its keys: "`legs[0]` must be True or False, got int".)
            return Err(wrong_type(legs, "legs", "six True or False, leg 1 first"));
        }
        let flags = list_of(legs, "legs", "six True or False, leg 1 first", flag)?;
        if flags.len() != 6 {
            return Err(input(format!(
                "`legs` must be six True or False (leg 1 first), got {}",
                flags.len()
            )));
        }
        let mask = (0..6).fold(0u8, |m, i| m | ((flags[i] as u8) << i));
        slf.borrow_mut().inner.report_current_limit(mask);
        Ok(())
    }

    /// Reports that the last cycle overran its deadline (call before the next update). Raises
    /// `InputError` for a time that is not finite and >= 0 s (the event log records it).
    fn report_overrun(
        slf: &Bound<'_, Self>,
        #[pyo3(from_py_with = arg::num::time)] time: f64,
    ) -> PyResult<()> {
        finite_time(time)?;
        slf.borrow_mut().inner.report_overrun(time);
        Ok(())
    }

    /// Explicit reset at `time` (s) after a stop or a fault: back to Ready; the next update starts from the
    /// measured legs. Raises `InputError` while the machine is commanded (running, holding,
    /// stopping): request a stop first.
    fn reset(
        slf: &Bound<'_, Self>,
        #[pyo3(from_py_with = arg::num::time)] time: f64,
    ) -> PyResult<()> {
        finite_time(time)?;
        let result = slf.borrow_mut().inner.reset(time);
        result.map_err(|e| to_py(&e, ""))
    }
}

/// A time the event log records: finite and >= 0 s (NaN, inf and -5 were recorded as given).
fn finite_time(time: f64) -> PyResult<()> {
    if time.is_finite() && time >= 0.0 {
        Ok(())
    } else {
        Err(crate::errors::input(format!(
            "`time` must be finite and >= 0 s, got {time}"
        )))
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()
}
