//! `simulate_servo_mechanism`: the bare mechanism under PD-servoed leg forces
//! (`stewart_core::sim::mechanism::ServoMechanism`), for the side-by-side run against MuJoCo.

use crate::arrays::{arg, Arg};
use crate::errors::{input, to_py};
use crate::orientation::rotation_row;
use crate::platform::{platform_arg, Platform};
use nalgebra::{Vector3, Vector6};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use stewart_core::sim::mechanism::{ServoInputs, ServoMechanism};
use stewart_core::{PerLeg, Pose, Wrench};

fn rows6(arg: &Arg, n: usize) -> Vec<Vector6<f64>> {
    (0..n)
        .map(|r| Vector6::from_column_slice(arg.row(r)))
        .collect()
}

/// Runs the mechanism (with reflected leg inertia, no friction, no drive electrics) for one
/// step of `dt` (s) per row, the leg forces `leg_forces + kp (leg_lengths - l) + kd (leg_rates
/// - l_dot)` computed at each step's start and held (RKMK4, the plant's integrator), the
/// external wrench (base frame, about the platform origin) held too. Starts at `position` (3,),
/// `rotation` (3, 3), `twist` (6,). Inputs are (n, 6) arrays (m, m/s, N, N and N m); gains in
/// N/m and N s/m; `reflected_inertia` (6,) kg. Returns `(positions (n+1, 3), rotations
/// (n+1, 3, 3))`, the pose before each step and after the last. Runs with the lock released.
#[pyfunction]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn simulate_servo_mechanism<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = platform_arg)] platform: PyRef<'py, Platform>,
    position: &Bound<'py, PyAny>,
    rotation: &Bound<'py, PyAny>,
    twist: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::num::dt)] dt: f64,
    leg_lengths: &Bound<'py, PyAny>,
    leg_rates: &Bound<'py, PyAny>,
    leg_forces: &Bound<'py, PyAny>,
    wrench: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::num::kp)] kp: f64,
    #[pyo3(from_py_with = arg::num::kd)] kd: f64,
    reflected_inertia: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>)> {
    if !(dt > 0.0 && dt <= 0.1 && kp >= 0.0 && kd >= 0.0 && kp.is_finite() && kd.is_finite()) {
        return Err(input(format!(
            "need 0 < dt <= 0.1 s and finite gains >= 0; got dt {dt}, kp {kp}, kd {kd}"
        )));
    }
    let pos = Arg::new(position, "position", &[3])?;
    let rot = Arg::new(rotation, "rotation", &[3, 3])?;
    let tw = Arg::new(twist, "twist", &[6])?;
    let mr = Arg::new(reflected_inertia, "reflected_inertia", &[6])?;
    mr.check_range(0.0, f64::MAX, "must be >= 0")?;
    let args = [
        Arg::new(leg_lengths, "leg_lengths", &[6])?,
        Arg::new(leg_rates, "leg_rates", &[6])?,
        Arg::new(leg_forces, "leg_forces", &[6])?,
        Arg::new(wrench, "wrench", &[6])?,
    ];
    for a in [&pos, &rot, &tw, &mr] {
        if !a.lead().is_empty() {
            return Err(input(
                "position, rotation, twist and reflected_inertia are single values".into(),
            ));
        }
    }
    let n = args[0].lead().first().copied().unwrap_or(0);
    if args.iter().any(|a| a.lead() != [n]) {
        return Err(input(format!(
            "leg_lengths, leg_rates, leg_forces and wrench must all be (n, 6); got {:?}",
            args.iter().map(|a| a.lead().to_vec()).collect::<Vec<_>>()
        )));
    }
    let p = pos.row(0);
    let start = Pose::new(
        Vector3::new(p[0], p[1], p[2]),
        rotation_row(&rot, 0, false)?,
    );
    let (l, v, f, w): (Vec<PerLeg>, Vec<PerLeg>, Vec<PerLeg>, Vec<Wrench>) = (
        rows6(&args[0], n),
        rows6(&args[1], n),
        rows6(&args[2], n),
        rows6(&args[3], n),
    );
    let mut mech = ServoMechanism::new(
        platform.model().clone(),
        start,
        Vector6::from_column_slice(tw.row(0)),
        Vector6::from_column_slice(mr.row(0)),
    );
    let inputs = ServoInputs {
        leg_lengths_m: &l,
        leg_rates_m_s: &v,
        leg_forces_n: &f,
        wrench_base: &w,
    };
    let poses = py
        .detach(|| mech.run(dt, &inputs, kp, kd))
        .map_err(|e| to_py(&e, "simulate_servo_mechanism"))?;
    let mut positions = Vec::with_capacity(3 * poses.len());
    let mut rotations = Vec::with_capacity(9 * poses.len());
    for pose in &poses {
        positions.extend(pose.position_base.iter());
        let m = pose.rotation.matrix();
        for i in 0..3 {
            for j in 0..3 {
                rotations.push(m[(i, j)]);
            }
        }
    }
    let rows = poses.len();
    Ok((
        PyArray1::from_vec(py, positions).reshape(vec![rows, 3])?,
        PyArray1::from_vec(py, rotations).reshape(vec![rows, 3, 3])?,
    ))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate_servo_mechanism, m)?)
}
