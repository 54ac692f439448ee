"""The run in Rerun: the platform in 3D, its legs, wrenches, supervisor and time series.

Entities (docs/formats.md, "Rerun recordings"): ``world`` (base frame, z up) holds the base's
joints and outline, ``world/platform`` (the measured pose) the platform's, ``world/reference``
(the reference pose) a grey ghost of it, ``world/legs`` the six legs as segments,
``world/wrench/estimated`` and ``world/wrench/applied`` the forces as arrows at the platform
origin; ``supervisor/state`` and ``supervisor/events``; ``series/<group>/<column>`` every column
of the log. One timeline, ``time`` (s from the log's clock).
"""

from __future__ import annotations

import os
import sys
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import InputError, Platform, StewartError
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

APP_ID = "stewart"


class ViewerError(StewartError):
    """The Rerun viewer cannot be opened or reached (no display, say)."""


def _rerun() -> Any:
    return require("rerun", "view")


def _outline(points: np.ndarray) -> np.ndarray:
    """Return a closed polygon through six joints (7, 3)."""
    order = hexagon_order(points)
    return np.asarray(points[np.r_[order, order[0]]])


def _xyzw(quat: np.ndarray) -> np.ndarray:
    return np.asarray(quat[:, [1, 2, 3, 0]])


def series_group(name: str) -> str:
    """Return the group of a column under ``series/``.

    The name before a leg number, else its first word; 0/1 flags together (``flags``).
    """
    from stewart.simulate import column_unit

    words = name.split("_")
    digits = [i for i, w in enumerate(words) if w.isdigit()]
    if digits:
        return "_".join(words[: digits[0]])
    if column_unit(name) == "1" and name != "supervisor_state":
        return "flags"
    return words[0]


def log_motion(rec: Any, motion: Motion, legs_by: str = "force") -> None:
    """Send a motion to a Rerun recording stream.

    Parameters
    ----------
    rec : rerun.RecordingStream
        The stream (a file or a viewer).
    motion : Motion
        The motion (:func:`stewart.view.geometry.load_motion`).
    legs_by : str
        Leg colours: ``"force"`` (the estimated external force on each leg, N: red pulling,
        blue pushing) or ``"stroke"`` (distance to the stroke's ends: green mid-stroke, red at
        an end).
    """
    rr = _rerun()
    colors = leg_colors(motion, legs_by)
    n = len(motion)
    times = [rr.TimeColumn("time", duration=motion.time)]
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    base = motion.base_joints
    rec.log(
        "world/base/outline",
        rr.LineStrips3D([_outline(base)], colors=[[170, 170, 170]], radii=0.008),
        static=True,
    )
    rec.log(
        "world/base/joints", rr.Points3D(base, radii=0.025, colors=[[200, 200, 200]]), static=True
    )
    local = motion.platform_joints_local
    rec.log(
        "world/platform/outline",
        rr.LineStrips3D([_outline(local)], colors=[[235, 235, 235]], radii=0.012),
        static=True,
    )
    rec.log(
        "world/platform/joints",
        rr.Points3D(local, radii=0.025, colors=[[235, 235, 235]]),
        static=True,
    )
    rec.send_columns(
        "world/platform",
        indexes=times,
        columns=rr.Transform3D.columns(
            translation=motion.position, quaternion=_xyzw(motion.quaternion)
        ),
    )
    if motion.reference_position is not None and motion.reference_quaternion is not None:
        rec.log(
            "world/reference/outline",
            rr.LineStrips3D([_outline(local)], colors=[[140, 170, 255, 120]], radii=0.006),
            static=True,
        )
        rec.send_columns(
            "world/reference",
            indexes=times,
            columns=rr.Transform3D.columns(
                translation=motion.reference_position,
                quaternion=_xyzw(motion.reference_quaternion),
            ),
        )
    strips = np.stack(
        [np.broadcast_to(base, motion.platform_joints.shape), motion.platform_joints], axis=2
    )
    rec.send_columns(
        "world/legs",
        indexes=times,
        columns=rr.LineStrips3D.columns(
            strips=strips.reshape(n * 6, 2, 3),
            colors=colors.reshape(n * 6, 3),
            radii=np.full(n * 6, 0.012, dtype=np.float32),
        ).partition([6] * n),
    )
    for name, wrench, color in (
        ("estimated", motion.wrench_estimated, [230, 120, 20]),
        ("applied", motion.wrench_applied, [40, 160, 60]),
    ):
        if wrench is None:
            continue
        rec.send_columns(
            f"world/wrench/{name}",
            indexes=times,
            columns=rr.Arrows3D.columns(
                origins=motion.arrows_from,
                vectors=np.nan_to_num(wrench[:, :3]) * ARROW_SCALE,
                colors=np.tile(color, (n, 1)),
                radii=np.full(n, 0.015 if name == "estimated" else 0.025, dtype=np.float32),
            ),
        )
    track = motion.supervisor_track
    if track is not None:  # at every sample of the log, those without a pose too (a stop)
        rec.send_columns(
            "supervisor/state",
            indexes=[rr.TimeColumn("time", duration=track[0])],
            columns=rr.Scalars.columns(scalars=np.asarray(track[1], dtype=float)),
        )
    for t, cause, state in motion.events:
        rec.set_time("time", duration=t)
        level = "INFO" if cause == "reset" else "WARN"
        rec.log("supervisor/events", rr.TextLog(f"{cause} -> {state}", level=level))
    series_times = [rr.TimeColumn("time", duration=motion.series_times)]
    for name, values in motion.series.items():
        if name in ("time_s", "time"):
            continue
        rec.send_columns(
            f"series/{series_group(name)}/{name}",
            indexes=series_times,
            columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)),
        )
    rec.log(
        "supervisor/legend",
        rr.TextDocument(", ".join(f"{i} {s}" for i, s in enumerate(STATES))),
        static=True,
    )


def blueprint(motion: Motion | None = None) -> Any:
    """Return the default layout: the 3D view beside the wrench, pose and supervisor panels.

    The 3D view looks at the platform's mid-height from the front right, its eye far enough
    to hold the base (from ``motion``'s joints; a 1.5 m base if None).
    """
    rrb = require("rerun.blueprint", "view")
    if motion is not None:
        radius = float(np.linalg.norm(motion.base_joints[:, :2], axis=1).max())
        height = float(np.nanmax(motion.platform_joints[:, :, 2]))
    else:
        radius, height = 0.75, 1.6
    eye = rrb.EyeControls3D(
        position=(1.7 * radius + 0.8, -2.1 * radius - 0.9, 0.7 * height + 0.5),
        look_target=(0.0, 0.0, 0.45 * height),
        eye_up=(0.0, 0.0, 1.0),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="platform", eye_controls=eye),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="series/est", name="estimated wrench"),
                rrb.TimeSeriesView(origin="series/applied", name="applied wrench"),
                rrb.TimeSeriesView(origin="series/meas", name="measured pose"),
                rrb.TimeSeriesView(origin="supervisor/state", name="supervisor state"),
                rrb.TextLogView(origin="supervisor/events", name="events"),
            ),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )


def _stream(motion: Motion) -> Any:
    """Return a new recording of its own: a random ID, the source as its name.

    Rerun merges what shares a recording ID: one made of the source (every run in memory is
    ``simulation``; a folder re-simulated keeps its path) merged two runs opened together.
    """
    rr = _rerun()
    rec = rr.RecordingStream(APP_ID, recording_id=str(uuid.uuid4()))
    rec.send_recording_name(motion.source)
    return rec


def save_rrd(
    source: Any,
    path: str | os.PathLike[str],
    platform: Platform | str | os.PathLike[str] | None = None,
    legs_by: str = "force",
    what: str = "--save",
) -> Path:
    """Write a run or a recording as a Rerun file (``.rrd``), whole or not at all.

    Parameters
    ----------
    source : str, os.PathLike, Motion, SimulationResult or Log
        A run's folder, its ``log.csv``, a ``recording.csv``, or one in memory
        (:func:`stewart.view.geometry.load_motion`).
    path : str or os.PathLike
        The ``.rrd`` file; never one of the inputs.
    platform : Platform, str or os.PathLike, optional
        The platform (default: the run's; the ``reference`` preset for a recording).
    legs_by : str
        ``"force"`` or ``"stroke"`` (see :func:`log_motion`).
    what : str
        The option that named ``path``, for messages.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    MissingDependencyError
        Without ``rerun-sdk`` (``pip install 'stewart[view]'``).
    LogError, RecordingError, OutputError
        For a missing or malformed input, or a path that cannot be written.
    """
    _rerun()
    if as_path(path, "path").suffix.lower() != ".rrd":
        raise InputError(f"{what} {path}: a Rerun file ends in .rrd")
    motion, inputs = load_motion(source, platform)

    def write(tmp: Path) -> None:
        rec = _stream(motion)
        rec.save(tmp, default_blueprint=blueprint(motion))
        log_motion(rec, motion, legs_by)
        rec.flush()
        rec.disconnect()

    return write_file(path, write, inputs, what)


def show(
    source: Any,
    platform: Platform | str | os.PathLike[str] | None = None,
    legs_by: str = "force",
) -> None:
    """Open a run or a recording in the Rerun viewer (spawned; needs a display).

    Parameters are those of :func:`save_rrd` without the file.

    Raises
    ------
    MissingDependencyError
        Without ``rerun-sdk`` (``pip install 'stewart[view]'``).
    ViewerError
        Without a display (Linux: neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` set), or if the
        viewer could not be reached.
    """
    _rerun()
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ViewerError(
            "no display to open the Rerun viewer on (DISPLAY and WAYLAND_DISPLAY unset); "
            "write a file with --save FILE.rrd and open it where there is one: rerun FILE.rrd"
        )
    motion, _ = load_motion(source, platform)
    rec = _stream(motion)
    try:
        rec.spawn(default_blueprint=blueprint(motion))
        log_motion(rec, motion, legs_by)
        rec.flush(timeout_sec=30.0)
    except RuntimeError as exc:
        raise ViewerError(f"the Rerun viewer could not be reached: {exc}") from None
