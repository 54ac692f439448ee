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
from stewart._core import InputError, Platform

__all__ = ["CheckResult", "MoveCheck", "check_pose", "max_travel", "rotation", "validate_move"]


def rotation(euler_zxz: ArrayLike, name: str = "euler") -> np.ndarray:
    """Return the rotation matrix of ZXZ Euler angles (rad), refusing a wrong shape by name."""
    e = np.asarray(euler_zxz, dtype=float)
    if e.shape != (3,) or not np.all(np.isfinite(e)):
        raise InputError(f"{name} must be three finite ZXZ angles in rad, got {e.tolist()!r}")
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
        np.asarray(position, dtype=float),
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
    InputError, ParameterError
        A pose that is not three finite numbers each, a duration or step not > 0.
    """
    (p0, e0), (p1, e1) = start, end
    out = _core.validate_move(
        platform,
        np.asarray(p0, dtype=float),
        rotation(e0, "start euler"),
        np.asarray(p1, dtype=float),
        rotation(e1, "end euler"),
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
            np.asarray(position, dtype=float),
            rotation(euler_zxz),
            np.asarray(direction, dtype=float),
            limit,
            limits,
            machine_limits=machine_limits,
            frame=frame,
            tool=tool,
        )
    )
