//! `estimate_wrench`: a wrench observer over recorded arrays, with the Python lock released.

use crate::arrays::{arg, Arg};
use crate::errors::{input, to_py, ParameterError};
use crate::platform::{platform_arg, Platform};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use stewart_core::config::{AccelerationSpec, AdaptationSpec, EstimatorSpec, MethodSpec};
use stewart_core::controller::adaptation::LegCorrection;
use stewart_core::controller::machine_scale::MachineScale;
use stewart_core::recording::{estimate_recording, median_interval_s, RecordingSettings};
use stewart_core::{Error, PerLeg, Pose};

fn rows6(a: &Arg, n: usize) -> Vec<PerLeg> {
    (0..n)
        .map(|k| PerLeg::from_column_slice(a.row(k)))
        .collect()
}

/// A recording given as arrays, checked: `(times, leg lengths, currents, leg rates)`.
type Samples = (Vec<f64>, Vec<PerLeg>, Vec<PerLeg>, Option<Vec<PerLeg>>);

fn samples(
    time: &Bound<'_, PyAny>,
    leg_lengths: &Bound<'_, PyAny>,
    currents: &Bound<'_, PyAny>,
    leg_rates: Option<&Bound<'_, PyAny>>,
) -> PyResult<Samples> {
    let t = Arg::new(time, "time", &[])?;
    let l = Arg::new(leg_lengths, "leg_lengths", &[6])?;
    let c = Arg::new(currents, "currents", &[6])?;
    let r = leg_rates
        .map(|x| Arg::new(x, "leg_rates", &[6]))
        .transpose()?;
    let n = t.flat().len();
    if t.lead().len() != 1
        || l.lead() != [n]
        || c.lead() != [n]
        || r.as_ref().is_some_and(|a| a.lead() != [n])
    {
        // Each array's whole shape, as numpy writes it: `(20001, 1)`, `(20001, 6)`.
        let shape = |lead: &[usize], inner: &[usize]| {
            let dims: Vec<String> = lead.iter().chain(inner).map(|d| d.to_string()).collect();
            match dims.len() {
                1 => format!("({},)", dims[0]),
                _ => format!("({})", dims.join(", ")),
            }
        };
        let rates = r.as_ref().map_or(String::new(), |a| {
            format!(", leg_rates {}", shape(a.lead(), &[6]))
        });
        return Err(input(format!(
            "need time (n,), leg_lengths (n, 6), currents (n, 6){}; got time {}, leg_lengths {}, currents {}{rates}",
            if r.is_some() { ", leg_rates (n, 6)" } else { "" },
            shape(t.lead(), &[]),
            shape(l.lead(), &[6]),
            shape(c.lead(), &[6]),
        )));
    }
    l.check_range(1e-3, 100.0, "must be leg lengths in (1e-3, 100] m")?;
    c.check_range(-1e4, 1e4, "must be currents within +-1e4 A")?;
    let rates = r.as_ref().map(|a| rows6(a, n));
    Ok((t.flat().to_vec(), rows6(&l, n), rows6(&c, n), rates))
}

/// External wrench from recorded leg lengths and motor currents.
///
/// `time` (n,) s strictly increasing (jitter and gaps allowed), `leg_lengths` (n, 6) m,
/// `currents` (n, 6) A (the drives' period averages), optional `leg_rates` (n, 6) m/s (the
/// drives' velocities). `method` is `"momentum"` (observer of bandwidth `bandwidth` rad/s),
/// `"kalman"` (external force as a random walk of density `force_noise` N^2/s in the state) or
/// `"paper"` (Kalman filter on the current residual with `process_noise` A^2/s). The force
/// settings left `None` follow the machine as in the loop (`controller::machine_scale`, the
/// force scale `F` of the platform file): `contact_on` `F / 2` (10 N on the reference
/// platform), `contact_off` half of `contact_on`, `force_noise` 3e3 N^2/s times `(F / 20 N)^2`,
/// `process_noise` the loop's default. Returns a dict of `wrench` (n, 6) N and
/// N m (base frame, about the platform origin), `sigma` (n, 6) one standard deviation, `contact`
/// (n,) bool with hysteresis `contact_on` / `contact_off` N on the force low-passed with time
/// constant `contact_filter` s (0: raw), `valid` (n,) bool (false until ready,
/// after gaps, and above `condition_limit`), `gaps` (indices after which data was missing), and
/// `adaptation`: what the online adaptation had learnt by the last sample, as
/// `Controller.adaptation` gives it (`coulomb`, `viscous`, `offset`, `static_split`, (6,) each).
/// With `tare_at` (s), the mean estimate over the `tare_window` seconds before it is subtracted
/// from then on (the platform at rest and unloaded there). With `adapt` (default), friction
/// and offsets are adapted online while free (`controller::adaptation`), as in the loop; for
/// the first `warmup` seconds (default 0) nothing freezes it: the recording must be free of
/// contact then (a machine far from its file reads its model error as a force above the freeze
/// level, and would otherwise never adapt). A tare taken while the legs move keeps the share of
/// the friction error it took with the legs, as the adaptation learns it. `adaptation` (a
/// dict) sets any key of the controller's `estimator.adaptation` section (docs/formats.md:
/// `lookback`, `static_split`, `time_constant`, ...), read by the same reader as the loop's;
/// `adapt` and `warmup` are its `enabled` and `warmup`, and giving one both ways is refused.
/// The contact levels are raised to `noise_sigmas` times the rms magnitude of the force
/// estimate's own deviation, as in the loop (`None`: the loop's default, the section's
/// `estimator.noise_sigmas`; 0: the fixed levels only). `reference` (n, 6), the pose reference
/// the machine followed (`x, y, z` m and ZXZ Euler angles rad, base frame, the recording's
/// `ref_*` columns): as in the loop, the adaptation then learns a leg only while the
/// reference's own motion moves it (without it, every leg that moves: a recording of a
/// platform held at one pose and pushed has its yield learnt as friction). `current_lag` (s;
/// 0: none): the time constant of the drives' filter on the current they report, undone by
/// inverting the filter as in the loop (`estimator.current_lag`: at most twice the
/// recording's median interval, and only where that is up to 5 ms).
#[pyfunction]
#[pyo3(signature = (platform, time, leg_lengths, currents, method = "momentum", leg_rates = None, bandwidth = None, process_noise = None, force_noise = None, current_noise_std = None, contact_on = None, contact_off = None, contact_filter = 0.02, condition_limit = 1e3, gap_factor = 5.0, tare_at = None, tare_window = 0.2, adapt = None, warmup = None, noise_sigmas = None, adaptation = None, reference = None, current_lag = 0.0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn estimate_wrench<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = platform_arg)] platform: PyRef<'py, Platform>,
    time: &Bound<'py, PyAny>,
    leg_lengths: &Bound<'py, PyAny>,
    currents: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::string::method)] method: &str,
    leg_rates: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = arg::opt_num::bandwidth)] bandwidth: Option<f64>,
    #[pyo3(from_py_with = arg::opt_num::process_noise)] process_noise: Option<f64>,
    #[pyo3(from_py_with = arg::opt_num::force_noise)] force_noise: Option<f64>,
    #[pyo3(from_py_with = arg::opt_num::current_noise_std)] current_noise_std: Option<f64>,
    #[pyo3(from_py_with = arg::opt_num::contact_on)] contact_on: Option<f64>,
    #[pyo3(from_py_with = arg::opt_num::contact_off)] contact_off: Option<f64>,
    #[pyo3(from_py_with = arg::num::contact_filter)] contact_filter: f64,
    #[pyo3(from_py_with = arg::num::condition_limit)] condition_limit: f64,
    #[pyo3(from_py_with = arg::num::gap_factor)] gap_factor: f64,
    #[pyo3(from_py_with = arg::opt_num::tare_at)] tare_at: Option<f64>,
    #[pyo3(from_py_with = arg::num::tare_window)] tare_window: f64,
    #[pyo3(from_py_with = arg::opt_flag::adapt)] adapt: Option<bool>,
    #[pyo3(from_py_with = arg::opt_num::warmup)] warmup: Option<f64>,
    #[pyo3(from_py_with = arg::opt_num::noise_sigmas)] noise_sigmas: Option<f64>,
    adaptation: Option<&Bound<'py, PyAny>>,
    reference: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = arg::num::current_lag)] current_lag: f64,
) -> PyResult<Bound<'py, PyDict>> {
    if !(tare_window.is_finite() && tare_window >= 0.0) {
        return Err(input(format!(
            "`tare_window` must be finite and >= 0 s, got {tare_window}"
        )));
    }
    // (name, value, unit, whether 0 is allowed)
    for (name, value, unit, zero_ok) in [
        ("tare_at", tare_at, "s", false),
        ("contact_on", contact_on, "N", true),
        ("contact_off", contact_off, "N", true),
        ("current_noise_std", current_noise_std, "A", false),
    ] {
        if let Some(v) = value {
            if !(v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0))) {
                let bound = if zero_ok { ">= 0" } else { "> 0" };
                return Err(ParameterError::new_err(format!(
                    "`{name}` must be finite and {bound} {unit}, got {v}"
                )));
            }
        }
    }
    let (times, lengths, cur, rates) = samples(time, leg_lengths, currents, leg_rates)?;
    let n = times.len();
    let reference = match reference {
        Some(r) => {
            let a = Arg::new(r, "reference", &[6])?;
            if a.lead() != [n] {
                return Err(input(format!(
                    "`reference` must be (n, 6) with n = {n} (the recording's samples), got {:?}",
                    a.lead()
                )));
            }
            if !a.flat().iter().all(|v| v.is_finite()) {
                return Err(input("`reference` must be finite".into()));
            }
            Some(
                (0..n)
                    .map(|k| {
                        let r = a.row(k);
                        Pose::from_euler_zxz([r[0], r[1], r[2]], [r[3], r[4], r[5]])
                    })
                    .collect::<Vec<_>>(),
            )
        }
        None => None,
    };
    let model = platform.model();
    let method = match method {
        "momentum" => MethodSpec::Momentum,
        "kalman" => MethodSpec::Kalman,
        "paper" => MethodSpec::Paper,
        other => {
            return Err(input(format!(
                "unknown method {other:?}; use \"momentum\", \"kalman\" or \"paper\""
            )))
        }
    };
    let adaptation = adaptation_spec(adaptation, adapt, warmup)?;
    let defaults = EstimatorSpec::default();
    let noise_std = current_noise_std.unwrap_or(model.params.sensing.current_noise_std.max(1e-6));
    // Absent force settings are the machine's scale's, as in the loop (`machine_scale`); the
    // Kalman filter's force density offline is the 1 kHz one at every rate, as it always was.
    let scale = MachineScale::of(&model.params);
    let contact_on = contact_on.unwrap_or(scale.contact_threshold_n());
    let contact_off = contact_off.unwrap_or(0.5 * contact_on);
    let force_noise = force_noise.unwrap_or(3e3 * scale.force_ratio() * scale.force_ratio());
    let spec = EstimatorSpec {
        method,
        current_process_noise: process_noise,
        // Absent: the loop's rule at the recording's rate (50 rad/s, at most 0.15 / period).
        bandwidth,
        force_noise: Some(force_noise),
        current_measurement_noise: Some(noise_std * noise_std),
        contact_threshold: Some(contact_on),
        contact_filter,
        noise_sigmas: noise_sigmas.unwrap_or(defaults.noise_sigmas),
        accelerations: if rates.is_some() {
            AccelerationSpec::DriveVelocities
        } else {
            AccelerationSpec::Positions
        },
        adaptation,
        current_lag,
        ..defaults
    };
    let settings = RecordingSettings {
        observer: RecordingSettings::from_estimator(
            &spec,
            median_interval_s(&times),
            &model.params,
            contact_off,
            condition_limit,
        ),
        gap_factor,
        tare_at_s: tare_at,
        tare_window_s: tare_window,
    };
    let est = py
        .detach(|| {
            estimate_recording(
                model,
                &times,
                &lengths,
                &cur,
                rates.as_deref(),
                reference.as_deref(),
                &settings,
            )
        })
        .map_err(|e| to_py(&e, ""))?;
    let mut w: Vec<f64> = Vec::with_capacity(6 * n);
    let mut s: Vec<f64> = Vec::with_capacity(6 * n);
    let mut contact = Vec::with_capacity(n);
    let mut valid = Vec::with_capacity(n);
    for o in &est.outputs {
        w.extend(o.wrench_base.iter());
        s.extend(o.sigma_base.iter());
        contact.push(o.contact);
        valid.push(o.valid);
    }
    let dict = PyDict::new(py);
    dict.set_item("wrench", PyArray1::from_vec(py, w).reshape(vec![n, 6])?)?;
    dict.set_item("sigma", PyArray1::from_vec(py, s).reshape(vec![n, 6])?)?;
    dict.set_item("contact", PyArray1::from_vec(py, contact))?;
    dict.set_item("valid", PyArray1::from_vec(py, valid))?;
    dict.set_item("gaps", est.gaps)?;
    dict.set_item(
        "adaptation",
        adaptation_dict(py, &est.corrections, &est.static_split, &est.load_mass_kg)?,
    )?;
    Ok(dict)
}

/// What an online adaptation learnt per leg, beyond the platform file, as a dict: `coulomb`
/// (6,) N, `viscous` (6,) N s/m, `offset` (6,) N (a constant leg force), `stribeck` (6,) N (a Stribeck friction at the
/// file's Stribeck velocity), `static_split` (6,) N
/// (the tare's share that is a constant leg force, not a wrench), and `load_mass` (3,) kg (the
/// tared load's inertia along the base axes). `Controller.adaptation` and `estimate_wrench`'s
/// `adaptation`.
pub(crate) fn adaptation_dict<'py>(
    py: Python<'py>,
    learnt: &[LegCorrection; 6],
    split: &PerLeg,
    load_mass_kg: &[f64; 3],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let column = |f: fn(&LegCorrection) -> f64| -> Vec<f64> { learnt.iter().map(f).collect() };
    d.set_item("coulomb", PyArray1::from_vec(py, column(|c| c.coulomb_n)))?;
    d.set_item(
        "viscous",
        PyArray1::from_vec(py, column(|c| c.viscous_n_s_m)),
    )?;
    d.set_item("offset", PyArray1::from_vec(py, column(|c| c.offset_n)))?;
    d.set_item("stribeck", PyArray1::from_vec(py, column(|c| c.stribeck_n)))?;
    d.set_item(
        "static_split",
        PyArray1::from_vec(py, split.iter().copied().collect()),
    )?;
    d.set_item("load_mass", PyArray1::from_vec(py, load_mass_kg.to_vec()))?;
    Ok(d)
}

/// The `estimator.adaptation` section for a recording: the dict `adaptation` read by the
/// section's reader (its JSON, as a scenario's), with `adapt` as `enabled` and `warmup` as
/// `warmup` if given (a key given both ways is refused, naming both).
fn adaptation_spec(
    adaptation: Option<&Bound<'_, PyAny>>,
    adapt: Option<bool>,
    warmup: Option<f64>,
) -> PyResult<AdaptationSpec> {
    let mut spec = match adaptation {
        None => AdaptationSpec::default(),
        Some(obj) if obj.is_none() => AdaptationSpec::default(),
        Some(obj) => {
            let dict = obj
                .cast::<PyDict>()
                .map_err(|_| crate::arrays::wrong_type(obj, "adaptation", "a dict"))?;
            for (key, given) in [("enabled", "adapt"), ("warmup", "warmup")] {
                let shorthand = if key == "enabled" {
                    adapt.is_some()
                } else {
                    warmup.is_some()
                };
                if shorthand && dict.contains(key)? {
                    return Err(input(format!(
                        "`{given}` and `adaptation[\"{key}\"]` set the same setting: give one"
                    )));
                }
            }
            // The values as the scenario file's reader sees them: a number (numpy's too) as a
            // float, `inf` as the largest float (refused where it is no value, naming the
            // field), NaN refused here naming the field (JSON has no NaN: the parser's "expected
            // value at column 14" named nothing).
            let clean = PyDict::new(obj.py());
            for (key, value) in dict.iter() {
                let is_bool = value.is_instance_of::<pyo3::types::PyBool>()
                    || matches!(value.get_type().name()?.to_str()?, "bool_" | "bool");
                if is_bool {
                    clean.set_item(&key, value.is_truthy()?)?;
                } else if value.is_instance_of::<pyo3::types::PyString>() {
                    clean.set_item(&key, value)?;
                } else if let Ok(v) = value.extract::<f64>() {
                    if v.is_nan() {
                        return Err(ParameterError::new_err(format!(
                            "`estimator.adaptation.{key}` = NaN: must be a number"
                        )));
                    }
                    clean.set_item(
                        &key,
                        if v.is_finite() {
                            v
                        } else {
                            f64::MAX.copysign(v)
                        },
                    )?;
                } else {
                    clean.set_item(&key, value)?;
                }
            }
            let json: String = obj
                .py()
                .import("json")?
                .call_method1("dumps", (clean,))
                .map_err(|e| {
                    crate::arrays::wrong_type(
                        obj,
                        "adaptation",
                        &format!("a dict of numbers and booleans ({e})"),
                    )
                })?
                .extract()?;
            AdaptationSpec::from_json(&json).map_err(|e| match e {
                // Not a platform file: name the section's field as a scenario's would be.
                Error::File { path, message } => {
                    let field = if path.is_empty() {
                        "estimator.adaptation".to_string()
                    } else {
                        format!("estimator.adaptation.{path}")
                    };
                    ParameterError::new_err(format!("`{field}`: {message}"))
                }
                other => to_py(&other, "estimator.adaptation"),
            })?
        }
    };
    if let Some(a) = adapt {
        spec.enabled = a;
    }
    if let Some(w) = warmup {
        spec.warmup = w;
    }
    Ok(spec)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(estimate_wrench, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(identify_stribeck_grid, m)?)?;
    m.add_function(wrap_pyfunction!(adapted_platform_toml, m)?)
}

/// The text of a calibrated platform file holding what an online adaptation learnt beyond
/// `platform`: its `[calibration]` section with per-leg Coulomb and viscous friction and current
/// offset the file's plus the corrections (`controller::adaptation::calibrated_params`), K_t
/// factors and payload the file's.
///
/// `coulomb` (6,) N, `viscous` (6,) N s/m and `offset` (6,) N (a constant leg force, entered
/// as a current offset through each leg's force per ampere), and optionally `stribeck` (6,) N
/// (the Stribeck friction learnt at the file's Stribeck velocity, added to the file's per leg;
/// none or all zeros: the file's Stribeck term as it is), as `Controller.adaptation` and the
/// `adapt_*` log columns give them. The text is read back by the platform reader before it
/// is returned. Raises `InputError` for an argument of the wrong shape or not finite,
/// `ParameterError` naming the field (`calibration.coulomb_friction`, leg 3, say) for a result
/// the reader would refuse.
#[pyfunction]
#[pyo3(signature = (platform, coulomb, viscous, offset, stribeck = None))]
pub(crate) fn adapted_platform_toml(
    #[pyo3(from_py_with = platform_arg)] platform: PyRef<'_, Platform>,
    coulomb: &Bound<'_, PyAny>,
    viscous: &Bound<'_, PyAny>,
    offset: &Bound<'_, PyAny>,
    stribeck: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    use stewart_core::controller::adaptation::{calibrated_params, LegCorrection};
    let mut columns = [[0.0; 6]; 4];
    let given = [
        (Some(coulomb), "coulomb"),
        (Some(viscous), "viscous"),
        (Some(offset), "offset"),
        (stribeck, "stribeck"),
    ];
    for (column, (obj, name)) in columns.iter_mut().zip(given) {
        // No `stribeck`: its column stays zero (the file's Stribeck term as it is).
        let Some(obj) = obj else { continue };
        let a = Arg::new(obj, name, &[6])?;
        if !a.lead().is_empty() {
            return Err(input(format!(
                "`{name}` must have shape (6,), not a batch of shape {:?}",
                a.lead()
            )));
        }
        column.copy_from_slice(a.row(0));
    }
    let corrections: [LegCorrection; 6] = core::array::from_fn(|i| LegCorrection {
        coulomb_n: columns[0][i],
        viscous_n_s_m: columns[1][i],
        offset_n: columns[2][i],
        stribeck_n: columns[3][i],
    });
    let params = calibrated_params(&platform.model().params, &corrections);
    let context = "adapted calibration: the calibrated platform file";
    let text =
        stewart_core::platform_file::params_to_toml(&params).map_err(|e| to_py(&e, context))?;
    // Never hand out a file the platform reader would refuse.
    stewart_core::platform_file::model_from_toml(&text).map_err(|e| to_py(&e, context))?;
    Ok(text)
}

/// Calibration from a recording of free motion: per-leg friction, current offset and
/// torque-constant factor, and the payload's mass and CoM, by linear least squares with the
/// spans showing contact rejected (a leg-force residual beyond the robust noise level) and the
/// parameters the recording does not excite held at their nominal values.
///
/// Arrays as for `estimate_wrench`, without velocities: the motion comes from centred
/// differences of the positions (the drives' velocities are noisier at the sample rate, and
/// noise in the regressor biases least squares). Returns a dict: `calibration` (`coulomb_friction`,
/// `viscous_friction`, `current_offset`, `torque_constant_scale`, six values each),
/// `payload_mass` kg, `payload_com` (3,) m in the platform frame, `current_lag` s (the
/// currents' lag behind the positions; positive: late), `current_shift` s (how much of it was
/// corrected before the fit: `lag_correction` below), `sample_interval` s
/// (median), `std` {name: one standard
/// deviation, 0 when held}, `vif` {name: variance inflation factor, NaN when held}, `held`
/// {name: (nominal value, reason)}, `rms_residual` A, `noise` A (robust), `autocorrelation`,
/// `r_squared`, `samples` (used), `samples_total`, `condition`, `used_spans` and
/// `rejected_spans` (lists of `(start, end)` s), `iterations`, and `platform_toml`: the text of
/// the calibrated platform file, read back by the platform reader before it is returned.
/// `band_filter` (s, 0 for none): the low-pass applied to every regressor column and to the
/// currents alike before the fit (`IdentifySettings::band_filter_s`). `stribeck_velocity` (m/s,
/// or None): fit each leg's Stribeck friction with this Stribeck velocity
/// (`IdentifySettings::stribeck_velocity_m_s`; the result's `calibration` then also holds
/// `stribeck_friction`, six values N, and `stribeck_velocity`); None holds the platform file's.
/// `lag_correction` (sample periods, at least 0, inf for never): a lag of the currents beyond
/// it is corrected, the currents shifted by it and the fit repeated
/// (`IdentifySettings::lag_correction_samples`).
/// Raises `ParameterError` or `InputError` when the recording does not excite the
/// parameters, shows contact in too much of it, or gives a result the reader refuses.
#[pyfunction]
#[pyo3(signature = (platform, time, leg_lengths, currents, reject_sigmas = 5.0, window = 0.1, margin = 0.2, min_kept_fraction = 0.5, max_vif = 1e4, max_noise_ratio = 1.5, band_filter = 0.01, lag_correction = 0.5, stribeck_velocity = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn identify<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = platform_arg)] platform: PyRef<'py, Platform>,
    time: &Bound<'py, PyAny>,
    leg_lengths: &Bound<'py, PyAny>,
    currents: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::num::reject_sigmas)] reject_sigmas: f64,
    #[pyo3(from_py_with = arg::num::window)] window: f64,
    #[pyo3(from_py_with = arg::num::margin)] margin: f64,
    #[pyo3(from_py_with = arg::num::min_kept_fraction)] min_kept_fraction: f64,
    #[pyo3(from_py_with = arg::num::max_vif)] max_vif: f64,
    #[pyo3(from_py_with = arg::num::max_noise_ratio)] max_noise_ratio: f64,
    #[pyo3(from_py_with = arg::num::band_filter)] band_filter: f64,
    #[pyo3(from_py_with = arg::num::lag_correction)] lag_correction: f64,
    #[pyo3(from_py_with = arg::opt_num::stribeck_velocity)] stribeck_velocity: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = identify_settings(
        [
            reject_sigmas,
            window,
            margin,
            min_kept_fraction,
            max_vif,
            max_noise_ratio,
            band_filter,
            lag_correction,
        ],
        stribeck_velocity,
    )?;
    let (times, lengths, cur, _) = samples(time, leg_lengths, currents, None)?;
    let model = platform.model();
    let id = py
        .detach(|| {
            stewart_core::calibration::identify_with(model, &times, &lengths, &cur, None, &settings)
        })
        .map_err(|e| to_py(&e, "identify"))?;
    identification_dict(py, model, &id, &settings)
}

/// `identify` once for each Stribeck velocity of `velocities` (m/s), as
/// `identify(..., stribeck_velocity=v)` for each, with the work that does not depend on it
/// (kinematics, dynamics and the payload's columns of every sample) done once: what
/// `stribeck="auto"` runs. Returns one entry per velocity, in order: the dict `identify` would
/// return, or the `StewartError` it would raise for that velocity alone (not raised). Raises
/// what `identify` raises for every velocity alike (a recording too short, a leg that never
/// moves both ways, bad settings or arrays).
#[pyfunction]
#[pyo3(signature = (platform, time, leg_lengths, currents, velocities, reject_sigmas = 5.0, window = 0.1, margin = 0.2, min_kept_fraction = 0.5, max_vif = 1e4, max_noise_ratio = 1.5, band_filter = 0.01, lag_correction = 0.5))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn identify_stribeck_grid<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = platform_arg)] platform: PyRef<'py, Platform>,
    time: &Bound<'py, PyAny>,
    leg_lengths: &Bound<'py, PyAny>,
    currents: &Bound<'py, PyAny>,
    velocities: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::num::reject_sigmas)] reject_sigmas: f64,
    #[pyo3(from_py_with = arg::num::window)] window: f64,
    #[pyo3(from_py_with = arg::num::margin)] margin: f64,
    #[pyo3(from_py_with = arg::num::min_kept_fraction)] min_kept_fraction: f64,
    #[pyo3(from_py_with = arg::num::max_vif)] max_vif: f64,
    #[pyo3(from_py_with = arg::num::max_noise_ratio)] max_noise_ratio: f64,
    #[pyo3(from_py_with = arg::num::band_filter)] band_filter: f64,
    #[pyo3(from_py_with = arg::num::lag_correction)] lag_correction: f64,
) -> PyResult<Bound<'py, PyList>> {
    let settings = identify_settings(
        [
            reject_sigmas,
            window,
            margin,
            min_kept_fraction,
            max_vif,
            max_noise_ratio,
            band_filter,
            lag_correction,
        ],
        None,
    )?;
    let v = Arg::new(velocities, "velocities", &[])?;
    if v.lead().len() != 1 {
        return Err(input(format!(
            "identify: `velocities` must be a 1-D sequence of Stribeck velocities in m/s, got shape {:?}",
            v.lead()
        )));
    }
    let velocities = v.flat().to_vec();
    let (times, lengths, cur, _) = samples(time, leg_lengths, currents, None)?;
    let model = platform.model();
    let fits = py
        .detach(|| {
            stewart_core::calibration::identify_stribeck_grid(
                model,
                &times,
                &lengths,
                &cur,
                None,
                &settings,
                &velocities,
            )
        })
        .map_err(|e| to_py(&e, "identify"))?;
    let out = PyList::empty(py);
    for (velocity, fit) in velocities.iter().zip(fits) {
        let settings = stewart_core::calibration::IdentifySettings {
            stribeck_velocity_m_s: Some(*velocity),
            ..settings
        };
        let entry = fit
            .map_err(|e| to_py(&e, "identify"))
            .and_then(|id| identification_dict(py, model, &id, &settings));
        match entry {
            Ok(dict) => out.append(dict)?,
            Err(err) => out.append(err.into_value(py))?,
        }
    }
    Ok(out)
}

/// The settings `identify` and `identify_stribeck_grid` share, checked: `[reject_sigmas,
/// window, margin, min_kept_fraction, max_vif, max_noise_ratio, band_filter,
/// lag_correction]` (see `identify`), and the Stribeck velocity to fit with (m/s, or None).
fn identify_settings(
    values: [f64; 8],
    stribeck_velocity: Option<f64>,
) -> PyResult<stewart_core::calibration::IdentifySettings> {
    let [reject_sigmas, window, margin, min_kept_fraction, max_vif, max_noise_ratio, band_filter, lag_correction] =
        values;
    // Infinity is a setting here: never correct.
    if !(lag_correction >= 0.0) {
        return Err(input(format!(
            "identify: `lag_correction` = {lag_correction} is out of range (at least 0 sample periods; inf: never)"
        )));
    }
    for (name, v, ok) in [
        ("reject_sigmas", reject_sigmas, reject_sigmas > 0.0),
        ("window", window, window >= 0.0),
        ("margin", margin, margin >= 0.0),
        (
            "min_kept_fraction",
            min_kept_fraction,
            (0.0..=1.0).contains(&min_kept_fraction),
        ),
        ("max_vif", max_vif, max_vif >= 1.0),
        ("max_noise_ratio", max_noise_ratio, max_noise_ratio > 0.0),
        ("band_filter", band_filter, band_filter >= 0.0),
    ] {
        if !(ok && v.is_finite()) {
            return Err(input(format!("identify: `{name}` = {v} is out of range")));
        }
    }
    Ok(stewart_core::calibration::IdentifySettings {
        reject_sigmas,
        window_s: window,
        margin_s: margin,
        min_kept_fraction,
        max_vif,
        max_noise_ratio,
        band_filter_s: band_filter,
        lag_correction_samples: lag_correction,
        stribeck_velocity_m_s: stribeck_velocity,
        ..stewart_core::calibration::IdentifySettings::default()
    })
}

/// The dict `identify` returns for one identification with `settings` (see `identify`),
/// with the calibrated platform file read back by the platform reader first.
fn identification_dict<'py>(
    py: Python<'py>,
    model: &stewart_core::Model,
    id: &stewart_core::calibration::Identification,
    settings: &stewart_core::calibration::IdentifySettings,
) -> PyResult<Bound<'py, PyDict>> {
    use stewart_core::calibration::{calibrated_params, HoldReason, PARAMETER_NAMES};
    let (stribeck_velocity, max_vif) = (settings.stribeck_velocity_m_s, settings.max_vif);
    let params = calibrated_params(&model.params, id);
    let text = stewart_core::platform_file::params_to_toml(&params).map_err(|e| to_py(&e, ""))?;
    // Never hand out a file the platform reader would refuse.
    stewart_core::platform_file::model_from_toml(&text)
        .map_err(|e| to_py(&e, "identify: the calibrated platform file"))?;
    let dict = PyDict::new(py);
    let cal = PyDict::new(py);
    cal.set_item("coulomb_friction", id.calibration.coulomb_friction.to_vec())?;
    cal.set_item("viscous_friction", id.calibration.viscous_friction.to_vec())?;
    cal.set_item("current_offset", id.calibration.current_offset.to_vec())?;
    cal.set_item(
        "torque_constant_scale",
        id.calibration.torque_constant_scale.to_vec(),
    )?;
    if let (Some(_), Some(st)) = (stribeck_velocity, id.calibration.stribeck_friction) {
        cal.set_item("stribeck_friction", st.to_vec())?;
        cal.set_item("stribeck_velocity", id.calibration.stribeck_velocity)?;
    }
    dict.set_item("calibration", cal)?;
    dict.set_item("payload_mass", id.payload_mass_kg)?;
    dict.set_item("payload_com", id.payload_com_platform_m.to_vec())?;
    dict.set_item("current_lag", id.current_lag_s)?;
    dict.set_item("current_shift", id.current_shift_s)?;
    dict.set_item("sample_interval", id.sample_interval_s)?;
    let std = PyDict::new(py);
    let vif = PyDict::new(py);
    for (k, name) in PARAMETER_NAMES.iter().enumerate() {
        std.set_item(*name, id.std[k])?;
        vif.set_item(*name, id.vif[k])?;
    }
    dict.set_item("std", std)?;
    dict.set_item("vif", vif)?;
    let held = PyDict::new(py);
    for h in &id.held {
        let why = match h.reason {
            HoldReason::Collinear { vif } => format!(
                "not excited: variance inflation {vif:.3e} > {max_vif:.3e} (a combination of the others)"
            ),
            HoldReason::Uncertain { std, limit } => {
                format!("not determined: std {std:.3e} > {limit:.3e}")
            }
            HoldReason::PayloadHeld => "the payload mass is held".to_string(),
        };
        held.set_item(PARAMETER_NAMES[h.parameter], (h.value, why))?;
    }
    dict.set_item("held", held)?;
    dict.set_item("rms_residual", id.rms_residual_a)?;
    dict.set_item("noise", id.noise_a)?;
    dict.set_item("autocorrelation", id.residual_autocorrelation)?;
    dict.set_item("r_squared", id.r_squared)?;
    dict.set_item("samples", id.samples)?;
    dict.set_item("samples_total", id.samples_total)?;
    dict.set_item("condition", id.condition)?;
    let pairs = |v: &[[f64; 2]]| v.iter().map(|s| (s[0], s[1])).collect::<Vec<_>>();
    dict.set_item("used_spans", pairs(&id.used_spans))?;
    dict.set_item("rejected_spans", pairs(&id.rejected_spans))?;
    dict.set_item("iterations", id.iterations)?;
    dict.set_item("platform_toml", text)?;
    Ok(dict)
}
