"""A platform's motion ready to draw: poses, joints and legs, every position from the core.

Joint positions come from the platform model (``Platform.base_joints``,
``Platform.platform_joints``) and the legs from its inverse kinematics at each pose
(``Platform.inverse_kinematics``: the platform joints are the base joints plus the leg vectors);
leg forces from currents and from the wrench through the core's maps. Nothing here re-derives
the kinematics; what is computed here is presentation (colours, a polygon's order).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from stewart._core import (
    ArgumentTypeError,
    Platform,
    euler_zxz_to_rotation,
    quaternion_to_rotation,
    rotation_to_quaternion,
)
from stewart.view.source import POSE, WRENCH, Log, LogError, check_columns, is_log, load_log

if TYPE_CHECKING:
    from stewart.recording import Recording
    from stewart.simulate import SimulationResult

STATES = ("ready", "running", "holding", "stopping", "stopped", "fault")
"""The supervisor's states by their code in the log's ``supervisor_state`` column."""
ARROW_SCALE = 0.004
"""Length of a force arrow per newton, m/N (100 N: 0.4 m), in every view."""
FORCE_COLOR_MIN = 50.0
"""Leg force of full colour, N, at the least: a free run's noise stays pale."""


@dataclass
class Motion:
    """A platform's motion over time, in the base frame (SI units).

    Attributes
    ----------
    source : str
        Where it came from (a run's folder, a recording), for titles.
    platform : Platform
        The model the geometry comes from.
    time : numpy.ndarray
        (n,) sample times, s.
    position, quaternion, rotation : numpy.ndarray
        The measured pose (forward kinematics of the encoders): origin (n, 3) m, rotation as a
        unit quaternion (n, 4) ``w, x, y, z`` and as a matrix (n, 3, 3).
    platform_joints : numpy.ndarray
        (n, 6, 3) the platform's joint centres, m: base joints plus the core's leg vectors.
    lengths : numpy.ndarray
        (n, 6) measured leg lengths, m.
    leg_rates : numpy.ndarray or None
        (n, 6) leg velocities the drives report, m/s.
    drive_force : numpy.ndarray
        (n, 6) the force each motor exerts along its leg, N, from its current (the core's
        current -> torque -> leg force): the filtered current, the raw one in a sample
        without it; NaN where the sample has no current.
    external_leg_force : numpy.ndarray or None
        (n, 6) the estimated external wrench as leg forces, N (the core's
        ``wrench_to_leg_forces``); zero without contact.
    reference_position, reference_quaternion : numpy.ndarray or None
        The reference pose, m and ``w, x, y, z``.
    reference_joints : numpy.ndarray or None
        (n, 6, 3) the platform joints at the reference pose, m.
    wrench_estimated, wrench_applied : numpy.ndarray or None
        (n, 6) ``fx, fy, fz`` N, ``mx, my, mz`` N m about the platform origin (applied: only
        a simulation knows it).
    arrow_origin : numpy.ndarray or None
        (n, 3) where the force arrows start, m: the compliance centre (``impedance.center``,
        from the log's ``*_center_*`` columns) on the measured pose; the platform origin
        where the source has none (``None``).
    supervisor_state : numpy.ndarray or None
        (n,) codes, see :data:`STATES`, at the samples drawn.
    log_time : numpy.ndarray or None
        The time of every sample of the log, s, those without a measured pose too (a
        machine's after its stop: the stop is shown, not skipped): the times of ``series``
        and ``state_code``; None: ``time`` (see :attr:`series_times`).
    state_code : numpy.ndarray or None
        The supervisor's codes at ``log_time``; None: ``supervisor_state`` (see
        :attr:`supervisor_track`).
    events : list of tuple
        The supervisor's events ``(time s, cause, state)``.
    series : dict of str to numpy.ndarray
        Every column of the source by name (SI units), for time series, at ``series_times``.
    """

    source: str
    platform: Platform
    time: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    rotation: np.ndarray
    platform_joints: np.ndarray
    lengths: np.ndarray
    drive_force: np.ndarray
    leg_rates: np.ndarray | None = None
    external_leg_force: np.ndarray | None = None
    reference_position: np.ndarray | None = None
    reference_quaternion: np.ndarray | None = None
    reference_joints: np.ndarray | None = None
    wrench_estimated: np.ndarray | None = None
    wrench_applied: np.ndarray | None = None
    supervisor_state: np.ndarray | None = None
    events: list[tuple[float, str, str]] = field(default_factory=list)
    series: dict[str, np.ndarray] = field(default_factory=dict)
    arrow_origin: np.ndarray | None = None
    log_time: np.ndarray | None = None
    state_code: np.ndarray | None = None

    @property
    def series_times(self) -> np.ndarray:
        """(m,) the times of ``series`` (every sample of the log), s."""
        return self.time if self.log_time is None else self.log_time

    @property
    def supervisor_track(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The supervisor's ``(times s, codes)`` at every sample of the log, or None."""
        if self.state_code is not None:
            return self.series_times, self.state_code
        if self.supervisor_state is None:
            return None
        return self.time, self.supervisor_state

    @property
    def arrows_from(self) -> np.ndarray:
        """(n, 3) where the force arrows start, m (see ``arrow_origin``)."""
        return self.position if self.arrow_origin is None else self.arrow_origin

    @property
    def base_joints(self) -> np.ndarray:
        """(6, 3) the base's joint centres, m (the platform model's)."""
        return np.asarray(self.platform.base_joints)

    @property
    def platform_joints_local(self) -> np.ndarray:
        """(6, 3) the platform's joint centres in the platform frame, m (the model's)."""
        return np.asarray(self.platform.platform_joints)

    @property
    def stroke_margin(self) -> np.ndarray:
        """(n, 6) each leg's distance to the nearer end of its stroke, m (< 0 beyond it)."""
        p = self.platform
        return np.asarray(np.minimum(self.lengths - p.min_length, p.max_length - self.lengths))

    def __len__(self) -> int:
        """Return the number of samples."""
        return int(self.time.size)


def quaternion_from_rotation_vector(rotvec: np.ndarray) -> np.ndarray:
    """Return unit quaternions ``w, x, y, z`` (n, 4) of rotation vectors (n, 3), rad."""
    angle = np.linalg.norm(rotvec, axis=1)
    axis = rotvec / np.maximum(angle, 1e-300)[:, None]
    return np.column_stack([np.cos(angle / 2), axis * np.sin(angle / 2)[:, None]])


def joints_at(platform: Platform, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Return the platform joints (n, 6, 3), m, base joints plus the core's leg vectors."""
    ik = platform.inverse_kinematics(position, rotation)
    return np.asarray(platform.base_joints)[None, :, :] + ik["leg_vectors"]


def hexagon_order(points: np.ndarray) -> np.ndarray:
    """Return the indices of six joints in order around their centroid (a closed outline)."""
    centred = points - points.mean(axis=0)
    return np.argsort(np.arctan2(centred[:, 1], centred[:, 0]))


def _drive_force(platform: Platform, currents: np.ndarray) -> np.ndarray:
    """Return each motor's force along its leg, N, from its current (the core's maps).

    A current a sample lacks (NaN: a dropped frame, a machine's cycle without an answer) gives
    a NaN force there (``null`` in an export), not a refused run.
    """
    currents = np.asarray(currents, dtype=float)
    out = np.full(currents.shape, np.nan)
    ok = np.isfinite(currents)
    if ok.any():  # the maps are per leg: the finite currents alone
        out[ok] = platform.motor_torque_to_leg_force(platform.current_to_motor_torque(currents[ok]))
    return out


def _currents(get: dict[str, np.ndarray]) -> np.ndarray:
    """Return (n, 6) motor currents, A: the filtered ones, the raw ones where there are none.

    ``current_filtered_*`` is the paper method's (NaN with ``momentum`` and ``kalman``, absent
    from a machine's log): a sample whose filtered currents are not all finite takes its raw
    ones (``current_raw_*``), which may still lack one (NaN).
    """
    nan = np.full((get["time_s"].size, 6), np.nan)
    raw = (
        np.column_stack([get[f"current_raw_{i}_a"] for i in range(1, 7)])
        if "current_raw_1_a" in get
        else nan
    )
    if "current_filtered_1_a" not in get:
        return raw
    filtered = np.column_stack([get[f"current_filtered_{i}_a"] for i in range(1, 7)])
    use = np.isfinite(filtered).all(axis=1)
    return np.asarray(np.where(use[:, None], filtered, raw))


def _pose(get: dict[str, np.ndarray], prefix: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    position = np.column_stack([get[f"{prefix}_{a}"] for a in POSE[:3]])
    quat = quaternion_from_rotation_vector(
        np.column_stack([get[f"{prefix}_{a}"] for a in POSE[3:]])
    )
    return position, quat, np.asarray(quaternion_to_rotation(quat))


def from_columns(
    columns: list[str],
    data: np.ndarray,
    platform: Platform,
    events: list[tuple[float, str, str]] | None = None,
    source: str = "log",
) -> Motion:
    """Return the motion of a simulation log (columns as in docs/formats.md).

    Raises
    ------
    LogError
        If a column the view needs is missing (each named).
    """
    check_columns(columns, source)
    every = {c: np.asarray(data[:, j], dtype=float) for j, c in enumerate(columns)}
    # Samples without a measured pose (a machine's before it enables or after it stops: the
    # controller did not run) have nothing to draw; their supervisor state and columns are
    # kept (state_*, series).
    meas = [columns.index(f"meas_{a}") for a in POSE]
    posed = np.all(np.isfinite(data[:, meas]), axis=1)
    data = data[posed]
    if data.shape[0] == 0:
        raise LogError(f"{source}: no sample with a measured pose")
    get = {c: np.asarray(data[:, j], dtype=float) for j, c in enumerate(columns)}
    position, quat, rotation = _pose(get, "meas")
    ref_pos, ref_quat, ref_rot = _pose(get, "ref")
    legs = np.column_stack([get[f"leg_length_{i}_m"] for i in range(1, 7)])
    est = np.column_stack([get[f"est_{a}"] for a in WRENCH])
    currents = _currents(get)
    # The applied wrench only where the log has it (a simulation's): no channel of nulls else.
    applied = (
        np.column_stack([get[f"applied_{a}"] for a in WRENCH])
        if all(f"applied_{a}" in get for a in WRENCH)
        else None
    )
    return Motion(
        source=source,
        platform=platform,
        time=get["time_s"],
        position=position,
        quaternion=quat,
        rotation=rotation,
        platform_joints=joints_at(platform, position, rotation),
        lengths=legs,
        drive_force=_drive_force(platform, currents),
        leg_rates=np.column_stack([get[f"leg_rate_{i}_m_s"] for i in range(1, 7)]),
        external_leg_force=_leg_forces(platform, position, rotation, est),
        reference_position=ref_pos,
        reference_quaternion=ref_quat,
        reference_joints=joints_at(platform, ref_pos, ref_rot),
        wrench_estimated=est,
        wrench_applied=applied,
        supervisor_state=get["supervisor_state"].astype(int),
        events=list(events or []),
        series=every,
        arrow_origin=_center(get, position),
        log_time=every["time_s"],
        state_code=every["supervisor_state"].astype(int),
    )


def _center(get: dict[str, np.ndarray], position: np.ndarray) -> np.ndarray | None:
    """Return the compliance centre on the measured pose, or None.

    Its offset from the origin as the log has it (``true_center_* - true_*``, base frame) added
    to the measured position; None without those columns or with the centre at the origin.
    """
    names = [f"{k}_{a}_m" for k in ("true_center", "true") for a in "xyz"]
    if not all(n in get for n in names):
        return None
    offset = np.column_stack([get[f"true_center_{a}_m"] - get[f"true_{a}_m"] for a in "xyz"])
    if not np.any(np.abs(offset) > 1e-12):
        return None
    return np.asarray(position + offset)


def _leg_forces(
    platform: Platform, position: np.ndarray, rotation: np.ndarray, wrench: np.ndarray
) -> np.ndarray:
    ok = np.isfinite(wrench).all(axis=1)
    out = np.full((wrench.shape[0], 6), np.nan)
    if ok.any():
        out[ok] = platform.wrench_to_leg_forces(position[ok], rotation[ok], wrench[ok])
    return out


def from_log(log: Log) -> Motion:
    """Return the motion of a log read by :func:`stewart.view.source.load_log`."""
    return from_columns(log.columns, log.data, log.platform, log.events, log.source)


def from_result(result: SimulationResult) -> Motion:
    """Return the motion of a run in memory (``stewart.simulate.run``)."""
    return from_columns(
        result.columns, result.data, result.scenario.platform(), result.events, "simulation"
    )


def from_recording(recording: Recording, platform: Platform, source: str = "recording") -> Motion:
    """Return the motion of a recording (a machine's log, docs/formats.md).

    The pose is the core's forward kinematics of the leg lengths; the estimated wrench is
    ``stewart.recording.estimate`` with its defaults (the momentum observer); a recording has
    no applied wrench and no supervisor state.
    """
    from stewart.recording import estimate

    lengths = np.asarray(recording.leg_lengths, dtype=float)
    position, rotation, _ = platform.forward_kinematics(lengths)
    quat = np.asarray(rotation_to_quaternion(rotation))
    wrench = np.asarray(estimate(platform, recording).wrench, dtype=float)
    series: dict[str, np.ndarray] = {"time_s": recording.time}
    for i in range(6):
        series[f"leg_length_{i + 1}_m"] = lengths[:, i]
        series[f"motor_current_{i + 1}_a"] = recording.currents[:, i]
        if recording.leg_rates is not None:
            series[f"leg_rate_{i + 1}_m_s"] = recording.leg_rates[:, i]
    for i, a in enumerate(WRENCH):
        series[f"est_{a}"] = wrench[:, i]
    motion = Motion(
        source=source,
        platform=platform,
        time=np.asarray(recording.time, dtype=float),
        position=position,
        quaternion=quat,
        rotation=rotation,
        platform_joints=joints_at(platform, position, rotation),
        lengths=lengths,
        drive_force=_drive_force(platform, recording.currents),
        leg_rates=recording.leg_rates,
        external_leg_force=_leg_forces(platform, position, rotation, wrench),
        wrench_estimated=wrench,
        series=series,
    )
    ref = recording.reference
    if ref is not None and np.isfinite(ref).all():
        ref_rot = np.asarray(euler_zxz_to_rotation(ref[:, 3:]))
        motion.reference_position = ref[:, :3]
        motion.reference_quaternion = np.asarray(rotation_to_quaternion(ref_rot))
        motion.reference_joints = joints_at(platform, ref[:, :3], ref_rot)
        for i, a in enumerate(("x_m", "y_m", "z_m", "phi_rad", "theta_rad", "psi_rad")):
            series[f"ref_{a}"] = ref[:, i]
    return motion


def load_motion(
    source: str | os.PathLike[str] | Motion | SimulationResult | Log | Recording,
    platform: Platform | str | os.PathLike[str] | None = None,
) -> tuple[Motion, list[str]]:
    """Return the motion of a run's folder, a ``log.csv``, a recording or a run in memory.

    Parameters
    ----------
    source : str, os.PathLike, Motion, SimulationResult, Log or Recording
        A run's folder, its ``log.csv``, a ``recording.csv`` (any CSV whose first column is
        not ``time_s``), or what those are read into (a machine's run: its ``Recording``).
    platform : Platform, str or os.PathLike, optional
        The platform (file or preset name): a run's own (``run.json``) by default, the
        ``reference`` preset for a recording.

    Returns
    -------
    Motion
        The motion.
    list of str
        The files read (outputs may not replace them).

    Raises
    ------
    LogError, RecordingError
        If a file is missing or malformed (named with what is wrong).
    """
    from stewart.platform import load_platform
    from stewart.recording import Recording, read_recording
    from stewart.simulate import SimulationResult

    def model() -> Platform:
        if isinstance(platform, Platform):
            return platform
        return load_platform(platform or "reference")

    if isinstance(source, Recording):
        return from_recording(source, model(), "recording"), []
    if isinstance(source, Motion):
        return source, []
    if isinstance(source, SimulationResult):
        return from_result(source), []
    if isinstance(source, Log):
        return from_log(source), [str(f) for f in source.files]
    if not isinstance(source, str | os.PathLike):
        raise ArgumentTypeError(
            f"`source` must be a path, Motion, SimulationResult or Log, got {type(source).__name__}"
        )
    from pathlib import Path

    path = Path(source)
    if path.is_file() and not is_log(path):
        return from_recording(read_recording(path), model(), str(path)), [str(path)]
    log = load_log(path, platform)
    return from_log(log), [str(f) for f in log.files]


def force_colors(force: np.ndarray, scale: float | None = None) -> np.ndarray:
    """Return RGB colours (..., 3) uint8 for leg forces, N: blue pushing, grey none, red pulling.

    ``scale`` (N) is the force of full colour; default the largest finite ``|force|``, at
    least :data:`FORCE_COLOR_MIN`.
    """
    f = np.nan_to_num(np.asarray(force, dtype=float))
    s = scale if scale else max(float(np.abs(f).max()), FORCE_COLOR_MIN)
    u = np.clip(f / s, -1.0, 1.0)[..., None]
    grey, red, blue = (
        np.array([150.0, 150, 150]),
        np.array([220.0, 40, 30]),
        np.array([30.0, 90, 220]),
    )
    rgb = np.where(u >= 0, grey + u * (red - grey), grey - u * (blue - grey))
    return np.asarray(rgb.astype(np.uint8))


def margin_colors(margin: np.ndarray, stroke: float) -> np.ndarray:
    """Return RGB colours (..., 3) uint8 for distances to the stroke's ends, m.

    Green at mid-stroke (``stroke / 2`` from both ends), yellow at a quarter, red at an end or
    beyond it.
    """
    m = np.nan_to_num(np.asarray(margin, dtype=float))
    u = np.clip(m / (stroke / 2), 0.0, 1.0)[..., None]
    red, yellow, green = (
        np.array([220.0, 40, 30]),
        np.array([230.0, 190, 40]),
        np.array([40.0, 170, 70]),
    )
    rgb = np.where(u < 0.5, red + 2 * u * (yellow - red), yellow + (2 * u - 1) * (green - yellow))
    return np.asarray(rgb.astype(np.uint8))


def leg_colors(motion: Motion, by: str = "force") -> np.ndarray:
    """Return (n, 6, 3) uint8 leg colours: ``by="force"`` (external leg force) or ``"stroke"``.

    Raises
    ------
    InputError
        For another ``by``.
    """
    from stewart._core import InputError

    if by == "force":
        forces = motion.external_leg_force
        if forces is None:
            forces = motion.drive_force
        return force_colors(forces)
    if by == "stroke":
        p = motion.platform
        return margin_colors(motion.stroke_margin, p.max_length - p.min_length)
    raise InputError(f"legs coloured by {by!r}: use 'force' or 'stroke'")


def frame_indices(time: np.ndarray, fps: float, max_frames: int) -> np.ndarray:
    """Return sample indices for frames ``1 / fps`` apart, at most ``max_frames`` of them.

    Frames are evenly spaced in time over the whole run (fewer per second when the budget
    is smaller than ``duration * fps``); each is the last sample at or before its time.
    """
    duration = float(time[-1] - time[0])
    count = int(min(max_frames, max(2, round(duration * fps) + 1)))
    at = np.linspace(time[0], time[-1], count)
    idx = np.clip(np.searchsorted(time, at, side="right") - 1, 0, time.size - 1)
    return np.unique(idx)
