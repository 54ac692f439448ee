"""Workspace maps of a platform (``stewart workspace``).

Constant-orientation sections, the reachable volume and the orientation range at a point, as
arrays, CSV, JSON and PNG.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from stewart import _core
from stewart._core import ArgumentTypeError, InputError, Platform
from stewart.outputs import json_text, write_text
from stewart.workspace import max_travel, rotation

CHECK_NAMES = (
    "stroke",
    "base_joint_angle",
    "platform_joint_angle",
    "leg_distance",
    "condition",
    "leg_speed",
    "leg_force",
)


@dataclass(frozen=True)
class Section:
    """The platform origin's reachable set in one horizontal plane at a fixed orientation.

    Attributes
    ----------
    z : float
        Height of the plane, m (base frame).
    x, y : numpy.ndarray
        Grid coordinates (nx,), (ny,), m.
    ok : numpy.ndarray
        (ny, nx) bool: every pose check passes.
    first_failure : numpy.ndarray
        (ny, nx) int: index into ``CHECK_NAMES`` of the first check that fails, -1 where none.
    """

    z: float
    x: np.ndarray
    y: np.ndarray
    ok: np.ndarray
    first_failure: np.ndarray

    def area(self) -> float:
        """Return the reachable area, m^2 (cells times their area); 0 if nothing is reachable."""
        if not self.ok.any():
            return 0.0
        dx, dy = float(self.x[1] - self.x[0]), float(self.y[1] - self.y[0])
        return float(self.ok.sum()) * dx * dy


def _number(value: object, name: str) -> float:
    """Return ``value`` as a float, ``ArgumentTypeError`` naming ``name`` if it is not a number."""
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise ArgumentTypeError(f"`{name}` must be a number, got {type(value).__name__}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ArgumentTypeError(f"`{name}` must be a number, got {type(value).__name__}") from None


#: The default grids per leg stroke: a 50th for the sections, a 25th for the volume (0.02 and
#: 0.04 m on the reference's 1 m stroke; before, those fixed values gave a hexapod of 10 mm of
#: stroke a volume of 0 and one of 100 m a grid of 10^8 cells).
SECTION_CELLS_PER_STROKE = 50
VOLUME_CELLS_PER_STROKE = 25

#: The most grid cells a section or a volume is evaluated over.
MAX_CELLS = 20_000_000


def _stroke(platform: Platform) -> float:
    return float(platform.max_length - platform.min_length)


def default_resolution(platform: Platform, volume: bool = False) -> float:
    """Return the default grid, m: the stroke over 50 (sections) or 25 (volume), to 2 digits."""
    per = VOLUME_CELLS_PER_STROKE if volume else SECTION_CELLS_PER_STROKE
    return float(f"{_stroke(platform) / per:.2g}")


def _check_resolution(platform: Platform, resolution: float | None, volume: bool = False) -> float:
    """Return the grid, m: the default for ``None``; refused outside [stroke / 1000, stroke]."""
    if resolution is None:
        return default_resolution(platform, volume)
    r = _number(resolution, "resolution")
    stroke = _stroke(platform)
    if not (np.isfinite(r) and stroke / 1000 * (1 - 1e-9) <= r <= stroke * (1 + 1e-9)):
        raise InputError(
            f"resolution must be in [{stroke / 1000:.3g}, {stroke:.3g}] m (a thousandth of the "
            f"legs' stroke to the stroke), got {resolution!r}"
        )
    return r


def _check_cells(cells: float, r: float, what: str) -> None:
    if cells > MAX_CELLS:
        raise InputError(
            f"{what} resolution {r:g} m gives {cells:.3g} cells over the workspace's box, more "
            f"than {MAX_CELLS}: give a coarser one (default: the legs' stroke over "
            f"{VOLUME_CELLS_PER_STROKE if what == 'volume' else SECTION_CELLS_PER_STROKE})"
        )


#: The coarse pass of the bounds search steps a tenth of the legs' stroke.
COARSE_STEPS_PER_STROKE = 10


def _coarse_step(platform: Platform) -> float:
    """Return the bounds search's step, m: a tenth of the stroke, the machine's own scale."""
    return _stroke(platform) / COARSE_STEPS_PER_STROKE


def _leg_centres(platform: Platform, rot: np.ndarray) -> np.ndarray:
    """Return (6, 3) ``b_i - R a_i``: leg i's length is the origin's distance from its centre."""
    base, top = np.asarray(platform.base_joints), np.asarray(platform.platform_joints)
    return np.asarray(base - top @ rot.T)


def _search_box(platform: Platform, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (lo, hi) (3,), m: every origin position with each leg within its stroke is inside.

    Each leg's upper joint lies within ``legs.max_length`` of its base joint, so the origin lies
    in the ball of that radius about each leg's centre ``b_i - R a_i``; the box is the
    intersection of the balls' boxes (both signs of z). Empty (some ``lo > hi``) if the balls
    do not meet.
    """
    centres, reach = _leg_centres(platform, rot), float(platform.max_length)
    return centres.max(axis=0) - reach, centres.min(axis=0) + reach


def _evaluate(platform: Platform, points: np.ndarray, rot: np.ndarray) -> tuple[Any, Any]:
    out = _core.check_poses(platform, points, rot)
    failed = np.asarray(out["failed"]).astype(bool)
    first = np.where(failed.any(axis=-1), failed.argmax(axis=-1), -1)
    return np.asarray(out["ok"]).astype(bool), first


def section(
    platform: Platform,
    z: float,
    euler_zxz: ArrayLike = (0.0, 0.0, 0.0),
    resolution: float | None = None,
) -> Section:
    """Return the constant-orientation section at height ``z`` (m) on a grid of ``resolution`` m.

    Default grid: the legs' stroke over 50 (0.02 m on the reference).
    """
    r = _check_resolution(platform, resolution)
    z = _number(z, "z")
    if not np.isfinite(z):
        raise InputError(f"z must be finite, got {z!r}")
    rot = rotation(euler_zxz)
    wx, wy, _, _ = _bounds(platform, rot)
    # Nothing reachable at this orientation: a grid of a few empty cells, area 0.
    wx, wy = max(wx, r), max(wy, r)
    _check_cells((2 * wx / r + 1) * (2 * wy / r + 1), r, "section")
    x = np.arange(-wx, wx + r / 2, r)
    y = np.arange(-wy, wy + r / 2, r)
    gx, gy = np.meshgrid(x, y)
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, float(z))])
    ok, first = _evaluate(platform, pts, rot)
    return Section(float(z), x, y, ok.reshape(gx.shape), first.reshape(gx.shape))


def _stroke_ok(
    centres: np.ndarray, pts: np.ndarray, lo: float, hi: float, reach: float = 0.0
) -> np.ndarray:
    """Return (n,) bool: every leg can be within [lo, hi] (a slack of 1e-9 m) at ``pts``.

    With ``reach`` > 0, at some point within ``reach`` of each of ``pts``: a leg's length moves
    no more than the origin does.
    """
    lengths = np.linalg.norm(pts[:, None, :] - centres[None, :, :], axis=-1)
    slack = 1e-9 * (1.0 + hi) + reach
    return np.asarray(np.all((lengths >= lo - slack) & (lengths <= hi + slack), axis=1))


def _stroke_lattice(platform: Platform, rot: np.ndarray, c: float) -> np.ndarray:
    """Return (n, 3) the points of the coarse lattice whose legs are all within their stroke.

    The lattice (x, y at multiples of ``c``, z at odd multiples of ``c / 2``) over the search
    box, found by halving blocks of it: a block is kept while a point within its half-diagonal
    of its centre could be within the stroke, so a point dropped is never within it.
    """
    lo, hi = _search_box(platform, rot)
    if np.any(lo > hi):
        return np.zeros((0, 3))
    centres = _leg_centres(platform, rot)
    lmin, lmax = float(platform.min_length), float(platform.max_length)
    shift = np.array([0.0, 0.0, 0.5])
    first = np.floor(lo / c - shift).astype(np.int64)
    count = np.ceil(hi / c - shift).astype(np.int64) - first + 1
    size = 1 << max(0, int(np.ceil(np.log2(max(float(count.max()) / 16.0, 1.0)))))
    axes = [first[k] + size * np.arange(-(-int(count[k]) // size)) for k in range(3)]
    blocks = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    corners = np.stack(np.meshgrid(*[[0, 1]] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    while True:
        middle = (blocks + (size - 1) / 2 + shift) * c
        reach = (size - 1) / 2 * c * np.sqrt(3.0)
        blocks = blocks[_stroke_ok(centres, middle, lmin, lmax, reach)]
        if size == 1:
            return np.asarray((blocks + shift) * c, dtype=float)
        size //= 2
        blocks = (blocks[:, None, :] + size * corners[None, :, :]).reshape(-1, 3)


def _bounds(platform: Platform, rot: np.ndarray) -> tuple[float, float, float, float]:
    """Return a box (x, y half-widths and z range, m) holding every reachable origin position.

    A coarse pass over the search box of :func:`_search_box` (both signs of z), on a lattice of
    a tenth of the stroke (:func:`_coarse_step`: x and y at multiples of it, z at odd multiples
    of half of it), plus the home position; the points whose legs are all within their stroke
    (:func:`_stroke_lattice`) go to the core's checks, and the box of those that pass is
    widened by two steps. All zeros if none passes: a reachable island narrower than a coarse
    step could be missed.
    """
    c = _coarse_step(platform)
    home = np.asarray(platform.home_position, dtype=float)[None, :]
    pts = np.concatenate([home, _stroke_lattice(platform, rot, c)])
    ok, _ = _evaluate(platform, pts, rot)
    if not ok.any():
        return 0.0, 0.0, 0.0, 0.0
    inside = pts[ok]
    wx = float(np.abs(inside[:, 0]).max()) + 2 * c
    wy = float(np.abs(inside[:, 1]).max()) + 2 * c
    return wx, wy, float(inside[:, 2].min()) - 2 * c, float(inside[:, 2].max()) + 2 * c


def volume(
    platform: Platform, euler_zxz: ArrayLike = (0.0, 0.0, 0.0), resolution: float | None = None
) -> float:
    """Return the constant-orientation workspace volume, m^3.

    The cells of a 3-D grid of ``resolution`` m whose centre passes every pose check, times
    their volume (over the box of a coarse first pass on a lattice of a tenth of the legs'
    stroke, both signs of z: a reachable island narrower than that could be missed). Default
    grid: the legs' stroke over 25 (0.04 m on the reference).
    """
    r = _check_resolution(platform, resolution, volume=True)
    rot = rotation(euler_zxz)
    wx, wy, z_lo, z_hi = _bounds(platform, rot)
    if z_hi <= z_lo:
        return 0.0
    _check_cells((2 * wx / r) * (2 * wy / r) * ((z_hi - z_lo) / r), r, "volume")
    gx, gy = np.meshgrid(np.arange(-wx + r / 2, wx, r), np.arange(-wy + r / 2, wy, r))
    count = 0
    for z in np.arange(z_lo + r / 2, z_hi, r):
        pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
        ok, _ = _evaluate(platform, pts, rot)
        count += int(ok.sum())
    return count * r**3


def orientation_range(
    platform: Platform, position: ArrayLike, euler_zxz: ArrayLike = (0.0, 0.0, 0.0)
) -> dict[str, float]:
    """Return the largest rotation (rad) about each base axis, both ways, from a pose.

    Every pose check passes all the way: ``{"rx+": ..., "rx-": ..., ...}``.
    """
    out = {}
    for k, a in enumerate(("rx", "ry", "rz")):
        for sign, tag in ((1.0, "+"), (-1.0, "-")):
            d = np.zeros(6)
            d[3 + k] = sign
            out[a + tag] = max_travel(platform, position, euler_zxz, d, limit=np.pi)
    return out


def write_maps(
    platform: Platform,
    out_dir: Path,
    zs: list[float],
    euler_zxz: ArrayLike = (0.0, 0.0, 0.0),
    resolution: float | None = None,
    volume_resolution: float | None = None,
) -> list[Path]:
    """Write ``sections.csv``, ``sections.png`` and ``workspace.json`` into ``out_dir``.

    The JSON holds the volume (m^3), the sections' areas (m^2), the grids used (m; default
    the legs' stroke over 50 and 25) and the orientation range at the home position (rad).
    """
    resolution = _check_resolution(platform, resolution)
    volume_resolution = _check_resolution(platform, volume_resolution, volume=True)
    from stewart.extras import require

    require("matplotlib").use("Agg")
    plt = require("matplotlib.pyplot")
    from stewart.plots import save_figure

    sections = [section(platform, z, euler_zxz, resolution) for z in zs]
    rows = ["x_m,y_m,z_m,ok,first_failure"]
    for s in sections:
        gx, gy = np.meshgrid(s.x, s.y)
        for xv, yv, okv, ff in zip(
            gx.ravel(), gy.ravel(), s.ok.ravel(), s.first_failure.ravel(), strict=True
        ):
            name = CHECK_NAMES[ff] if ff >= 0 else ""
            rows.append(f"{xv:.6g},{yv:.6g},{s.z:.6g},{int(okv)},{name}")
    paths = [write_text(out_dir / "sections.csv", "\n".join(rows) + "\n")]
    fig, axes = plt.subplots(1, len(sections), figsize=(4 * len(sections), 4), squeeze=False)
    for ax, s in zip(axes[0], sections, strict=True):
        ax.imshow(
            np.where(s.ok, 1.0, np.nan),
            origin="lower",
            extent=(s.x[0], s.x[-1], s.y[0], s.y[-1]),
            cmap="Greens",
            vmin=0,
            vmax=1.5,
        )
        what = f"{s.area():.3f} m^2" if s.ok.any() else "nothing reachable"
        ax.set(title=f"z = {s.z:.3f} m: {what}", xlabel="x [m]", ylabel="y [m]")
        ax.set_aspect("equal")
    fig.suptitle("Reachable positions of the platform origin (constant orientation)")
    try:
        paths.append(save_figure(fig, out_dir / "sections.png", what="--out"))
    finally:
        plt.close(fig)
    home = np.asarray(platform.home_position)
    summary = {
        "euler_zxz_rad": [float(v) for v in np.asarray(euler_zxz, dtype=float)],
        "resolution_m": resolution,
        "volume_m3": volume(platform, euler_zxz, volume_resolution),
        "volume_resolution_m": volume_resolution,
        "sections": [{"z_m": s.z, "area_m2": s.area()} for s in sections],
        "orientation_range_at_home_rad": orientation_range(platform, home, euler_zxz),
    }
    paths.append(write_text(out_dir / "workspace.json", json_text(summary)))
    return paths
