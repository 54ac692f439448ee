"""A run or a recording as MCAP: Foxglove's schemas and ROS 2 shaped JSON channels.

Every message is JSON (``message_encoding="json"``) with its JSON schema (``jsonschema``,
:mod:`stewart.view.schemas`); channels and their schemas are listed in docs/formats.md, "MCAP".
Frames (``/tf``): ``base`` (the base frame, fixed), ``platform`` (the measured pose),
``platform_reference`` (the reference pose) and ``leg_1`` .. ``leg_6`` (at each base joint,
z along the leg). Times are the log's, s, as nanoseconds from zero.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from stewart._core import InputError, Platform
from stewart.extras import require
from stewart.outputs import as_path, write_file
from stewart.view.geometry import (
    ARROW_SCALE,
    STATES,
    Motion,
    hexagon_order,
    leg_colors,
    load_motion,
)
from stewart.view.schemas import SCHEMAS

LEG_NAMES = [f"leg_{i}" for i in range(1, 7)]

TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/platform/geometry": "foxglove.SceneUpdate",
    "/platform/markers": "foxglove.SceneUpdate",
    "/platform/wrench_estimated": "geometry_msgs/msg/WrenchStamped",
    "/platform/wrench_applied": "geometry_msgs/msg/WrenchStamped",
    "/legs/joint_states": "sensor_msgs/msg/JointState",
    "/supervisor/state": "stewart/msg/SupervisorState",
    "/supervisor/events": "foxglove.Log",
}
"""Every channel the export can write and its schema; a source without the data (a recording
has no applied wrench, no supervisor) leaves its channels out."""

Message = tuple[str, int, dict[str, Any]]


def _plain(a: np.ndarray | None) -> Any:
    """Return nested lists of floats for JSON, None for NaN or infinity (JSON has neither)."""
    values = np.asarray(a, dtype=float)
    out: Any = values.astype(object)
    out[~np.isfinite(values)] = None
    return out.tolist()


def _vec(v: list[float | None]) -> dict[str, float | None]:
    return {"x": v[0], "y": v[1], "z": v[2]}


def _quat(q: list[float | None]) -> dict[str, float | None]:
    """``w, x, y, z`` to a ``{x, y, z, w}`` object."""
    return {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}


def _foxglove_time(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _header(ns: int, frame: str = "base") -> dict[str, Any]:
    return {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, "frame_id": frame}


def _color(rgb: Any, alpha: float = 1.0) -> dict[str, float]:
    r, g, b = (float(c) / 255.0 for c in rgb)
    return {"r": r, "g": g, "b": b, "a": alpha}


_IDENTITY = {"position": _vec([0.0, 0.0, 0.0]), "orientation": _quat([1.0, 0.0, 0.0, 0.0])}
_PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


def _entity(ns: int, frame: str, ident: str, **primitives: list[Any]) -> dict[str, Any]:
    entity: dict[str, Any] = {
        "timestamp": _foxglove_time(ns),
        "frame_id": frame,
        "id": ident,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": frame != "base",
        "metadata": [],
    }
    for kind in _PRIMITIVES:
        entity[kind] = primitives.get(kind, [])
    return entity


def _line(kind: int, points: list[Any], color: dict[str, float], colors: list[Any]) -> Any:
    """Return a ``foxglove.LinePrimitive``: ``kind`` 1 a closed loop, 2 a list of segments."""
    return {
        "type": kind,
        "pose": _IDENTITY,
        "thickness": 0.01 if kind == 1 else 0.02,
        "scale_invariant": False,
        "points": points,
        "color": color,
        "colors": colors,
        "indices": [],
    }


def _outline(ns: int, frame: str, joints: np.ndarray, rgb: list[int], alpha: float) -> Any:
    """Return an entity of the joints' hexagon in ``frame`` (a loop around its centre)."""
    points = [_vec(p) for p in _plain(joints[hexagon_order(joints)])]
    return _entity(ns, frame, frame, lines=[_line(1, points, _color(rgb, alpha), [])])


def _rotation_onto(axis: int, u: np.ndarray) -> np.ndarray:
    """Return the shortest rotations taking a base axis onto directions, ``w, x, y, z``.

    ``axis`` 0 is x, 2 is z; ``u`` is (..., 3); a zero vector gives the identity (an arrow's
    or a leg frame's orientation: presentation only).
    """
    norm = np.linalg.norm(u, axis=-1, keepdims=True)
    d = np.where(norm > 1e-12, u / np.maximum(norm, 1e-300), 0.0)
    e = np.zeros(3)
    e[axis] = 1.0
    q = np.concatenate([1.0 + d @ e[:, None], np.cross(e, d)], axis=-1)
    q[norm[..., 0] <= 1e-12] = [1.0, 0.0, 0.0, 0.0]
    opposite = np.linalg.norm(q, axis=-1) < 1e-9
    q[opposite] = [0.0, 0.0, 1.0, 0.0]  # half a turn about y (x -> -x, z -> -z)
    return np.asarray(q / np.linalg.norm(q, axis=-1, keepdims=True))


def _transforms(ns: int, frames: list[tuple[str, Any, Any]]) -> dict[str, Any]:
    stamp = _foxglove_time(ns)
    return {
        "transforms": [
            {
                "timestamp": stamp,
                "parent_frame_id": "base",
                "child_frame_id": child,
                "translation": _vec(t),
                "rotation": _quat(q),
            }
            for child, t, q in frames
        ]
    }


def _event(ns: int, cause: str, state: str) -> dict[str, Any]:
    return {
        "timestamp": _foxglove_time(ns),
        "level": 2 if cause == "reset" else 3,
        "message": f"{cause} -> {state}",
        "name": "supervisor",
        "file": "",
        "line": 0,
    }


def messages(motion: Motion, legs_by: str = "force") -> Iterator[Message]:
    """Yield the export's messages ``(topic, time ns, message)`` in time order.

    Parameters
    ----------
    motion : Motion
        The motion (:func:`stewart.view.geometry.load_motion`).
    legs_by : str
        Colours of the leg markers: ``"force"`` or ``"stroke"``.

    Raises
    ------
    InputError
        If a sample time is negative (MCAP's times are unsigned).
    """
    track = motion.supervisor_track
    times = [motion.time, np.array([e[0] for e in motion.events], dtype=float)]
    if track is not None:
        times.append(np.asarray(track[0], dtype=float))
    first = min(float(t.min()) for t in times if t.size)
    if first < 0:
        raise InputError(f"{motion.source}: MCAP needs times >= 0 s, got {first} s")
    n = len(motion)
    stamps = [int(round(t * 1e9)) for t in motion.time.tolist()]
    units = motion.platform.inverse_kinematics(motion.position, motion.rotation)["unit_vectors"]
    base = _plain(motion.base_joints)
    leg_q = _plain(_rotation_onto(2, units))
    position, quaternion = _plain(motion.position), _plain(motion.quaternion)
    arrows_from = _plain(motion.arrows_from)
    has_ref = motion.reference_position is not None and motion.reference_quaternion is not None
    ref = (
        (_plain(motion.reference_position), _plain(motion.reference_quaternion))
        if has_ref
        else None
    )
    lengths, effort = _plain(motion.lengths), _plain(motion.drive_force)
    rates = _plain(motion.leg_rates) if motion.leg_rates is not None else [[]] * n
    joints = _plain(motion.platform_joints)
    colors = (leg_colors(motion, legs_by) / 255.0).tolist()
    wrenches = []
    for name, wrench, rgb in (
        ("estimated", motion.wrench_estimated, [230, 120, 20]),
        ("applied", motion.wrench_applied, [40, 160, 60]),
    ):
        if wrench is not None:
            force = np.nan_to_num(wrench[:, :3])
            length = np.linalg.norm(force, axis=1) * ARROW_SCALE
            orient = _plain(_rotation_onto(0, force))
            wrenches.append((name, _plain(wrench), length.tolist(), orient, _color(rgb)))
    ns0 = stamps[0]
    geometry = [
        _outline(ns0, "base", motion.base_joints, [90, 90, 90], 1.0),
        _outline(ns0, "platform", motion.platform_joints_local, [30, 30, 30], 1.0),
    ]
    if has_ref:
        geometry.append(
            _outline(ns0, "platform_reference", motion.platform_joints_local, [160] * 3, 0.4)
        )
    yield "/platform/geometry", ns0, {"deletions": [], "entities": geometry}
    # The supervisor's events and state changes, every one: also those at samples without a
    # measured pose (a machine's stop), merged in time order with the samples drawn.
    supervisor: list[Message] = []
    for t, cause, to in motion.events:
        te = int(round(t * 1e9))
        supervisor.append(("/supervisor/events", te, _event(te, cause, to)))
    if track is not None:
        state = -1
        for t, code in zip(track[0].tolist(), np.asarray(track[1]).tolist(), strict=True):
            if int(code) != state:
                state = int(code)
                ts = int(round(t * 1e9))
                name = STATES[state] if 0 <= state < len(STATES) else "unknown"
                message = {"header": _header(ts), "code": state, "state": name}
                supervisor.append(("/supervisor/state", ts, message))
    supervisor.sort(key=lambda m: m[1])  # stable: an event before the state it leads to
    e = 0
    grey = _color([150, 150, 150])
    for k in range(n):
        ns = stamps[k]
        while e < len(supervisor) and supervisor[e][1] <= ns:
            yield supervisor[e]
            e += 1
        frames = [("platform", position[k], quaternion[k])]
        if ref is not None:
            frames.append(("platform_reference", ref[0][k], ref[1][k]))
        frames += [(LEG_NAMES[i], base[i], leg_q[k][i]) for i in range(6)]
        yield "/tf", ns, _transforms(ns, frames)
        yield (
            "/legs/joint_states",
            ns,
            {
                "header": _header(ns),
                "name": LEG_NAMES,
                "position": lengths[k],
                "velocity": rates[k],
                "effort": effort[k],
            },
        )
        points = [_vec(p) for i in range(6) for p in (base[i], joints[k][i])]
        leg_colors_k = [{"r": c[0], "g": c[1], "b": c[2], "a": 1.0} for c in colors[k]]
        legs = _line(2, points, grey, [c for c in leg_colors_k for _ in (0, 1)])
        entities = [_entity(ns, "base", "legs", lines=[legs])]
        for name, w, length, orient, color in wrenches:
            yield (
                f"/platform/wrench_{name}",
                ns,
                {
                    "header": _header(ns),
                    "wrench": {"force": _vec(w[k][:3]), "torque": _vec(w[k][3:])},
                },
            )
            arrow = {
                "pose": {"position": _vec(arrows_from[k]), "orientation": _quat(orient[k])},
                "shaft_length": 0.8 * length[k],
                "shaft_diameter": 0.015,
                "head_length": 0.2 * length[k],
                "head_diameter": 0.04,
                "color": color,
            }
            entities.append(_entity(ns, "base", f"wrench_{name}", arrows=[arrow]))
        yield "/platform/markers", ns, {"deletions": [], "entities": entities}
    yield from supervisor[e:]  # after the last sample drawn


def write_messages(stream: BinaryIO, motion: Motion, legs_by: str = "force") -> dict[str, int]:
    """Write a motion's messages as MCAP (zstd chunks) to a binary stream.

    Returns
    -------
    dict of str to int
        Messages written per topic.
    """
    writer_mod = require("mcap.writer", "mcap")
    well_known = require("mcap.well_known", "mcap")
    try:  # zstd chunks where zstandard is installed (the extra), else uncompressed
        import zstandard  # noqa: F401

        compression = writer_mod.CompressionType.ZSTD
    except ImportError:
        compression = writer_mod.CompressionType.NONE
    writer = writer_mod.Writer(stream, compression=compression)
    writer.start(profile="", library="stewart")
    writer.add_metadata(
        "stewart",
        {"source": motion.source, "frames": "base, platform, platform_reference, leg_1..leg_6"},
    )
    schema_ids: dict[str, int] = {}
    channel_ids: dict[str, int] = {}
    counts: dict[str, int] = {}
    encoder = json.JSONEncoder(separators=(",", ":"), allow_nan=False)
    for topic, ns, message in messages(motion, legs_by):
        if topic not in channel_ids:
            schema = TOPICS[topic]
            if schema not in schema_ids:
                schema_ids[schema] = writer.register_schema(
                    name=schema,
                    encoding=well_known.SchemaEncoding.JSONSchema,
                    data=json.dumps(SCHEMAS[schema]).encode(),
                )
            channel_ids[topic] = writer.register_channel(
                topic=topic,
                message_encoding=well_known.MessageEncoding.JSON,
                schema_id=schema_ids[schema],
            )
        writer.add_message(
            channel_id=channel_ids[topic],
            log_time=ns,
            publish_time=ns,
            sequence=counts.get(topic, 0),
            data=encoder.encode(message).encode(),
        )
        counts[topic] = counts.get(topic, 0) + 1
    writer.finish()
    return counts


def write_mcap(
    source: Any,
    path: str | os.PathLike[str],
    platform: Platform | str | os.PathLike[str] | None = None,
    legs_by: str = "force",
    what: str = "--mcap",
) -> Path:
    """Write a run or a recording as MCAP, whole or not at all.

    The entry point for other writers (a machine's run): give it the run's folder, its
    ``log.csv``, a ``recording.csv``, or a :class:`~stewart.simulate.SimulationResult`,
    :class:`~stewart.view.source.Log` or :class:`~stewart.view.geometry.Motion`.

    Parameters
    ----------
    source : str, os.PathLike, Motion, SimulationResult or Log
        What to export (:func:`stewart.view.geometry.load_motion`).
    path : str or os.PathLike
        The ``.mcap`` file; never one of the inputs.
    platform : Platform, str or os.PathLike, optional
        The platform (default: the run's; the ``reference`` preset for a recording).
    legs_by : str
        Leg marker colours, ``"force"`` or ``"stroke"``.
    what : str
        The option that named ``path``, for messages.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    MissingDependencyError
        Without the ``mcap`` package (``pip install 'stewart[mcap]'``).
    LogError, RecordingError, OutputError
        For a missing or malformed input, or a path that cannot be written.
    """
    require("mcap.writer", "mcap")
    if as_path(path, "path").suffix.lower() != ".mcap":
        raise InputError(f"{what} {path}: an MCAP file ends in .mcap")
    motion, inputs = load_motion(source, platform)

    def write(tmp: Path) -> None:
        with tmp.open("wb") as f:
            write_messages(f, motion, legs_by)

    return write_file(path, write, inputs, what)
