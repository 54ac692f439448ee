"""``stewart check-move`` and ``stewart workspace``."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from stewart._core import InputError
from stewart.outputs import replace_folder
from stewart.platform import load_platform
from stewart.workspace import validate_move


def _pose(values: list[float]) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(values, dtype=float)
    return a[:3], a[3:]


def _limits(items: list[str]) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq:
            raise InputError(f"--limit {item!r}: give NAME=VALUE (e.g. max_leg_speed=0.2)")
        try:
            out[name] = float(value)
        except ValueError:
            raise InputError(f"--limit {item!r}: {value!r} is not a number") from None
    return out


def _check_move(args: argparse.Namespace) -> int:
    machine_limits: dict[str, float | None] | None = None
    if args.machine is not None:
        from stewart.machine.file import load_machine

        machine = load_machine(args.machine)
        if args.platform is not None:
            raise InputError(
                f"give a platform or --machine, not both (the machine file {args.machine} "
                f"names its platform, {machine.platform_path})"
            )
        platform = machine.platform()
        machine_limits = dict(machine.limits)
    elif args.platform is None:
        raise InputError("check-move: give a platform file (or preset) or --machine FILE")
    else:
        platform = load_platform(args.platform)
    limits = _limits(args.limit)
    start = _pose(args.start)
    end = _pose(args.end)
    result = validate_move(
        platform,
        start,
        end,
        args.duration,
        args.step,
        limits,
        machine_limits=machine_limits,
        frame=args.frame,
        tool=args.tool,
    )
    of = ("the tool" if args.tool else "the platform origin") + f" in the {args.frame} frame"
    print(
        f"move of {of}, {args.duration:g} s, {result.samples} poses checked every {args.step:g} s"
    )
    print("  check                 first failure   worst          legs  limit from")
    for c in result.checks:
        when = "-" if c.first_failure_s is None else f"{c.first_failure_s:.3f} s"
        legs = "-".join(str(i) for i in c.legs if i) or "-"
        print(f"  {c.name:<21} {when:>13}   {c.worst:>10.4g} {c.unit:<4} {legs:<5} {c.layer}")
    if result.ok:
        print("ok: every check passes")
        return 0
    print(
        "refused: "
        + ", ".join(f"{c.name} at {c.first_failure_s:.3f} s ({c.layer})" for c in result.reasons())
    )
    return 1


def _workspace(args: argparse.Namespace) -> int:
    from stewart.workspace.maps import write_maps

    platform = load_platform(args.platform)
    zs = args.z if args.z else [float(platform.home_position[2])]

    def write(tmp: Path) -> list[Path]:
        paths = write_maps(platform, tmp, zs, args.euler, args.resolution, args.volume_resolution)
        return paths

    paths = replace_folder(args.out, write, "workspace.json", force=args.force)
    for p in paths:
        print(f"wrote     {p}")
    summary = json.loads(next(p for p in paths if p.name == "workspace.json").read_text())
    if summary["volume_m3"] == 0.0 and not any(s["area_m2"] for s in summary["sections"]):
        angles = " ".join(f"{v:g}" for v in args.euler)
        print(
            f"nothing is reachable at the orientation {angles} (ZXZ, rad): volume 0 m^3, "
            "every section empty"
        )
    return 0


def add_commands(
    sub: argparse._SubParsersAction[argparse.ArgumentParser],
    folder_output: Callable[[argparse.ArgumentParser, str], None],
) -> None:
    """Add ``check-move`` and ``workspace`` to the ``stewart`` command's sub-commands."""
    pose_help = (
        "X Y Z PHI THETA PSI: position (m) and ZXZ Euler angles (rad), of the platform origin "
        "(or with --tool the tool frame) in the base frame (or with --frame work the work frame)"
    )
    chk = sub.add_parser(
        "check-move", help="check a move between two poses against the platform's limits"
    )
    chk.add_argument("platform", nargs="?", help="platform TOML or preset name (or give --machine)")
    chk.add_argument(
        "--machine",
        metavar="FILE",
        help="a machine file: its platform, and its [limits] as the machine's layer",
    )
    chk.add_argument(
        "--frame",
        choices=("base", "work"),
        default="base",
        help="the frame the poses are in: base B (default) or the platform file's work frame W",
    )
    chk.add_argument(
        "--tool",
        action="store_true",
        help="the poses are of the tool frame T (the platform file's [frames] tool), not P",
    )
    chk.add_argument("--from", dest="start", type=float, nargs=6, required=True, help=pose_help)
    chk.add_argument("--to", dest="end", type=float, nargs=6, required=True, help=pose_help)
    chk.add_argument("--duration", type=float, required=True, help="s, minimum-jerk timing")
    chk.add_argument("--step", type=float, default=1e-3, help="s between checked poses")
    chk.add_argument(
        "--limit",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a session limit on top of the platform file's (e.g. max_leg_speed=0.2)",
    )
    chk.set_defaults(func=_check_move)
    ws = sub.add_parser("workspace", help="workspace sections, volume and orientation range")
    ws.add_argument("platform", help="platform TOML or preset name")
    ws.add_argument("--z", type=float, nargs="+", help="heights of the sections, m (default home)")
    ws.add_argument(
        "--euler", type=float, nargs=3, default=[0.0, 0.0, 0.0], help="orientation, ZXZ rad"
    )
    ws.add_argument(
        "--resolution", type=float, help="section grid, m (default: the legs' stroke / 50)"
    )
    ws.add_argument(
        "--volume-resolution", type=float, help="volume grid, m (default: the legs' stroke / 25)"
    )
    folder_output(ws, "workspace")
    ws.set_defaults(func=_workspace)
