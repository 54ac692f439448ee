"""The ``stewart view``, ``animate`` and ``export`` commands and ``simulate --animate``."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from stewart.extras import MissingDependencyError, require

SOURCE_HELP = (
    "a run's folder (stewart simulate --out DIR), its log.csv, or a recording CSV (docs/formats.md)"
)


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", help=SOURCE_HELP)
    parser.add_argument(
        "--platform",
        default=None,
        help="platform TOML or preset name (default: the run's; 'reference' for a recording)",
    )
    parser.add_argument(
        "--legs",
        choices=["force", "stroke"],
        default="force",
        help="leg colours: estimated external leg force (N) or distance to the stroke's ends (m)",
    )


def _view(args: argparse.Namespace) -> int:
    from stewart.view.rerun_view import save_rrd, show

    require("rerun", "view")
    if args.save is not None:
        print(f"wrote     {save_rrd(args.source, args.save, args.platform, args.legs)}")
    else:
        show(args.source, args.platform, args.legs)
    return 0


def _animate(args: argparse.Namespace) -> int:
    from stewart.view.animate import write_animation

    out = args.out
    if out is None:
        src = Path(args.source)
        out = src / "animation.gif" if src.is_dir() else src.with_suffix(".gif")
    check_animation(str(out))
    path = write_animation(
        args.source, out, args.platform, args.fps, args.max_frames, args.legs, what="--out"
    )
    print(f"wrote     {path}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from stewart.view.mcap_export import write_mcap

    require("mcap.writer", "mcap")
    print(f"wrote     {write_mcap(args.source, args.mcap, args.platform, args.legs)}")
    return 0


def check_animation(path: str) -> None:
    """Refuse, before any work, an animation that cannot be written: MP4 without ffmpeg.

    Raises
    ------
    MissingDependencyError
        For ``.mp4`` without ``ffmpeg`` on the PATH.
    """
    if path.lower().endswith(".mp4") and shutil.which("ffmpeg") is None:
        raise MissingDependencyError("ffmpeg is not on the PATH (needed for .mp4); write a .gif")


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``view``, ``animate`` and ``export`` to the ``stewart`` command's sub-commands."""
    view = sub.add_parser("view", help="open a run or a recording in Rerun (3D, time series)")
    _common(view)
    view.add_argument(
        "--save",
        default=None,
        metavar="FILE.rrd",
        help="write a Rerun file instead of opening the viewer (no display needed)",
    )
    view.set_defaults(func=_view)
    ani = sub.add_parser("animate", help="an animated GIF (or MP4) of a run or a recording")
    _common(ani)
    ani.add_argument(
        "--out",
        default=None,
        help="FILE.gif or FILE.mp4 (needs ffmpeg); default animation.gif in the run's folder",
    )
    ani.add_argument("--fps", type=float, default=15.0, help="frames per second of the run")
    ani.add_argument("--max-frames", type=int, default=240, help="frames in all, at most")
    ani.set_defaults(func=_animate)
    exp = sub.add_parser("export", help="write a run or a recording as MCAP (Foxglove, ROS 2)")
    _common(exp)
    exp.add_argument("--mcap", required=True, metavar="FILE.mcap", help="the MCAP file to write")
    exp.set_defaults(func=_export)


def add_animate_flag(parser: argparse.ArgumentParser) -> None:
    """Add ``--animate [gif|mp4]`` to ``stewart simulate``."""
    parser.add_argument(
        "--animate",
        nargs="?",
        const="gif",
        default=None,
        choices=["gif", "mp4"],
        help="also write animation.gif (or .mp4, needs ffmpeg) into the run's folder",
    )
