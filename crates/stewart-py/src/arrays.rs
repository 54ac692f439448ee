//! Arguments: batched `(..., *item)` float arrays, with the leading shape shared by all
//! arguments of a call or absent (broadcast), and the scalar converters of [`arg`].

use crate::errors::{argument_type, input};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyString;

/// The Python type name of `obj`, for messages.
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// `obj` as a float64 array (numpy's `asarray`), or an `ArgumentTypeError` naming the argument.
///
/// Only numbers convert: numpy would also parse strings (`"1.7"`), read `None` as NaN and drop
/// the imaginary part of complex values; those are wrong types here. Only numpy's `TypeError`
/// and `ValueError` (what it raises for a non-numeric object) mean a wrong type: any other
/// exception (`KeyboardInterrupt`, `MemoryError`, a bug inside a user's `__array__`) passes.
pub(crate) fn float_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let wrong = || {
        argument_type(
            py,
            format!(
                "`{name}` must be an array of numbers, got {}",
                type_name(obj)
            ),
        )
    };
    if let Ok(arr) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(arr.clone());
    }
    let not_numbers = |e: PyErr| {
        if e.is_instance_of::<PyTypeError>(py) || e.is_instance_of::<PyValueError>(py) {
            wrong()
        } else {
            e
        }
    };
    let raw = np.call_method1("asarray", (obj,)).map_err(not_numbers)?;
    let kind: String = raw.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        return Err(wrong());
    }
    let arr = np
        .call_method1("asarray", (raw, "float64"))
        .map_err(not_numbers)?;
    arr.cast_into::<PyArrayDyn<f64>>().map_err(|_| wrong())
}

/// A number (`float`, `int` or a numpy scalar), or an `ArgumentTypeError` naming it.
pub(crate) fn number(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    // `True` is no number here (it was read as 1: hostile review).
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(wrong_type(obj, name, "a number"));
    }
    obj.extract::<f64>()
        .map_err(|_| wrong_type(obj, name, "a number"))
}

/// A non-negative whole number, or an `ArgumentTypeError` (`InputError` when negative).
pub(crate) fn count(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    let v = obj.extract::<i64>().map_err(|e| {
        // An int beyond 64 bits is a whole number, out of range (OverflowError).
        if obj.is_instance_of::<pyo3::types::PyInt>()
            && e.is_instance_of::<PyOverflowError>(obj.py())
        {
            input(format!(
                "`{name}` is out of range (0 to {}), got {obj}",
                i64::MAX
            ))
        } else {
            wrong_type(obj, name, "a whole number")
        }
    })?;
    usize::try_from(v).map_err(|_| input(format!("`{name}` must be >= 0, got {v}")))
}

/// `True` or `False`, or an `ArgumentTypeError` naming it.
pub(crate) fn flag(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<bool> {
    obj.extract::<bool>()
        .map_err(|_| wrong_type(obj, name, "True or False"))
}

/// A `str`, or an `ArgumentTypeError` naming it.
pub(crate) fn text<'a>(obj: &'a Bound<'_, PyAny>, name: &str) -> PyResult<&'a str> {
    obj.cast::<PyString>()
        .map_err(|_| wrong_type(obj, name, "a str"))?
        .to_str()
}

/// A list (any iterable but a `str`) of items that `item` converts; errors name `name[i]`.
pub(crate) fn list_of<'py, T>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    what: &str,
    item: impl Fn(&Bound<'py, PyAny>, &str) -> PyResult<T>,
) -> PyResult<Vec<T>> {
    if obj.is_instance_of::<PyString>() {
        return Err(wrong_type(obj, name, what));
    }
    let iter = obj.try_iter().map_err(|_| wrong_type(obj, name, what))?;
    let mut out = Vec::new();
    for (i, x) in iter.enumerate() {
        out.push(item(&x?, &format!("{name}[{i}]"))?);
    }
    Ok(out)
}

/// The `ArgumentTypeError` of `obj` given for `name`, which must be `what`.
pub(crate) fn wrong_type(obj: &Bound<'_, PyAny>, name: &str, what: &str) -> PyErr {
    argument_type(
        obj.py(),
        format!("`{name}` must be {what}, got {}", type_name(obj)),
    )
}

/// Converters for `#[pyo3(from_py_with = arg::KIND::NAME)]`, one per argument name, so that a
/// wrong type raises `ArgumentTypeError` naming the argument. (PyO3's own extraction raises a
/// bare `TypeError`, and a `from_py_with` function is not told the argument's name.)
pub(crate) mod arg {
    macro_rules! converters {
        ($kind:ident, $conv:ident -> $t:ty: $($name:ident),* $(,)?) => {
            pub(crate) mod $kind {
                use pyo3::prelude::*;
                $(
                    // One converter per argument name; a name may be unused for a while when
                    // a function's arguments change.
                    #[allow(dead_code)]
                    pub(crate) fn $name(obj: &Bound<'_, PyAny>) -> PyResult<$t> {
                        crate::arrays::$conv(obj, stringify!($name))
                    }
                )*
            }
        };
    }
    converters!(num, number -> f64:
        time, until, timeout, min_sin_theta, tolerance, condition_limit, bandwidth,
        contact_filter, gap_factor, current_lag,
        tare_window, mass, damping, stiffness, force, t, natural_frequency, damping_ratio,
        compliance, dt, kp, kd, reject_sigmas, window, margin, min_kept_fraction, max_vif,
        max_noise_ratio, band_filter, lag_correction, duration, step, max_travel);
    converters!(whole, count -> usize: max_iterations, threads, i);
    converters!(yes_no, flag -> bool: drive_fault);

    /// Optional numbers: `None` passes.
    pub(crate) mod opt_num {
        use pyo3::prelude::*;
        macro_rules! optional {
            ($($name:ident),*) => {$(
                pub(crate) fn $name(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
                    if obj.is_none() {
                        Ok(None)
                    } else {
                        crate::arrays::number(obj, stringify!($name)).map(Some)
                    }
                }
            )*};
        }
        optional!(
            current_noise_std,
            tare_at,
            warmup,
            noise_sigmas,
            bandwidth,
            process_noise,
            force_noise,
            contact_on,
            contact_off,
            stribeck_velocity
        );
    }

    /// Optional flags: `None` passes.
    pub(crate) mod opt_flag {
        use pyo3::prelude::*;
        pub(crate) fn adapt(obj: &Bound<'_, PyAny>) -> PyResult<Option<bool>> {
            if obj.is_none() {
                Ok(None)
            } else {
                crate::arrays::flag(obj, "adapt").map(Some)
            }
        }
    }

    /// Strings, borrowed from the argument.
    pub(crate) mod string {
        use pyo3::prelude::*;
        macro_rules! strings {
            ($($name:ident),*) => {$(
                pub(crate) fn $name<'a>(obj: &'a Bound<'_, PyAny>) -> PyResult<&'a str> {
                    crate::arrays::text(obj, stringify!($name))
                }
            )*};
        }
        strings!(text, config_json, scenario_json, method);

        /// A list of strings.
        pub(crate) fn scenario_jsons(obj: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
            crate::arrays::list_of(obj, "scenario_jsons", "a list of str", |x, name| {
                crate::arrays::text(x, name).map(str::to_owned)
            })
        }
    }
}

/// One argument, copied into a contiguous buffer.
pub(crate) struct Arg {
    name: &'static str,
    values: Vec<f64>,
    item: usize,
    lead: Vec<usize>,
}

impl Arg {
    /// Reads `obj` as a float array whose trailing dimensions are `item_shape`.
    pub(crate) fn new(
        obj: &Bound<'_, PyAny>,
        name: &'static str,
        item_shape: &[usize],
    ) -> PyResult<Self> {
        let arr = float_array(obj, name)?;
        let shape = arr.shape().to_vec();
        let k = item_shape.len();
        if shape.len() < k || shape[shape.len() - k..] != *item_shape {
            return Err(input(format!(
                "`{name}` must have shape (..., {}), got {:?}",
                item_shape
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                shape
            )));
        }
        let ro = arr.readonly();
        let values: Vec<f64> = ro.as_array().iter().copied().collect();
        if let Some(pos) = values.iter().position(|v| !v.is_finite()) {
            return Err(input(format!(
                "`{name}` must be finite; element {pos} (flat index) is {}",
                values[pos]
            )));
        }
        Ok(Self {
            name,
            values,
            item: item_shape.iter().product(),
            lead: shape[..shape.len() - k].to_vec(),
        })
    }

    /// Reads `obj` as one item of `item_shape`, no batch: a leading shape is refused (the
    /// controller's reference took a batch's first row and dropped the rest).
    pub(crate) fn single(
        obj: &Bound<'_, PyAny>,
        name: &'static str,
        item_shape: &[usize],
    ) -> PyResult<Self> {
        let arg = Self::new(obj, name, item_shape)?;
        if arg.lead.is_empty() {
            return Ok(arg);
        }
        let shape: Vec<usize> = arg.lead.iter().chain(item_shape).copied().collect();
        Err(input(format!(
            "`{name}` must have shape {item_shape:?} (one sample), got {shape:?}"
        )))
    }

    /// Item `row` of the batch (the only item when the argument has no leading shape).
    pub(crate) fn row(&self, row: usize) -> &[f64] {
        if self.lead.is_empty() {
            &self.values[..self.item]
        } else {
            &self.values[row * self.item..(row + 1) * self.item]
        }
    }

    /// The values, checked to lie in `[lo, hi]`.
    pub(crate) fn check_range(&self, lo: f64, hi: f64, rule: &str) -> PyResult<()> {
        if let Some(pos) = self.values.iter().position(|&v| !(v >= lo && v <= hi)) {
            return Err(input(format!(
                "`{}` {rule}; element {pos} (flat index) is {}",
                self.name, self.values[pos]
            )));
        }
        Ok(())
    }

    /// The argument's name.
    pub(crate) fn name(&self) -> &'static str {
        self.name
    }

    /// The values as a flat slice.
    pub(crate) fn flat(&self) -> &[f64] {
        &self.values
    }

    /// The leading shape.
    pub(crate) fn lead(&self) -> &[usize] {
        &self.lead
    }
}

/// The common leading shape of a call's arguments; each has it or none.
pub(crate) fn common_lead(args: &[&Arg]) -> PyResult<Vec<usize>> {
    let mut lead: Vec<usize> = Vec::new();
    let mut from = "";
    for a in args {
        if a.lead.is_empty() {
            continue;
        }
        if lead.is_empty() {
            lead = a.lead.clone();
            from = a.name;
        } else if a.lead != lead {
            return Err(input(format!(
                "`{}` has leading shape {:?} but `{from}` has {:?}; give them the same, or none",
                a.name, a.lead, lead
            )));
        }
    }
    Ok(lead)
}

/// Number of rows of a leading shape (1 for none).
pub(crate) fn rows(lead: &[usize]) -> usize {
    lead.iter().product()
}

/// A float array of shape `lead + item` from a flat buffer.
pub(crate) fn output<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    lead: &[usize],
    item: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let shape: Vec<usize> = lead.iter().chain(item.iter()).copied().collect();
    let arr = numpy::PyArray1::from_vec(py, values);
    arr.reshape(shape)
}
