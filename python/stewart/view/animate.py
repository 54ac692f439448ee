"""An animation of a run or a recording: the platform from a fixed 3D view (GIF, or MP4).

Drawn with matplotlib's Agg canvas (no display needed), frames collected with Pillow (GIF) or
piped to ``ffmpeg`` (MP4, where it is on the PATH). Frames are a subsample of the log: at most
``fps`` per second of the run and ``max_frames`` in all, played back in real time.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import InputError, Platform
from stewart.extras import MissingDependencyError, require
from stewart.outputs import as_path, write_file
from stewart.view.geometry import (
    ARROW_SCALE,
    STATES,
    Motion,
    force_colors,
    frame_indices,
    hexagon_order,
    leg_colors,
    load_motion,
    margin_colors,
)

FORMATS = (".gif", ".mp4")
ARROW_COLORS = {"estimated": "#e67814", "applied": "#28a03c"}


def _closed(points: np.ndarray) -> np.ndarray:
    order = hexagon_order(points)
    return np.asarray(points[np.r_[order, order[0]]])


def _limits(motion: Motion) -> tuple[np.ndarray, float]:
    """Return the centre and half-width of a cube holding the base and every platform joint."""
    pts = np.concatenate([motion.base_joints, motion.platform_joints.reshape(-1, 3)])
    pts = pts[np.isfinite(pts).all(axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return (lo + hi) / 2, float((hi - lo).max()) / 2 * 1.05


def frames(
    motion: Motion,
    fps: float = 15.0,
    max_frames: int = 240,
    legs_by: str = "force",
    size: tuple[float, float] = (5.6, 4.8),
    dpi: int = 80,
) -> Iterator[np.ndarray]:
    """Yield the animation's frames as RGB images (height, width, 3) uint8.

    Parameters
    ----------
    motion : Motion
        The motion (:func:`stewart.view.geometry.load_motion`).
    fps : float
        Frames per second of the run, at most (> 0).
    max_frames : int
        Frames in all, at most (>= 2); fewer per second for a longer run.
    legs_by : str
        Leg colours: ``"force"`` (estimated external leg force: red pulling, blue pushing) or
        ``"stroke"`` (green mid-stroke, red at an end).
    size : tuple of float
        Figure size, inches.
    dpi : int
        Pixels per inch.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    colors = leg_colors(motion, legs_by) / 255.0
    fig = Figure(figsize=size, dpi=dpi)
    canvas: Any = FigureCanvasAgg(fig)
    ax: Any = fig.add_subplot(projection="3d")
    centre, half = _limits(motion)
    top = max(2 * half, centre[2] + half)
    ax.set(
        xlim=(centre[0] - half, centre[0] + half),
        ylim=(centre[1] - half, centre[1] + half),
        zlim=(0.0, top),
        xlabel="x [m]",
        ylabel="y [m]",
        zlabel="z [m]",
    )
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.set_box_aspect((1, 1, top / (2 * half)))
    ax.view_init(elev=18, azim=-60)
    base = motion.base_joints
    b = _closed(base)
    ax.plot(b[:, 0], b[:, 1], b[:, 2], color="0.35", lw=1.5)
    order = np.r_[hexagon_order(motion.platform_joints_local), 0]
    order[-1] = order[0]
    (outline,) = ax.plot([], [], [], color="0.1", lw=2.0, animated=True)
    (ghost,) = ax.plot([], [], [], color="0.6", lw=1.0, ls="--", animated=True)
    legs = [ax.plot([], [], [], lw=3.0, animated=True)[0] for _ in range(6)]
    label = fig.text(0.02, 0.97, "", family="monospace", fontsize=9, va="top", animated=True)
    legend = (
        "legs: red pulled, blue pushed by the estimated external force"
        if legs_by == "force"
        else "legs: green mid-stroke, red at an end of the stroke"
    )
    fig.text(
        0.02,
        0.02,
        f"{legend}\narrows: estimated (orange), applied (green) force; dashed: reference",
        fontsize=7,
        color="0.3",
    )
    fig.text(0.98, 0.92, motion.source[-40:], fontsize=7, color="0.4", ha="right", va="top")
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.1, top=0.95)
    # The fixed view drawn once; each frame draws only what moves on a copy of it.
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    wrenches = [  # the applied one wider, under the estimate
        (w, c, lw)
        for w, c, lw in (
            (motion.wrench_applied, ARROW_COLORS["applied"], 4.5),
            (motion.wrench_estimated, ARROW_COLORS["estimated"], 2.0),
        )
        if w is not None
    ]
    for k in frame_indices(motion.time, fps, max_frames):
        canvas.restore_region(background)
        joints = motion.platform_joints[k]
        p = joints[order]
        outline.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        moving: list[Any] = [outline, *legs]
        if motion.reference_joints is not None:
            g = motion.reference_joints[k][order]
            ghost.set_data_3d(g[:, 0], g[:, 1], g[:, 2])
            moving.append(ghost)
        for i, leg in enumerate(legs):
            leg.set_data_3d(
                [base[i, 0], joints[i, 0]], [base[i, 1], joints[i, 1]], [base[i, 2], joints[i, 2]]
            )
            leg.set_color(colors[k, i])
        origin = motion.arrows_from[k]
        arrows = []
        for wrench, color, width in wrenches:
            v = np.nan_to_num(wrench[k, :3]) * ARROW_SCALE
            if np.linalg.norm(v) > 1e-3:
                arrow = ax.quiver(*origin, *v, color=color, lw=width, arrow_length_ratio=0.25)
                arrow.set_animated(True)
                arrows.append(arrow)
        for artist in [*moving, *arrows]:
            if hasattr(artist, "do_3d_projection"):
                artist.do_3d_projection()
            ax.draw_artist(artist)
        for arrow in arrows:
            arrow.remove()
        text = f"t = {motion.time[k]:7.3f} s"
        if motion.wrench_estimated is not None:
            f = np.nan_to_num(motion.wrench_estimated[k, :3])
            text += f"   |F_est| = {np.linalg.norm(f):6.1f} N"
        if motion.supervisor_state is not None:
            code = int(motion.supervisor_state[k])
            text += f"   {STATES[code] if 0 <= code < len(STATES) else code}"
        label.set_text(text)
        fig.draw_artist(label)
        yield np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


def _write_gif(path: Path, images: list[np.ndarray], duration_ms: float) -> None:
    from PIL import Image

    # One palette for all frames: from a few spread over the run and swatches of the colours
    # drawn (leg colour ramps, arrows), which cover few pixels but must stay exact.
    sample = np.concatenate([images[k] for k in np.linspace(0, len(images) - 1, 6).astype(int)])
    ramp = np.linspace(-1.0, 1.0, 33)
    swatch = np.concatenate(
        [
            force_colors(ramp, 1.0),
            margin_colors(np.linspace(0.0, 0.5, 33), 1.0),
            np.array([[230, 120, 20], [40, 160, 60]] * 16 + [[230, 120, 20]], dtype=np.uint8),
        ]
    )
    swatch = np.repeat(np.repeat(swatch[None], 40, axis=0), 8, axis=1)[:, : sample.shape[1]]
    mosaic = np.concatenate([sample, swatch])
    palette = Image.fromarray(mosaic).quantize(colors=255, method=Image.Quantize.FASTOCTREE)
    quantized = [
        Image.fromarray(im).quantize(palette=palette, dither=Image.Dither.NONE) for im in images
    ]
    first, rest = quantized[0], quantized[1:]
    first.save(
        path,
        format="GIF",
        save_all=True,
        append_images=rest,
        duration=max(int(round(duration_ms)), 20),
        loop=0,
        optimize=False,
    )


def _write_mp4(path: Path, images: list[np.ndarray], fps: float) -> None:
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise MissingDependencyError("ffmpeg is not on the PATH (needed for .mp4); write a .gif")
    h, w = (images[0].shape[0] // 2) * 2, (images[0].shape[1] // 2) * 2
    cmd = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24"]
    cmd += ["-s", f"{w}x{h}", "-r", f"{fps:.6g}", "-i", "-", "-an", "-pix_fmt", "yuv420p"]
    cmd += ["-vcodec", "libx264", "-f", "mp4", str(path)]
    data = b"".join(np.ascontiguousarray(im[:h, :w]).tobytes() for im in images)
    done = subprocess.run(cmd, input=data, capture_output=True, check=False)
    if done.returncode != 0:
        raise OSError(f"ffmpeg failed: {done.stderr.decode(errors='replace').strip()}")


def write_animation(
    source: Any,
    path: str | os.PathLike[str],
    platform: Platform | str | os.PathLike[str] | None = None,
    fps: float = 15.0,
    max_frames: int = 240,
    legs_by: str = "force",
    what: str = "--out",
) -> Path:
    """Write an animation of a run or a recording, whole or not at all.

    Parameters
    ----------
    source : str, os.PathLike, Motion, SimulationResult or Log
        A run's folder, its ``log.csv``, a ``recording.csv``, or one in memory.
    path : str or os.PathLike
        ``.gif`` (Pillow) or ``.mp4`` (needs ``ffmpeg`` on the PATH); never an input.
    platform : Platform, str or os.PathLike, optional
        The platform (default: the run's; the ``reference`` preset for a recording).
    fps : float
        Frames per second of the run, at most (> 0, <= 50).
    max_frames : int
        Frames in all, at most (2 .. 5000).
    legs_by : str
        ``"force"`` or ``"stroke"`` (see :func:`frames`).
    what : str
        The option that named ``path``, for messages.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        For another suffix, or ``fps`` or ``max_frames`` out of range.
    MissingDependencyError
        For ``.mp4`` without ``ffmpeg``.
    LogError, RecordingError, OutputError
        For a missing or malformed input, or a path that cannot be written.
    """
    suffix = as_path(path, "path").suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"{what} {path}: an animation is {' or '.join(FORMATS)}, not {suffix!r}")
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not 0 < fps <= 50:
        raise InputError(f"fps must be a number in (0, 50], got {fps!r}")
    if (
        isinstance(max_frames, bool)
        or not isinstance(max_frames, int)
        or not 2 <= max_frames <= 5000
    ):
        raise InputError(f"max_frames must be a whole number in [2, 5000], got {max_frames!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise MissingDependencyError("ffmpeg is not on the PATH (needed for .mp4); write a .gif")
    require("matplotlib")
    motion, inputs = load_motion(source, platform)
    images = list(frames(motion, fps, max_frames, legs_by))
    span = float(motion.time[-1] - motion.time[0])
    rate = (len(images) - 1) / span if span > 0 else fps

    def write(tmp: Path) -> None:
        if suffix == ".gif":
            _write_gif(tmp, images, 1000.0 / rate)
        else:
            _write_mp4(tmp, images, rate)

    return write_file(path, write, inputs, what)
