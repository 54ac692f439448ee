//! Orientation conversions, batched: ZXZ Euler angles, rotation matrices, quaternions, rates.

use crate::arrays::{arg, common_lead, output, rows, Arg};
use crate::errors::to_py;
use nalgebra::{Matrix3, Rotation3, Vector3};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use stewart_core::orientation as o;

/// Tolerance on `R^T R - I` for a matrix to be accepted as a rotation.
pub(crate) const ROTATION_TOL: f64 = 1e-6;

/// Row `row` of a `(..., 3, 3)` argument as a validated rotation.
pub(crate) fn rotation_row(arg: &Arg, row: usize, many: bool) -> PyResult<Rotation3<f64>> {
    let m = Matrix3::from_row_slice(arg.row(row));
    o::rotation_from_matrix(&m, ROTATION_TOL).map_err(|e| {
        // The core names its input `rotation`; the argument may be `guess_rotation`, ...
        let e = match e {
            stewart_core::Error::InvalidInput { rule, .. } => stewart_core::Error::InvalidInput {
                what: arg.name(),
                rule,
            },
            other => other,
        };
        to_py(
            &e,
            &if many {
                format!("rotation row {row}")
            } else {
                String::new()
            },
        )
    })
}

/// Each row of a `(..., 3, 3)` argument `rotation`, validated, mapped by `f` to `width` numbers:
/// the `(..., width)` result.
fn from_rotations<'py, const W: usize>(
    py: Python<'py>,
    rotation: &Bound<'py, PyAny>,
    f: impl Fn(&Rotation3<f64>) -> [f64; W],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let rot = Arg::new(rotation, "rotation", &[3, 3])?;
    let n = rows(rot.lead());
    let mut out = Vec::with_capacity(W * n);
    for r in 0..n {
        out.extend(f(&rotation_row(&rot, r, n > 1)?));
    }
    output(py, out, rot.lead(), &[W])
}

fn rotation_out(r: &Rotation3<f64>, out: &mut Vec<f64>) {
    let m = r.matrix();
    for i in 0..3 {
        for j in 0..3 {
            out.push(m[(i, j)]);
        }
    }
}

/// Rotation matrices `Rz(phi) Rx(theta) Rz(psi)` (equation 1, corrected) from ZXZ Euler angles.
///
/// `euler`: (..., 3) rad. Returns (..., 3, 3), mapping platform-frame vectors to the base frame.
#[pyfunction]
fn euler_zxz_to_rotation<'py>(
    py: Python<'py>,
    euler: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let e = Arg::new(euler, "euler", &[3])?;
    let n = rows(e.lead());
    let mut out = Vec::with_capacity(9 * n);
    for r in 0..n {
        let a = e.row(r);
        rotation_out(&o::rotation_from_euler_zxz(a[0], a[1], a[2]), &mut out);
    }
    output(py, out, e.lead(), &[3, 3])
}

/// ZXZ Euler angles (..., 3) rad, theta in [0, pi], of rotation matrices (..., 3, 3). At
/// theta = 0 or pi, psi is set to 0.
#[pyfunction]
fn rotation_to_euler_zxz<'py>(
    py: Python<'py>,
    rotation: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    from_rotations(py, rotation, o::euler_zxz_from_rotation)
}

/// Rotation matrices (..., 3, 3) of quaternions (..., 4) in (w, x, y, z) order (normalized).
#[pyfunction]
fn quaternion_to_rotation<'py>(
    py: Python<'py>,
    quaternion: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let q = Arg::new(quaternion, "quaternion", &[4])?;
    let n = rows(q.lead());
    let mut out = Vec::with_capacity(9 * n);
    for r in 0..n {
        let a = q.row(r);
        let rot = o::rotation_from_quaternion([a[0], a[1], a[2], a[3]])
            .map_err(|e| to_py(&e, &format!("quaternion row {r}")))?;
        rotation_out(&rot, &mut out);
    }
    output(py, out, q.lead(), &[3, 3])
}

/// Unit quaternions (..., 4) in (w, x, y, z) order of rotation matrices (..., 3, 3).
#[pyfunction]
fn rotation_to_quaternion<'py>(
    py: Python<'py>,
    rotation: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    from_rotations(py, rotation, o::quaternion_from_rotation)
}

/// Rotation vectors (..., 3) rad (axis times angle, the log's orientation columns) of rotation
/// matrices (..., 3, 3).
#[pyfunction]
fn rotation_to_vector<'py>(
    py: Python<'py>,
    rotation: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    from_rotations(py, rotation, |r| o::rotation_log(r).into())
}

/// Angular velocity (..., 3) rad/s, base frame, from ZXZ angles (..., 3) rad and their rates
/// (..., 3) rad/s: `omega = E(phi, theta) rates` (equation 4). Defined everywhere.
#[pyfunction]
fn euler_zxz_rates_to_angular_velocity<'py>(
    py: Python<'py>,
    euler: &Bound<'py, PyAny>,
    rates: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let e = Arg::new(euler, "euler", &[3])?;
    let d = Arg::new(rates, "rates", &[3])?;
    let lead = common_lead(&[&e, &d])?;
    let n = rows(&lead);
    let mut out = Vec::with_capacity(3 * n);
    for r in 0..n {
        let (a, b) = (e.row(r), d.row(r));
        let w = o::angular_velocity_from_euler_zxz_rates([a[0], a[1], a[2]], [b[0], b[1], b[2]]);
        out.extend(w.iter());
    }
    output(py, out, &lead, &[3])
}

/// ZXZ Euler rates (..., 3) rad/s from angles (..., 3) rad and angular velocity (..., 3) rad/s,
/// base frame: `E^-1 omega`. Raises `SingularityError` where `|sin theta| < min_sin_theta`,
/// which includes the home orientation.
#[pyfunction]
#[pyo3(signature = (euler, angular_velocity, min_sin_theta = 1e-6))]
fn angular_velocity_to_euler_zxz_rates<'py>(
    py: Python<'py>,
    euler: &Bound<'py, PyAny>,
    angular_velocity: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::num::min_sin_theta)] min_sin_theta: f64,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    // 0 divided by sin theta = 0 at home and returned NaN; a negative bound passed everything.
    if !(min_sin_theta.is_finite() && min_sin_theta > 0.0) {
        return Err(crate::errors::input(format!(
            "`min_sin_theta` must be finite and > 0, got {min_sin_theta}"
        )));
    }
    let e = Arg::new(euler, "euler", &[3])?;
    let w = Arg::new(angular_velocity, "angular_velocity", &[3])?;
    let lead = common_lead(&[&e, &w])?;
    let n = rows(&lead);
    let mut out = Vec::with_capacity(3 * n);
    for r in 0..n {
        let (a, b) = (e.row(r), w.row(r));
        let rates = o::euler_zxz_rates_from_angular_velocity(
            [a[0], a[1], a[2]],
            &Vector3::new(b[0], b[1], b[2]),
            min_sin_theta,
        )
        .map_err(|err| {
            to_py(
                &err,
                &if n > 1 {
                    format!("row {r}")
                } else {
                    String::new()
                },
            )
        })?;
        out.extend(rates);
    }
    output(py, out, &lead, &[3])
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(euler_zxz_to_rotation, m)?)?;
    m.add_function(wrap_pyfunction!(rotation_to_euler_zxz, m)?)?;
    m.add_function(wrap_pyfunction!(quaternion_to_rotation, m)?)?;
    m.add_function(wrap_pyfunction!(rotation_to_quaternion, m)?)?;
    m.add_function(wrap_pyfunction!(rotation_to_vector, m)?)?;
    m.add_function(wrap_pyfunction!(euler_zxz_rates_to_angular_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(angular_velocity_to_euler_zxz_rates, m)?)?;
    Ok(())
}
