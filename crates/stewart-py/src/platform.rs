//! `Platform`: the model of one platform and its batched algorithms.

use crate::arrays::{arg, common_lead, float_array, output, rows, wrong_type, Arg};
use crate::errors::{input, to_py};
use crate::orientation::rotation_row;
use nalgebra::{Vector3, Vector6};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use stewart_core::forward_kinematics::{forward_kinematics, FkSettings};
use stewart_core::kinematics::{
    condition_number, leg_accelerations, leg_forces_to_wrench, limit_states, update_position,
    update_velocity, wrench_to_leg_forces, LimitState,
};
use stewart_core::{actuator, dynamics, Data, Error, Model, PerLeg, Pose};

/// A platform file's reading error on one line: the TOML parser's snippet of the text and its
/// caret left out, the line and column and what the parser says kept.
fn reading_error(err: &Error) -> PyErr {
    let Error::File { path, message } = err else {
        return to_py(err, "");
    };
    let snippet = |line: &&str| {
        let rest = line
            .trim_start()
            .trim_start_matches(|c: char| c.is_ascii_digit());
        line.trim().is_empty() || rest.trim_start().starts_with('|')
    };
    let mut lines = message.lines().map(str::trim).filter(|l| !snippet(l));
    let mut text = lines.next().unwrap_or_default().to_string();
    let rest: Vec<&str> = lines.collect();
    if !rest.is_empty() {
        text = format!("{text}: {}", rest.join("; "));
    }
    let field = if path.is_empty() {
        String::new()
    } else {
        format!("`{path}`: ")
    };
    crate::errors::PlatformFileError::new_err(format!("platform file: {field}{text}"))
}

/// The model of one Stewart platform, validated on construction (immutable).
///
/// Build it with `Platform.from_toml(text)` (or `stewart.load_platform(path)`). Poses are given
/// as `position` (..., 3) m (platform origin in the base frame) and `rotation` (..., 3, 3)
/// (platform to base); twists `[v, omega]` (..., 6) in m/s and rad/s, their rates in m/s^2 and
/// rad/s^2, wrenches `[force, moment about the platform origin]` (..., 6) in N and N m, all in the
/// base frame. Leading dimensions are a batch; an argument without them is used for every row.
#[pyclass(frozen, module = "stewart._core")]
pub struct Platform {
    model: Model,
}

/// A float array returned to Python.
type Out<'py> = Bound<'py, PyArrayDyn<f64>>;

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

fn v6(s: &[f64]) -> Vector6<f64> {
    Vector6::from_column_slice(s)
}

fn context(n: usize, row: usize) -> String {
    if n > 1 {
        format!("row {row}")
    } else {
        String::new()
    }
}

/// A per-leg argument (..., 6); a scalar is the same value for every leg.
fn per_leg(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<Arg> {
    let arr = float_array(obj, name)?;
    if arr.ndim() == 0 {
        let every_leg = obj.py().import("numpy")?.call_method1("full", (6, arr))?;
        Arg::new(&every_leg, name, &[6])
    } else {
        Arg::new(obj, name, &[6])
    }
}

/// Poses of a batch and the common leading shape of all arguments.
pub(crate) fn poses(
    position: &Arg,
    rotation: &Arg,
    others: &[&Arg],
) -> PyResult<(Vec<Pose>, Vec<usize>)> {
    let mut all = vec![position, rotation];
    all.extend_from_slice(others);
    let lead = common_lead(&all)?;
    let n = rows(&lead);
    let many = !rotation.lead().is_empty();
    let mut out = Vec::with_capacity(n);
    for r in 0..n {
        out.push(Pose::new(
            v3(position.row(r)),
            rotation_row(rotation, r, many)?,
        ));
    }
    Ok((out, lead))
}

impl Platform {
    /// The core model.
    pub(crate) fn model(&self) -> &Model {
        &self.model
    }

    /// Runs `f` on every row with the Python lock released; `f` writes `k` outputs per row.
    fn run<F>(&self, py: Python<'_>, n: usize, k: usize, f: F) -> PyResult<Vec<f64>>
    where
        F: Fn(&Model, usize, &mut Data, &mut [f64]) -> Result<(), Error> + Sync,
    {
        let model = &self.model;
        py.detach(|| {
            let mut data = model.data();
            let mut out = vec![0.0; n * k];
            for (r, chunk) in out.chunks_mut(k.max(1)).enumerate().take(n) {
                f(model, r, &mut data, chunk).map_err(|e| (r, e))?;
                // Finite inputs can still give a degenerate pose (a leg of zero length): refuse
                // it rather than hand back NaN.
                if chunk.iter().any(|v| v.is_nan()) {
                    return Err((
                        r,
                        Error::InvalidInput {
                            what: "pose",
                            rule: "degenerate: the result is not a number (a leg of zero length?)",
                        },
                    ));
                }
            }
            Ok(out)
        })
        .map_err(|(r, e): (usize, Error)| to_py(&e, &context(n, r)))
    }

    fn elementwise<'py, F>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        name: &'static str,
        f: F,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>>
    where
        F: Fn(&Model, f64) -> f64,
    {
        let a = Arg::new(x, name, &[])?;
        let out: Vec<f64> = a.flat().iter().map(|&v| f(&self.model, v)).collect();
        output(py, out, a.lead(), &[])
    }
}

/// The `platform` argument of a function: a `Platform`, or `ArgumentTypeError`.
pub(crate) fn platform_arg<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, Platform>> {
    obj.extract::<PyRef<'py, Platform>>()
        .map_err(|_| wrong_type(obj, "platform", "a Platform"))
}

/// An argument that is a `Platform` or None (`name` in the `ArgumentTypeError` otherwise).
pub(crate) fn optional_platform<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Option<PyRef<'py, Platform>>> {
    if obj.is_none() {
        return Ok(None);
    }
    obj.extract::<PyRef<'py, Platform>>()
        .map(Some)
        .map_err(|_| wrong_type(obj, name, "a Platform or None"))
}

/// The `platforms` argument: a list of `Platform`s, or `ArgumentTypeError` naming the item.
pub(crate) fn platforms_arg<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Vec<PyRef<'py, Platform>>> {
    crate::arrays::list_of(obj, "platforms", "a list of Platform", |x, name| {
        x.extract::<PyRef<'py, Platform>>()
            .map_err(|_| wrong_type(x, name, "a Platform"))
    })
}

fn put<'py, V: IntoPyObject<'py>>(dict: &Bound<'py, PyDict>, key: &str, value: V) -> PyResult<()> {
    dict.set_item(key, value)
}

#[pymethods]
impl Platform {
    /// A platform from the text of a platform file (TOML). Raises `PlatformFileError` for
    /// syntax, missing or unknown fields and wrong types, `ParameterError` for values that
    /// break a rule; both name the field.
    #[staticmethod]
    fn from_toml(#[pyo3(from_py_with = arg::string::text)] text: &str) -> PyResult<Self> {
        // The core's reader refuses an array longer or shorter than its field, naming it.
        let params =
            stewart_core::platform_file::parse_params(text).map_err(|e| reading_error(&e))?;
        Model::new(params)
            .map(|model| Self { model })
            .map_err(|e| to_py(&e, ""))
    }

    /// Home position of the platform origin in the base frame, (3,) m.
    #[getter]
    fn home_position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        output(
            py,
            self.model.home.position_base.iter().copied().collect(),
            &[],
            &[3],
        )
    }

    /// Home rotation (platform to base), (3, 3).
    #[getter]
    fn home_rotation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = self.model.home.rotation.matrix();
        output(py, m.transpose().iter().copied().collect(), &[], &[3, 3])
    }

    /// Lower joint centres b_i in the base frame, (6, 3) m.
    #[getter]
    fn base_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v = self
            .model
            .base_joints_base
            .iter()
            .flat_map(|p| p.iter().copied())
            .collect();
        output(py, v, &[], &[6, 3])
    }

    /// Upper joint centres a_i in the platform frame, (6, 3) m.
    #[getter]
    fn platform_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v = self
            .model
            .platform_joints_platform
            .iter()
            .flat_map(|p| p.iter().copied())
            .collect();
        output(py, v, &[], &[6, 3])
    }

    /// Shortest leg, joint centre to joint centre, m.
    #[getter]
    fn min_length(&self) -> f64 {
        self.model.min_length_m
    }

    /// Longest leg, joint centre to joint centre, m.
    #[getter]
    fn max_length(&self) -> f64 {
        self.model.max_length_m
    }

    /// Motor and screw inertia seen at each leg, kg.
    #[getter]
    fn reflected_inertia(&self) -> f64 {
        actuator::reflected_inertia_kg(self.model.actuator())
    }

    /// Axial force per ampere of motor current, `2 pi eta K_t / P`, N/A (equation 32 corrected):
    /// the actuator section's; a calibrated file scales it per leg (`motor_current`).
    #[getter]
    fn force_per_amp(&self) -> f64 {
        actuator::force_per_amp(self.model.actuator())
    }

    /// The machine's force, moment and speed scales and the controller's defaults on them
    /// (`controller::machine_scale`, docs/estimation.md "Defaults that follow the machine"): a
    /// dict of `force_n` (F), `moment_n_m` (M), `speed_m_s` (v); `contact_threshold_n`,
    /// `wrench_deadband` (6, N and N m), the adaptation's `freeze_force_n`, `freeze_moment_n_m`,
    /// `reference_speed_m_s`, `min_speed_m_s`, `max_coulomb_n`, `max_viscous_n_s_m`,
    /// `max_offset_n`, the supervisor's `contact_force_limit_n` and `moment_limit_n_m` (each
    /// moment component; the forces have none but the magnitude's). A value a scenario or
    /// controller file sets replaces its default.
    fn machine_scale<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        use stewart_core::controller::adaptation::AdaptationParams;
        use stewart_core::controller::machine_scale::MachineScale;
        let s = MachineScale::of(&self.model.params);
        let a = AdaptationParams::for_machine(&s);
        let d = PyDict::new(py);
        put(&d, "force_n", s.force_n)?;
        put(&d, "moment_n_m", s.moment_n_m)?;
        put(&d, "speed_m_s", s.speed_m_s)?;
        put(&d, "contact_threshold_n", s.contact_threshold_n())?;
        put(&d, "wrench_deadband", s.gate_deadband().to_vec())?;
        put(&d, "freeze_force_n", a.freeze_force_n)?;
        put(&d, "freeze_moment_n_m", a.freeze_moment_n_m)?;
        put(&d, "reference_speed_m_s", a.reference_speed_m_s)?;
        put(&d, "min_speed_m_s", a.min_speed_m_s)?;
        put(&d, "max_coulomb_n", a.max_coulomb_n)?;
        put(&d, "max_viscous_n_s_m", a.max_viscous_n_s_m)?;
        put(&d, "max_offset_n", a.max_offset_n)?;
        put(&d, "contact_force_limit_n", s.contact_force_limit_n())?;
        put(&d, "moment_limit_n_m", s.wrench_component_limits()[3])?;
        Ok(d)
    }

    /// Every parameter as a nested dict with the platform file's keys, plus the joint
    /// positions in `base.joints.points` and `platform.joints.points` (m); `calibration`,
    /// `frames` and `limits` where the file gives them (each limit only if given).
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.model.params;
        let m = &self.model;
        let root = PyDict::new(py);
        put(&root, "gravity", p.gravity.to_vec())?;
        let pts = |a: &[Vector3<f64>; 6]| -> Vec<Vec<f64>> {
            a.iter().map(|v| v.iter().copied().collect()).collect()
        };
        let base = PyDict::new(py);
        let bj = PyDict::new(py);
        put(&bj, "points", pts(&m.base_joints_base))?;
        put(&base, "joints", bj)?;
        put(&root, "base", base)?;
        let plat = PyDict::new(py);
        let pj = PyDict::new(py);
        put(&pj, "points", pts(&m.platform_joints_platform))?;
        put(&plat, "joints", pj)?;
        put(&plat, "mass", p.platform.mass)?;
        put(&plat, "com", p.platform.com.to_vec())?;
        put(&plat, "inertia", p.platform.inertia.to_vec())?;
        put(&root, "platform", plat)?;
        let home = PyDict::new(py);
        put(&home, "position", p.home.position.to_vec())?;
        put(&home, "euler_zxz", p.home.euler_zxz.to_vec())?;
        put(&root, "home", home)?;
        let legs = PyDict::new(py);
        put(&legs, "min_length", p.legs.min_length)?;
        put(&legs, "max_length", p.legs.max_length)?;
        for (name, b) in [("rod", &p.legs.rod), ("cylinder", &p.legs.cylinder)] {
            let d = PyDict::new(py);
            put(&d, "mass", b.mass)?;
            put(&d, "com_from_joint", b.com_from_joint)?;
            put(&d, "inertia", b.inertia.to_vec())?;
            put(&legs, name, d)?;
        }
        put(&root, "legs", legs)?;
        let a = &p.actuator;
        let act = PyDict::new(py);
        for (k, v) in [
            ("lead", a.lead),
            ("efficiency", a.efficiency),
            ("torque_constant", a.torque_constant),
            ("back_emf_constant", a.back_emf_constant),
            ("resistance", a.resistance),
            ("inductance", a.inductance),
            ("motor_inertia", a.motor_inertia),
            ("screw_inertia", a.screw_inertia),
            ("coulomb_friction", a.coulomb_friction),
            ("viscous_friction", a.viscous_friction),
            (
                "friction_smoothing_velocity",
                a.friction_smoothing_velocity.unwrap_or(
                    stewart_core::params::ActuatorParams::DEFAULT_FRICTION_SMOOTHING_VELOCITY,
                ),
            ),
            ("stribeck_friction", a.stribeck_friction.unwrap_or(0.0)),
            (
                "stribeck_velocity",
                a.stribeck_velocity
                    .unwrap_or(stewart_core::params::ActuatorParams::DEFAULT_STRIBECK_VELOCITY),
            ),
        ] {
            put(&act, k, v)?;
        }
        put(&root, "actuator", act)?;
        let s = PyDict::new(py);
        put(&s, "current_noise_std", p.sensing.current_noise_std)?;
        put(&s, "current_resolution", p.sensing.current_resolution)?;
        put(
            &s,
            "encoder_counts_per_rev",
            p.sensing.encoder_counts_per_rev,
        )?;
        put(&root, "sensing", s)?;
        if let Some(c) = &p.calibration {
            let d = PyDict::new(py);
            put(&d, "coulomb_friction", c.coulomb_friction.to_vec())?;
            put(&d, "viscous_friction", c.viscous_friction.to_vec())?;
            put(&d, "current_offset", c.current_offset.to_vec())?;
            put(
                &d,
                "torque_constant_scale",
                c.torque_constant_scale.to_vec(),
            )?;
            if let Some(st) = c.stribeck_friction {
                put(&d, "stribeck_friction", st.to_vec())?;
            }
            if let Some(v) = c.stribeck_velocity {
                put(&d, "stribeck_velocity", v)?;
            }
            put(&root, "calibration", d)?;
        }
        // The optional sections as the file gives them (absent: not there).
        let frames = PyDict::new(py);
        for (name, frame) in [("work", &p.frames.work), ("tool", &p.frames.tool)] {
            if let Some(h) = frame {
                let d = PyDict::new(py);
                put(&d, "position", h.position.to_vec())?;
                put(&d, "euler_zxz", h.euler_zxz.to_vec())?;
                put(&frames, name, d)?;
            }
        }
        if !frames.is_empty() {
            put(&root, "frames", frames)?;
        }
        let l = &p.limits;
        let limits = PyDict::new(py);
        for (k, v) in [
            ("base_joint_max_angle", l.base_joint_max_angle),
            ("platform_joint_max_angle", l.platform_joint_max_angle),
            ("leg_min_distance", l.leg_min_distance),
            ("max_leg_speed", l.max_leg_speed),
            ("max_leg_force", l.max_leg_force),
            ("max_condition", l.max_condition),
        ] {
            if let Some(v) = v {
                put(&limits, k, v)?;
            }
        }
        if !limits.is_empty() {
            put(&root, "limits", limits)?;
        }
        Ok(root)
    }

    /// Inverse kinematics at poses. Returns a dict: `lengths` (..., 6) m, `leg_vectors`
    /// (..., 6, 3) m and `unit_vectors` (..., 6, 3) in the base frame (base joint to platform
    /// joint), and `limits` (..., 6) int8: -1 below `min_length`, 0 within, +1 above `max_length`.
    fn inverse_kinematics<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let (poses, lead) = poses(&pos, &rot, &[])?;
        let n = poses.len();
        let out = self.run(py, n, 6 + 18 + 18 + 6, |m, r, d, o| {
            update_position(m, d, &poses[r]);
            o[..6].copy_from_slice(d.leg_lengths_m.as_slice());
            for i in 0..6 {
                o[6 + 3 * i..9 + 3 * i].copy_from_slice(d.leg_vectors_base[i].as_slice());
                o[24 + 3 * i..27 + 3 * i].copy_from_slice(d.unit_vectors_base[i].as_slice());
            }
            for (i, s) in limit_states(m, d).iter().enumerate() {
                o[42 + i] = match s {
                    LimitState::BelowMin => -1.0,
                    LimitState::Within => 0.0,
                    LimitState::AboveMax => 1.0,
                };
            }
            Ok(())
        })?;
        let (mut l, mut lv, mut u, mut lim) = (vec![], vec![], vec![], vec![]);
        for row in out.chunks(48) {
            l.extend_from_slice(&row[..6]);
            lv.extend_from_slice(&row[6..24]);
            u.extend_from_slice(&row[24..42]);
            lim.extend(row[42..48].iter().map(|&v| v as i8));
        }
        let dict = PyDict::new(py);
        dict.set_item("lengths", output(py, l, &lead, &[6])?)?;
        dict.set_item("leg_vectors", output(py, lv, &lead, &[6, 3])?)?;
        dict.set_item("unit_vectors", output(py, u, &lead, &[6, 3])?)?;
        let shape: Vec<usize> = lead.iter().copied().chain([6]).collect();
        dict.set_item("limits", PyArray1::from_vec(py, lim).reshape(shape)?)?;
        Ok(dict)
    }

    /// Forward kinematics: poses from leg lengths (..., 6) m by Newton-Raphson.
    ///
    /// The first row starts from `guess_position`/`guess_rotation` (default: home); each
    /// following row starts from the previous solution (a warm start, as on a machine streaming
    /// samples), unless the guesses have the same leading shape as `lengths`, which gives each
    /// row its own. Returns `(position (..., 3), rotation (..., 3, 3), iterations (...))`.
    /// Raises `ConvergenceError` or `SingularityError` naming the row instead of returning a
    /// wrong pose.
    #[pyo3(signature = (lengths, guess_position = None, guess_rotation = None, tolerance = 1e-10, max_iterations = 30, condition_limit = 1e4))]
    #[allow(clippy::too_many_arguments)]
    fn forward_kinematics<'py>(
        &self,
        py: Python<'py>,
        lengths: &Bound<'py, PyAny>,
        guess_position: Option<&Bound<'py, PyAny>>,
        guess_rotation: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = arg::num::tolerance)] tolerance: f64,
        #[pyo3(from_py_with = arg::whole::max_iterations)] max_iterations: usize,
        #[pyo3(from_py_with = arg::num::condition_limit)] condition_limit: f64,
    ) -> PyResult<(Out<'py>, Out<'py>, Out<'py>)> {
        if !(tolerance > 0.0 && tolerance.is_finite()) {
            return Err(input(format!(
                "`tolerance` must be finite and > 0, got {tolerance}"
            )));
        }
        if !(condition_limit > 1.0) {
            return Err(input(format!(
                "`condition_limit` must be > 1, got {condition_limit}"
            )));
        }
        let l = Arg::new(lengths, "lengths", &[6])?;
        let lead = l.lead().to_vec();
        let n = rows(&lead);
        let home = self.model.home;
        let gp = guess_position
            .map(|g| Arg::new(g, "guess_position", &[3]))
            .transpose()?;
        let gr = guess_rotation
            .map(|g| Arg::new(g, "guess_rotation", &[3, 3]))
            .transpose()?;
        let mut guesses: Vec<Option<Pose>> = vec![None; n];
        for (name, lg) in [
            ("guess_position", gp.as_ref().map(|a| a.lead())),
            ("guess_rotation", gr.as_ref().map(|a| a.lead())),
        ] {
            if let Some(lg) = lg {
                if !lg.is_empty() && lg != lead.as_slice() {
                    return Err(input(format!(
                        "`{name}` has leading shape {lg:?} but `lengths` has {lead:?}; give them the same, or none"
                    )));
                }
            }
        }
        let per_row = gp.as_ref().is_some_and(|a| !a.lead().is_empty())
            || gr.as_ref().is_some_and(|a| !a.lead().is_empty());
        for (r, g) in guesses.iter_mut().enumerate() {
            if r == 0 || per_row {
                let p = gp.as_ref().map_or(home.position_base, |a| v3(a.row(r)));
                let rot = match &gr {
                    Some(a) => rotation_row(a, r, !a.lead().is_empty())?,
                    None => home.rotation,
                };
                *g = Some(Pose::new(p, rot));
            }
        }
        let settings = FkSettings {
            tolerance_m: tolerance,
            max_iterations: u32::try_from(max_iterations).unwrap_or(u32::MAX),
            condition_limit,
        };
        let model = &self.model;
        let result = py.detach(|| {
            let mut data = model.data();
            let mut out = Vec::with_capacity(13 * n);
            let mut last = home;
            for (r, g) in guesses.iter().enumerate() {
                let guess = g.unwrap_or(last);
                let sol = forward_kinematics(model, &mut data, &v6(l.row(r)), &guess, &settings)
                    .map_err(|e| (r, e))?;
                last = sol.pose;
                out.extend(sol.pose.position_base.iter());
                out.extend(sol.pose.rotation.matrix().transpose().iter());
                out.push(sol.iterations as f64);
            }
            Ok(out)
        });
        let out = result.map_err(|(r, e): (usize, Error)| to_py(&e, &context(n, r)))?;
        let (mut p, mut rm, mut it) = (vec![], vec![], vec![]);
        for row in out.chunks(13) {
            p.extend_from_slice(&row[..3]);
            rm.extend_from_slice(&row[3..12]);
            it.push(row[12]);
        }
        Ok((
            output(py, p, &lead, &[3])?,
            output(py, rm, &lead, &[3, 3])?,
            output(py, it, &lead, &[])?,
        ))
    }

    /// Leg Jacobian `J` (..., 6, 6) (the paper's `J1^-1`, equation 2): `l_dot = J [v, omega]`;
    /// row i is `[n_i, r_i x n_i]` (r_i from the platform origin to joint i, base frame).
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let (poses, lead) = poses(&pos, &rot, &[])?;
        let out = self.run(py, poses.len(), 36, |m, r, d, o| {
            update_position(m, d, &poses[r]);
            o.copy_from_slice(d.jacobian.transpose().as_slice());
            Ok(())
        })?;
        output(py, out, &lead, &[6, 6])
    }

    /// Condition number (...) of the Jacobian with its rotational columns divided by the mean
    /// platform joint radius (dimensionless); infinite at a singularity.
    fn condition_number<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let (poses, lead) = poses(&pos, &rot, &[])?;
        let out = self.run(py, poses.len(), 1, |m, r, d, o| {
            update_position(m, d, &poses[r]);
            o[0] = condition_number(m, d);
            Ok(())
        })?;
        output(py, out, &lead, &[])
    }

    /// Leg rates (..., 6) m/s from the platform twist (..., 6): equation (2).
    fn leg_rates<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let tw = Arg::new(twist, "twist", &[6])?;
        let (poses, lead) = poses(&pos, &rot, &[&tw])?;
        let out = self.run(py, poses.len(), 6, |m, r, d, o| {
            update_velocity(m, d, &poses[r], &v6(tw.row(r)));
            o.copy_from_slice(d.leg_rates_m_s.as_slice());
            Ok(())
        })?;
        output(py, out, &lead, &[6])
    }

    /// Leg accelerations (..., 6) m/s^2 from the twist and its rate `[v_dot, alpha]` (..., 6):
    /// equation (5) with the exact d/dt term.
    fn leg_accelerations<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
        twist_rate: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let tw = Arg::new(twist, "twist", &[6])?;
        let acc = Arg::new(twist_rate, "twist_rate", &[6])?;
        let (poses, lead) = poses(&pos, &rot, &[&tw, &acc])?;
        let out = self.run(py, poses.len(), 6, |m, r, d, o| {
            update_velocity(m, d, &poses[r], &v6(tw.row(r)));
            o.copy_from_slice(leg_accelerations(d, &v6(acc.row(r))).as_slice());
            Ok(())
        })?;
        output(py, out, &lead, &[6])
    }

    /// Wrench on the platform (..., 6) of axial leg forces (..., 6) N: `J^T f` (equation 20).
    fn leg_forces_to_wrench<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        leg_forces: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let f = Arg::new(leg_forces, "leg_forces", &[6])?;
        let (poses, lead) = poses(&pos, &rot, &[&f])?;
        let out = self.run(py, poses.len(), 6, |m, r, d, o| {
            update_position(m, d, &poses[r]);
            o.copy_from_slice(leg_forces_to_wrench(d, &v6(f.row(r))).as_slice());
            Ok(())
        })?;
        output(py, out, &lead, &[6])
    }

    /// Axial leg forces (..., 6) N that produce a wrench (..., 6) on the platform: `J^-T W`.
    fn wrench_to_leg_forces<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        wrench: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let w = Arg::new(wrench, "wrench", &[6])?;
        let (poses, lead) = poses(&pos, &rot, &[&w])?;
        let out = self.run(py, poses.len(), 6, |m, r, d, o| {
            update_position(m, d, &poses[r]);
            o.copy_from_slice(wrench_to_leg_forces(d, &v6(w.row(r)))?.as_slice());
            Ok(())
        })?;
        output(py, out, &lead, &[6])
    }

    /// Axial drive forces (..., 6) N for a motion and an external wrench on the platform: the
    /// inverse dynamics with leg inertia, equations (7)-(17) and (20) corrected.
    #[pyo3(signature = (position, rotation, twist, twist_rate, wrench_ext = None))]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
        twist_rate: &Bound<'py, PyAny>,
        wrench_ext: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let tw = Arg::new(twist, "twist", &[6])?;
        let acc = Arg::new(twist_rate, "twist_rate", &[6])?;
        let we = wrench_ext
            .map(|w| Arg::new(w, "wrench_ext", &[6]))
            .transpose()?;
        let mut others = vec![&tw, &acc];
        others.extend(we.as_ref());
        let (poses, lead) = poses(&pos, &rot, &others)?;
        let out = self.run(py, poses.len(), 6, |m, r, d, o| {
            let w = we.as_ref().map_or(Vector6::zeros(), |a| v6(a.row(r)));
            let f =
                dynamics::inverse_dynamics(m, d, &poses[r], &v6(tw.row(r)), &v6(acc.row(r)), &w)?;
            o.copy_from_slice(f.as_slice());
            Ok(())
        })?;
        output(py, out, &lead, &[6])
    }

    /// Platform twist rate (..., 6) from axial leg forces (..., 6) N and an external wrench:
    /// forward dynamics. `reflected_inertia` (..., 6) kg adds a drive inertia per leg.
    #[pyo3(signature = (position, rotation, twist, leg_forces, wrench_ext = None, reflected_inertia = None))]
    #[allow(clippy::too_many_arguments)]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
        leg_forces: &Bound<'py, PyAny>,
        wrench_ext: Option<&Bound<'py, PyAny>>,
        reflected_inertia: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let tw = Arg::new(twist, "twist", &[6])?;
        let f = Arg::new(leg_forces, "leg_forces", &[6])?;
        let we = wrench_ext
            .map(|w| Arg::new(w, "wrench_ext", &[6]))
            .transpose()?;
        let mr = reflected_inertia
            .map(|w| Arg::new(w, "reflected_inertia", &[6]))
            .transpose()?;
        if let Some(a) = &mr {
            a.check_range(0.0, f64::MAX, "must be >= 0")?;
        }
        let mut others = vec![&tw, &f];
        others.extend(we.as_ref());
        others.extend(mr.as_ref());
        let (poses, lead) = poses(&pos, &rot, &others)?;
        let out = self.run(py, poses.len(), 6, |m, r, d, o| {
            let w = we.as_ref().map_or(Vector6::zeros(), |a| v6(a.row(r)));
            let inertia = mr.as_ref().map_or(PerLeg::zeros(), |a| v6(a.row(r)));
            let acc = dynamics::forward_dynamics(
                m,
                d,
                &poses[r],
                &v6(tw.row(r)),
                &v6(f.row(r)),
                &w,
                &inertia,
            )?;
            o.copy_from_slice(acc.as_slice());
            Ok(())
        })?;
        output(py, out, &lead, &[6])
    }

    /// Joint-space terms of equation (28): `(M_l (..., 6, 6) kg, Q_l l_dot (..., 6) N,
    /// G_l (..., 6) N)` with `f = M_l l_ddot + Q_l l_dot + G_l`.
    fn joint_space_terms<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
    ) -> PyResult<(Out<'py>, Out<'py>, Out<'py>)> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let tw = Arg::new(twist, "twist", &[6])?;
        let (poses, lead) = poses(&pos, &rot, &[&tw])?;
        let out = self.run(py, poses.len(), 48, |m, r, d, o| {
            let t = dynamics::joint_space_terms(m, d, &poses[r], &v6(tw.row(r)))?;
            o[..36].copy_from_slice(t.mass_kg.transpose().as_slice());
            o[36..42].copy_from_slice(t.velocity_n.as_slice());
            o[42..].copy_from_slice(t.gravity_n.as_slice());
            Ok(())
        })?;
        let (mut mm, mut q, mut g) = (vec![], vec![], vec![]);
        for row in out.chunks(48) {
            mm.extend_from_slice(&row[..36]);
            q.extend_from_slice(&row[36..42]);
            g.extend_from_slice(&row[42..]);
        }
        Ok((
            output(py, mm, &lead, &[6, 6])?,
            output(py, q, &lead, &[6])?,
            output(py, g, &lead, &[6])?,
        ))
    }

    /// Kinetic and potential energy of platform and legs, `(kinetic (...), potential (...))` J.
    fn energy<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
    ) -> PyResult<(Out<'py>, Out<'py>)> {
        let pos = Arg::new(position, "position", &[3])?;
        let rot = Arg::new(rotation, "rotation", &[3, 3])?;
        let tw = Arg::new(twist, "twist", &[6])?;
        let (poses, lead) = poses(&pos, &rot, &[&tw])?;
        let out = self.run(py, poses.len(), 2, |m, r, d, o| {
            let e = dynamics::energy(m, d, &poses[r], &v6(tw.row(r)));
            o[0] = e.kinetic_j;
            o[1] = e.potential_j;
            Ok(())
        })?;
        let k = out.iter().step_by(2).copied().collect();
        let p = out.iter().skip(1).step_by(2).copied().collect();
        Ok((output(py, k, &lead, &[])?, output(py, p, &lead, &[])?))
    }

    /// Motor torque (N m) holding an axial leg force (N): `F P / (2 pi eta)` (eq. 30 corrected).
    fn leg_force_to_motor_torque<'py>(
        &self,
        py: Python<'py>,
        leg_force: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.elementwise(py, leg_force, "leg_force", |m, v| {
            actuator::leg_force_to_motor_torque(m.actuator(), v)
        })
    }

    /// Axial leg force (N) of a motor torque (N m): `2 pi eta tau / P`.
    fn motor_torque_to_leg_force<'py>(
        &self,
        py: Python<'py>,
        torque: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.elementwise(py, torque, "torque", |m, v| {
            actuator::motor_torque_to_leg_force(m.actuator(), v)
        })
    }

    /// Motor current (A) of a motor torque (N m): `tau / K_t` (equation 22).
    fn motor_torque_to_current<'py>(
        &self,
        py: Python<'py>,
        torque: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.elementwise(py, torque, "torque", |m, v| {
            actuator::motor_torque_to_current(m.actuator(), v)
        })
    }

    /// Motor torque (N m) of a motor current (A): `K_t i` (equation 22).
    fn current_to_motor_torque<'py>(
        &self,
        py: Python<'py>,
        current: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.elementwise(py, current, "current", |m, v| {
            actuator::current_to_motor_torque(m.actuator(), v)
        })
    }

    /// Motor angle (rad) at a leg length (m), zero at `min_length` (equation 27).
    fn leg_length_to_motor_angle<'py>(
        &self,
        py: Python<'py>,
        length: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.elementwise(py, length, "length", actuator::leg_length_to_motor_angle)
    }

    /// Leg length (m) at a motor angle (rad) (equation 27).
    fn motor_angle_to_leg_length<'py>(
        &self,
        py: Python<'py>,
        angle: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.elementwise(py, angle, "angle", actuator::motor_angle_to_leg_length)
    }

    /// Friction force (..., 6) N along each leg at leg rates (..., 6) m/s, opposing the
    /// motion: each leg's own Coulomb and viscous friction (the calibration of a calibrated
    /// platform file, or the actuator section) with a tanh zero crossing (equation 28). A
    /// scalar is the same rate for every leg.
    fn friction_force<'py>(
        &self,
        py: Python<'py>,
        leg_rate: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v = per_leg(leg_rate, "leg_rate")?;
        let lead = v.lead().to_vec();
        let out = (0..rows(&lead))
            .flat_map(|r| {
                let v = v.row(r);
                (0..6).map(move |i| self.model.leg_friction_force(i, v[i]))
            })
            .collect();
        output(py, out, &lead, &[6])
    }

    /// Measured motor current (..., 6) A that drives the legs with axial forces (..., 6) N
    /// (from the inverse dynamics) at leg rates (..., 6) m/s and accelerations (..., 6) m/s^2,
    /// through the drive inertia and friction: equation (28) per leg with each leg's friction,
    /// force per ampere and current offset (a calibrated platform file's, or the nominal
    /// actuator's). A scalar is the same value for every leg.
    fn motor_current<'py>(
        &self,
        py: Python<'py>,
        leg_force: &Bound<'py, PyAny>,
        leg_rate: &Bound<'py, PyAny>,
        leg_acceleration: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = per_leg(leg_force, "leg_force")?;
        let v = per_leg(leg_rate, "leg_rate")?;
        let a = per_leg(leg_acceleration, "leg_acceleration")?;
        let lead = common_lead(&[&f, &v, &a])?;
        let out = (0..rows(&lead))
            .flat_map(|r| {
                let (f, v, a) = (f.row(r), v.row(r), a.row(r));
                (0..6).map(move |i| self.model.leg_motor_current(i, f[i], v[i], a[i]))
            })
            .collect();
        output(py, out, &lead, &[6])
    }

    fn __repr__(&self) -> String {
        format!(
            "Platform(platform mass {} kg, legs {}-{} m)",
            self.model.platform_mass_kg, self.model.min_length_m, self.model.max_length_m
        )
    }
}
