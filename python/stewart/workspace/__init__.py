"""Where the platform may go: its limits at a pose, along a move, and how far it can travel.

Every check runs in the core (``stewart_core::workspace``, docs/workspace.md); this module
converts poses given as position and ZXZ Euler angles and shapes the results.

Poses are the platform origin's in the base frame B, or with ``frame="work"`` in the platform
file's work frame W and with ``tool=True`` the tool frame T's (its ``[frames]``,
docs/frames.md): the core maps them to the platform's. Limits come in layers: the platform
file's, a machine file's (``machine_limits``) and a session's (``limits``), combined as their
intersection; each check names the layer it is held to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from stewart import _core
from stewart._core import ArgumentTypeError, InputError, Platform

__all__ = ["CheckResult", "MoveCheck", "check_pose", "max_travel", "rotation", "validate_move"]


def _vector(value: object, size: int, name: str, what: str) -> np.ndarray:
    """Return ``value`` as ``size`` finite floats, refusing anything else by ``name``.

    Not numbers (a string, None, an object): ``ArgumentTypeError``; numbers of another shape
    (a batch of poses, too few) or not finite: ``InputError``.
    """
    if value is None or isinstance(value, (str, bytes)):
        raise ArgumentTypeError(f"`{name}` must be {what}, got {type(value).__name__}")
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentTypeError(
            f"`{name}` must be {what}, got {type(value).__name__} {value!r:.60}"
        ) from None
    if v.shape != (size,):
        raise InputError(f"`{name}` must be {what}, got an array of shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"`{name}` must be {what}, got {v.tolist()!r}")
    return v


def _pose(value: object, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Return a ``(position, euler_zxz)`` pair's two arrays, refusing anything else by ``name``."""
    pair = "a pair (position (3,) m, ZXZ angles (3,) rad)"
    if not isinstance(value, (tuple, list, np.ndarray)) or getattr(value, "ndim", 1) == 0:
        raise ArgumentTypeError(f"`{name}` must be {pair}, got {type(value).__name__}")
    if len(value) != 2:
        got = f"{type(value).__name__} of {len(value)}"
        raise InputError(f"`{name}` must be {pair}, got a {got} (a position alone?)")
    position = _vector(value[0], 3, f"{name} position", "three finite numbers, m")
    return position, rotation(value[1], f"{name} euler")


def rotation(euler_zxz: ArrayLike, name: str = "euler") -> np.ndarray:
    """Return the rotation matrix of ZXZ Euler angles (rad), refusing a wrong shape by name."""
    e = _vector(euler_zxz, 3, name, "three finite ZXZ angles in rad")
    return np.asarray(_core.euler_zxz_to_rotation(e))


@dataclass(frozen=True)
class CheckResult:
    """One check along a move.

    Attributes
    ----------
    name : str
        ``stroke``, ``base_joint_angle``, ``platform_joint_angle``, ``leg_distance``,
        ``condition``, ``leg_speed`` or ``leg_force``.
    unit : str
        The unit of ``worst``.
    first_failure_s : float or None
        When it first failed, s from the start; None if never.
    worst : float
        Its worst value along the move (stroke: largest excess beyond the stroke, m, negative
        inside it; leg distance: the smallest).
    legs : tuple of int
        The leg (1-6) of the worst value, or the pair for the distance; 0 for none.
    layer : str
        The limit layer the check is held to: ``platform file``, ``machine file`` or
        ``session``.
    """

    name: str
    unit: str
    first_failure_s: float | None
    worst: float
    legs: tuple[int, int]
    layer: str = "platform file"


@dataclass(frozen=True)
class MoveCheck:
    """What :func:`validate_move` found.

    Attributes
    ----------
    ok : bool
        Whether every check passed all along.
    samples : int
        Poses checked.
    checks : list of CheckResult
        Every check, in the core's order.
    """

    ok: bool
    samples: int
    checks: list[CheckResult]

    def reasons(self) -> list[CheckResult]:
        """Return the checks that failed, the earliest first."""
        failed = [c for c in self.checks if c.first_failure_s is not None]
        return sorted(failed, key=lambda c: float(c.first_failure_s or 0.0))


Limits = dict[str, float | None]


def check_pose(
    platform: Platform,
    position: ArrayLike,
    euler_zxz: ArrayLike,
    limits: Limits | None = None,
    *,
    machine_limits: Limits | None = None,
    frame: str = "base",
    tool: bool = False,
) -> dict[str, object]:
    """Check one pose (position m, ZXZ angles rad) against the platform's limits.

    The pose is the platform's in the base frame, or in ``frame="work"`` and of the tool
    (``tool=True``); ``limits`` and ``machine_limits`` are the session's and the machine file's
    layers.

    Returns
    -------
    dict
        ``ok`` (bool), ``failed`` (list of check names), ``value`` (check name -> its worst
        value at the pose; speed and force need a motion and are NaN).
    """
    out = _core.check_poses(
        platform,
        _vector(position, 3, "position", "three finite numbers, m (one pose)"),
        rotation(euler_zxz),
        limits,
        machine_limits=machine_limits,
        frame=frame,
        tool=tool,
    )
    names = list(out["checks"])
    failed = [n for n, f in zip(names, np.asarray(out["failed"]), strict=True) if f]
    value = dict(zip(names, (float(v) for v in np.asarray(out["value"])), strict=True))
    return {"ok": bool(out["ok"]), "failed": failed, "value": value}


def validate_move(
    platform: Platform,
    start: tuple[ArrayLike, ArrayLike],
    end: tuple[ArrayLike, ArrayLike],
    duration: float,
    step: float = 1e-3,
    limits: Limits | None = None,
    *,
    machine_limits: Limits | None = None,
    frame: str = "base",
    tool: bool = False,
) -> MoveCheck:
    """Check a move of the platform origin (or of the tool) from ``start`` to ``end``.

    Each pose is ``(position m, ZXZ angles rad)``, base frame; with ``frame="work"`` in the
    work frame, with ``tool=True`` of the tool frame (the platform file's ``[frames]``): the
    move is then of the tool, a straight line of its point and a turn about one axis in that
    frame. The move takes ``duration`` s, minimum-jerk timed, checked every ``step`` s.
    ``limits`` are the session's and ``machine_limits`` the machine file's (names as the
    platform file's ``[limits]``), intersected with the platform file's: each check is held to
    the tightest, and reports which layer.

    Raises
    ------
    ArgumentTypeError
        A pose that is not a pair, or a position or angles that are not numbers.
    InputError, ParameterError
        A pose that is not three finite numbers each, a duration or step not > 0.
    """
    (p0, r0), (p1, r1) = _pose(start, "start"), _pose(end, "end")
    out = _core.validate_move(
        platform,
        p0,
        r0,
        p1,
        r1,
        duration,
        step,
        limits,
        machine_limits=machine_limits,
        frame=frame,
        tool=tool,
    )
    checks = [
        CheckResult(
            name=str(c["name"]),
            unit=str(c["unit"]),
            first_failure_s=None if c["first_failure_s"] is None else float(c["first_failure_s"]),
            worst=float(c["worst"]),
            legs=(int(c["legs"][0]), int(c["legs"][1])),
            layer=str(c["layer"]),
        )
        for c in out["checks"]
    ]
    return MoveCheck(ok=bool(out["ok"]), samples=int(out["samples"]), checks=checks)


def max_travel(
    platform: Platform,
    position: ArrayLike,
    euler_zxz: ArrayLike,
    direction: ArrayLike,
    limit: float = 2.0,
    limits: Limits | None = None,
    *,
    machine_limits: Limits | None = None,
    frame: str = "base",
    tool: bool = False,
) -> float:
    """Return how far the platform (or the tool) can go from a pose along ``direction``.

    ``direction`` (6,) is ``[v; omega]``: the pose at ``s`` has the origin moved by ``s v`` and
    is turned by ``exp(s omega)``, base frame; with ``frame="work"`` and ``tool=True`` the
    tool's point moved and the tool turned in the work frame's axes. The result is the largest
    ``s`` up to ``limit`` with every pose check passing all the way; 0 if the pose itself fails.
    """
    return float(
        _core.max_travel(
            platform,
            _vector(position, 3, "position", "three finite numbers, m"),
            rotation(euler_zxz),
            _vector(direction, 6, "direction", "six finite numbers [v; omega]"),
            limit,
            limits,
            machine_limits=machine_limits,
            frame=frame,
            tool=tool,
        )
    )
