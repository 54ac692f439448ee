//! The Python exception tree, mapped from `stewart_core::Error` in this one place.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyTypeError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use stewart_core::Error;

create_exception!(
    _core,
    StewartError,
    PyException,
    "Base of every error raised by stewart."
);
create_exception!(
    _core,
    ParameterError,
    StewartError,
    "A parameter breaks a rule (names the field, the value and the rule)."
);
create_exception!(
    _core,
    PlatformFileError,
    ParameterError,
    "A platform file cannot be read: syntax, a missing or unknown field, a wrong type."
);
create_exception!(
    _core,
    InputError,
    StewartError,
    "An input array or value has the wrong shape, is not finite, or is out of its domain."
);
create_exception!(
    _core,
    SingularityError,
    StewartError,
    "A configuration is (nearly) singular, or Euler rates are undefined."
);
create_exception!(
    _core,
    ConvergenceError,
    StewartError,
    "An iteration (forward kinematics) did not converge."
);

/// `ArgumentTypeError(InputError, TypeError)`: an argument of the wrong type, raised by the
/// bindings' own argument conversion (`crate::arrays::arg`). Both a `StewartError` (every error
/// a user can cause is one) and a `TypeError` (what Python code expects of a wrong type).
/// `create_exception!` takes one base, so the class is made with `type(...)` at import.
static ARGUMENT_TYPE_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

fn argument_type_error(py: Python<'_>) -> PyResult<&Py<PyType>> {
    ARGUMENT_TYPE_ERROR.get_or_try_init(py, || {
        let bases = PyTuple::new(
            py,
            [
                py.get_type::<InputError>().into_any(),
                py.get_type::<PyTypeError>().into_any(),
            ],
        )?;
        let ns = PyDict::new(py);
        ns.set_item("__module__", "_core")?;
        ns.set_item(
            "__doc__",
            "An argument has the wrong type (names the argument); also a TypeError.",
        )?;
        let ty = py
            .import("builtins")?
            .getattr("type")?
            .call1(("ArgumentTypeError", bases, ns))?;
        Ok(ty.cast_into::<PyType>()?.unbind())
    })
}

/// An `ArgumentTypeError` with a message (it names the argument).
pub(crate) fn argument_type(py: Python<'_>, msg: String) -> PyErr {
    match argument_type_error(py) {
        Ok(ty) => PyErr::from_type(ty.bind(py).clone(), msg),
        Err(e) => e,
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("StewartError", py.get_type::<StewartError>())?;
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("PlatformFileError", py.get_type::<PlatformFileError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SingularityError", py.get_type::<SingularityError>())?;
    m.add("ConvergenceError", py.get_type::<ConvergenceError>())?;
    m.add("ArgumentTypeError", argument_type_error(py)?.bind(py))?;
    Ok(())
}

/// The Python exception of a core error, its message prefixed by `context` (a batch row).
pub(crate) fn to_py(err: &Error, context: &str) -> PyErr {
    let msg = if context.is_empty() {
        err.to_string()
    } else {
        format!("{context}: {err}")
    };
    match err {
        Error::InvalidParameter { .. }
        | Error::InvalidLegParameter { .. }
        | Error::InvalidLegValue { .. } => ParameterError::new_err(msg),
        Error::File { .. } => PlatformFileError::new_err(msg),
        Error::InvalidInput { .. } => InputError::new_err(msg),
        Error::Singular { .. } | Error::EulerSingular { .. } => SingularityError::new_err(msg),
        Error::NoConvergence { .. } => ConvergenceError::new_err(msg),
        _ => StewartError::new_err(msg),
    }
}

/// The Python exception of an error reading a JSON document that is not a platform file (a
/// scenario, a controller configuration): the core's reader reports every field it could not
/// take as a file's (`Error::File`), which here is a `ParameterError` naming `context` and
/// the field's dotted path, not a `PlatformFileError` saying "platform file". The top level (a
/// section missing, text that is not JSON) has no field to name. Other errors as [`to_py`].
pub(crate) fn reading_error(err: &Error, context: &str) -> PyErr {
    match err {
        Error::File { path, message } if path.is_empty() => {
            ParameterError::new_err(format!("{context}: {message}"))
        }
        Error::File { path, message } => {
            ParameterError::new_err(format!("{context}: `{path}`: {message}"))
        }
        _ => to_py(err, context),
    }
}

/// An [`InputError`] with a message.
pub(crate) fn input(msg: String) -> PyErr {
    InputError::new_err(msg)
}
