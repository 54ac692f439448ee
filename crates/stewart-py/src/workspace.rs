//! The workspace checks (`stewart_core::workspace`) over arrays, with the Python lock released.

use crate::arrays::{arg, output, Arg};
use crate::errors::to_py;
use crate::platform::{platform_arg, poses};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use stewart_core::frames::Frames;
use stewart_core::params::LimitParams;
use stewart_core::pose::Twist;
use stewart_core::workspace::{
    check_pose, max_travel_in, validate_move_in, Check, Layer, Reach, CHECKS,
};

/// A layer's limits: a dict of the `[limits]` names to numbers (or None), `what` naming the
/// argument in messages ("limits", "machine_limits").
fn limits_arg(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<LimitParams> {
    let mut l = LimitParams::default();
    let Some(obj) = obj else { return Ok(l) };
    if obj.is_none() {
        return Ok(l);
    }
    let dict = obj
        .cast::<PyDict>()
        .map_err(|_| crate::arrays::wrong_type(obj, what, "a dict of limit names to numbers"))?;
    for (k, v) in dict.iter() {
        let name: String = k
            .extract()
            .map_err(|_| crate::arrays::wrong_type(&k, what, "a dict with str keys"))?;
        let value = if v.is_none() {
            None
        } else {
            Some(crate::arrays::number(&v, &format!("{what}[{name:?}]"))?)
        };
        let Some(slot) = Check::from_limit_name(&name).and_then(|c| c.limit_mut(&mut l)) else {
            let names: Vec<_> = CHECKS.iter().filter_map(|c| c.limit_name()).collect();
            return Err(crate::errors::input(format!(
                "{what}: unknown limit {name:?}; use {}",
                names.join(", ")
            )));
        };
        *slot = value;
    }
    l.validate().map_err(|e| to_py(&e, what))?;
    Ok(l)
}

/// The layers above the platform file's: the machine file's and the session's.
struct Layers {
    machine: LimitParams,
    session: LimitParams,
}

impl Layers {
    fn from_args(
        machine: Option<&Bound<'_, PyAny>>,
        session: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(Self {
            machine: limits_arg(machine, "machine_limits")?,
            session: limits_arg(session, "limits")?,
        })
    }

    fn reach(&self, model: &stewart_core::Model) -> Reach {
        Reach::layered(
            model,
            &[
                (Layer::Machine, self.machine),
                (Layer::Session, self.session),
            ],
        )
    }
}

/// The frames poses are given in: `frame` "base" (default) or "work" (the platform file's
/// `[frames] work`), `tool` whether they are of the tool frame (`[frames] tool`).
fn frames_arg(
    model: &stewart_core::Model,
    frame: Option<&Bound<'_, PyAny>>,
    tool: Option<&Bound<'_, PyAny>>,
) -> PyResult<Frames> {
    let work = match frame {
        None => false,
        Some(f) if f.is_none() => false,
        Some(f) => match crate::arrays::text(f, "frame")? {
            "base" => false,
            "work" => true,
            other => {
                return Err(crate::errors::input(format!(
                    "frame: {other:?} is not a frame; use \"base\" or \"work\""
                )))
            }
        },
    };
    let tool = match tool {
        None => false,
        Some(t) => crate::arrays::flag(t, "tool")?,
    };
    let frames = Frames::from_params(&model.params.frames).map_err(|e| to_py(&e, "platform"))?;
    Ok(frames.select(work, tool))
}

use stewart_core::Pose;

/// What every check here takes besides its poses: the limit layers (the platform file's, then
/// `machine_limits` and the session's `limits`) and the frames the poses are in.
fn setting(
    model: &stewart_core::Model,
    machine_limits: Option<&Bound<'_, PyAny>>,
    limits: Option<&Bound<'_, PyAny>>,
    frame: Option<&Bound<'_, PyAny>>,
    tool: Option<&Bound<'_, PyAny>>,
) -> PyResult<(Reach, Frames)> {
    let layers = Layers::from_args(machine_limits, limits)?;
    Ok((layers.reach(model), frames_arg(model, frame, tool)?))
}

/// The names of the checks, in the order of the arrays below.
fn names() -> Vec<&'static str> {
    CHECKS.iter().map(|c| c.name()).collect()
}

/// The pose checks at a batch of poses (`position` (..., 3) m, `rotation` (..., 3, 3): the
/// platform's in the base frame, or with `frame="work"` in the work frame and with `tool=True`
/// the tool frame's, the platform file's `[frames]`). `limits` and `machine_limits`: the
/// session's and the machine file's layers (dicts of the `[limits]` names). Returns a dict: `checks` (the names, 7), `failed` (..., 7) bool as float 0/1 and
/// `value` (..., 7) the worst value of each check (stroke: largest excess beyond the stroke,
/// m, negative inside; joint angles rad; leg distance m; condition number; speed and force
/// NaN: they need a motion), `ok` (...,) 0/1.
#[pyfunction]
#[pyo3(signature = (platform, position, rotation, limits = None, *, machine_limits = None, frame = None, tool = None))]
#[allow(clippy::too_many_arguments)]
fn check_poses<'py>(
    py: Python<'py>,
    platform: &Bound<'py, PyAny>,
    position: &Bound<'py, PyAny>,
    rotation: &Bound<'py, PyAny>,
    limits: Option<&Bound<'py, PyAny>>,
    machine_limits: Option<&Bound<'py, PyAny>>,
    frame: Option<&Bound<'py, PyAny>>,
    tool: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let platform = platform_arg(platform)?;
    let model = platform.model();
    let (reach, frames) = setting(model, machine_limits, limits, frame, tool)?;
    let pos = Arg::new(position, "position", &[3])?;
    let rot = Arg::new(rotation, "rotation", &[3, 3])?;
    let (poses, lead) = poses(&pos, &rot, &[])?;
    let (failed, value, ok) = py.detach(|| {
        let mut data = model.data();
        let (mut failed, mut value, mut ok) = (vec![], vec![], vec![]);
        for p in &poses {
            let r = check_pose(model, &reach, &mut data, &frames.platform_pose(p));
            failed.extend(r.failed.iter().map(|&f| f as u8 as f64));
            value.extend(r.value.iter());
            ok.push(r.ok() as u8 as f64);
        }
        (failed, value, ok)
    });
    let d = PyDict::new(py);
    d.set_item("checks", PyList::new(py, names())?)?;
    d.set_item("failed", output(py, failed, &lead, &[7])?)?;
    d.set_item("value", output(py, value, &lead, &[7])?)?;
    d.set_item("ok", output(py, ok, &lead, &[])?)?;
    Ok(d)
}

fn one_pose(
    position: &Bound<'_, PyAny>,
    rotation: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<Pose> {
    let pos = Arg::new(position, "position", &[3])?;
    let rot = Arg::new(rotation, "rotation", &[3, 3])?;
    let (p, lead) = poses(&pos, &rot, &[])?;
    if !lead.is_empty() {
        return Err(crate::errors::input(format!(
            "{what}: one pose, not a batch"
        )));
    }
    Ok(p[0])
}

/// Checks the move from one pose to another (`from_position` (3,) m, `from_rotation` (3, 3),
/// the same for `to_`) in `duration` s (minimum-jerk timing), every `step` s: stroke, joint
/// angles, leg distance, condition number, leg speed, leg force. Returns a dict: `ok`,
/// `samples`, and `checks`: a list of dicts `name`, `unit`, `first_failure_s` (None if it
/// never failed), `worst` (the worst value along the move), `legs` (the leg or the pair,
/// 1-based; 0 for none), `layer` (the limit layer it is held to: "platform file", "machine
/// file" or "session"). `limits`, `machine_limits`: dicts of the session's and the machine
/// file's limits (names as the platform file's `[limits]`), intersected with the platform
/// file's. `frame="work"`, `tool=True`: the poses are the tool frame's in the work frame, and
/// the move is of the tool (the platform file's `[frames]`).
#[pyfunction]
#[pyo3(name = "validate_move", signature = (platform, from_position, from_rotation, to_position, to_rotation, duration, step = 1e-3, limits = None, *, machine_limits = None, frame = None, tool = None))]
#[allow(clippy::too_many_arguments)]
fn validate_move_between<'py>(
    py: Python<'py>,
    platform: &Bound<'py, PyAny>,
    from_position: &Bound<'py, PyAny>,
    from_rotation: &Bound<'py, PyAny>,
    to_position: &Bound<'py, PyAny>,
    to_rotation: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::num::duration)] duration: f64,
    #[pyo3(from_py_with = arg::num::step)] step: f64,
    limits: Option<&Bound<'py, PyAny>>,
    machine_limits: Option<&Bound<'py, PyAny>>,
    frame: Option<&Bound<'py, PyAny>>,
    tool: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let platform = platform_arg(platform)?;
    let model = platform.model();
    let (reach, frames) = setting(model, machine_limits, limits, frame, tool)?;
    let from = one_pose(from_position, from_rotation, "from")?;
    let to = one_pose(to_position, to_rotation, "to")?;
    let report = py
        .detach(|| {
            let mut data = model.data();
            validate_move_in(
                model, &reach, &mut data, &frames, &from, &to, duration, step,
            )
        })
        .map_err(|e| to_py(&e, ""))?;
    let d = PyDict::new(py);
    d.set_item("ok", report.ok())?;
    d.set_item("samples", report.samples)?;
    let checks = PyList::empty(py);
    for (k, c) in CHECKS.iter().enumerate() {
        let e = PyDict::new(py);
        e.set_item("name", c.name())?;
        e.set_item("unit", c.unit())?;
        e.set_item("first_failure_s", report.first_failure_s[k])?;
        e.set_item("worst", report.worst.value[k])?;
        e.set_item("legs", report.worst.legs[k])?;
        e.set_item("layer", reach.layers[k].name())?;
        checks.append(e)?;
    }
    d.set_item("checks", checks)?;
    Ok(d)
}

/// How far the platform can go from a pose (`position` (3,) m, `rotation` (3, 3)) along
/// `direction` (6,) `[v; omega]` (the pose at `s`: origin moved by `s v`, turned by
/// `exp(s omega)`, base frame) with every pose check passing, up to `max_travel`; 0 if the pose
/// itself fails. With `frame="work"`, `tool=True` the pose is the tool frame's in the work
/// frame and the direction moves the tool point and turns the tool in W's axes. `limits`,
/// `machine_limits` as for `validate_move`.
#[pyfunction]
#[pyo3(name = "max_travel", signature = (platform, position, rotation, direction, max_travel = 2.0, limits = None, *, machine_limits = None, frame = None, tool = None))]
#[allow(clippy::too_many_arguments)]
fn travel<'py>(
    py: Python<'py>,
    platform: &Bound<'py, PyAny>,
    position: &Bound<'py, PyAny>,
    rotation: &Bound<'py, PyAny>,
    direction: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::num::max_travel)] max_travel: f64,
    limits: Option<&Bound<'py, PyAny>>,
    machine_limits: Option<&Bound<'py, PyAny>>,
    frame: Option<&Bound<'py, PyAny>>,
    tool: Option<&Bound<'py, PyAny>>,
) -> PyResult<f64> {
    let platform = platform_arg(platform)?;
    let model = platform.model();
    let (reach, frames) = setting(model, machine_limits, limits, frame, tool)?;
    let pose = one_pose(position, rotation, "position")?;
    let dir = Arg::new(direction, "direction", &[6])?;
    if !dir.lead().is_empty() {
        return Err(crate::errors::input(
            "direction: one (6,) vector".to_string(),
        ));
    }
    let d = Twist::from_column_slice(dir.flat());
    py.detach(|| {
        let mut data = model.data();
        max_travel_in(model, &reach, &mut data, &frames, &pose, &d, max_travel)
    })
    .map_err(|e| to_py(&e, ""))
}

/// Registers the functions.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(check_poses, m)?)?;
    m.add_function(wrap_pyfunction!(validate_move_between, m)?)?;
    m.add_function(wrap_pyfunction!(travel, m)?)?;
    Ok(())
}
