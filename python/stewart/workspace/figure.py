"""The frames figure of docs/frames.md: a platform at home with its frames B, P, T and W.

``python -m stewart.workspace.figure docs/img/frames.png`` draws the reference platform at its
home pose (its joints and legs from the core's inverse kinematics), the base frame B, the
platform frame P, a tool frame T 0.3 m above P (the tool of ``scenarios/tool-push.toml``), a
work frame W on the bench, and the compliance centre C at the tool tip (``impedance.center``:
the point the impedance acts at and rotations turn about). The frames are drawn where the
platform file's ``[frames]`` puts them when it has them, else at the example poses below.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from stewart import _core
from stewart.platform import load_platform, platform_file

#: The example tool (in P) and work (in B) frames: position m, ZXZ angles rad.
EXAMPLE_TOOL = ([0.0, 0.0, 0.3], [0.0, 0.0, 0.0])
EXAMPLE_WORK = ([0.6, -1.1, 0.0], [0.5, 0.0, 0.0])


Pose = tuple[list[float], list[float]]


def _frames(name: str) -> tuple[Pose, Pose]:
    """Return the platform file's ``[frames]`` tool and work, each an example where not given."""
    fields = tomllib.loads(platform_file(name).read_text(encoding="utf-8")).get("frames", {})

    def pose(key: str, default: Pose) -> Pose:
        given = fields.get(key)
        if given is None:
            return default
        return (list(given["position"]), list(given["euler_zxz"]))

    return pose("tool", EXAMPLE_TOOL), pose("work", EXAMPLE_WORK)


def _axes(
    ax: Any,
    origin: np.ndarray,
    rotation: np.ndarray,
    name: str,
    length: float,
    color: str,
    label: tuple[float, float, float] = (-0.15, 0.0, -0.1),
) -> None:
    """Draw a frame's three axes (x, y, z as solid, dashed, dotted) and its name at ``label``."""
    for k, style in enumerate(("-", "--", ":")):
        tip = origin + length * rotation[:, k]
        ax.plot(*np.column_stack([origin, tip]), style, color=color, lw=2.2)
        ax.text(*(origin + 1.1 * length * rotation[:, k]), "xyz"[k], color=color, fontsize=8)
    ax.text(*(origin + np.asarray(label)), name, color=color, fontsize=13, weight="bold")


def draw_frames(out: str | Path, platform: str = "reference") -> Path:
    """Draw the frames figure of ``platform`` (a preset or platform file) to ``out`` (PNG).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = load_platform(platform)
    (t_pos, t_eul), (w_pos, w_eul) = _frames(platform)
    position = np.asarray(p.home_position, dtype=float)
    rotation = np.asarray(p.home_rotation, dtype=float)
    base = np.asarray(p.base_joints, dtype=float)
    top = base + np.asarray(p.inverse_kinematics(position, rotation)["leg_vectors"])
    r_tool = rotation @ np.asarray(_core.euler_zxz_to_rotation(np.asarray(t_eul, dtype=float)))
    tool = position + rotation @ np.asarray(t_pos, dtype=float)
    work = np.asarray(w_pos, dtype=float)
    r_work = np.asarray(_core.euler_zxz_to_rotation(np.asarray(w_eul, dtype=float)))

    fig = plt.figure(figsize=(7.5, 7.0))
    ax = fig.add_subplot(projection="3d")
    for joints, color in ((base, "0.35"), (top, "0.15")):
        order = np.argsort(np.arctan2(*(joints[:, :2] - joints[:, :2].mean(axis=0)).T[::-1]))
        ring = joints[np.r_[order, order[:1]]]
        ax.plot(*ring.T, color=color, lw=1.5)
        ax.scatter(*joints.T, color=color, s=14)
    for b, a in zip(base, top, strict=True):
        ax.plot(*np.column_stack([b, a]), color="tab:gray", lw=3, alpha=0.8)
    ax.plot(*np.column_stack([position, tool]), color="tab:purple", lw=1, alpha=0.6)
    _axes(ax, np.zeros(3), np.eye(3), "B", 0.45, "black")
    _axes(ax, position, rotation, "P", 0.3, "tab:blue", (-0.2, 0.0, -0.12))
    _axes(ax, tool, r_tool, "T", 0.25, "tab:purple", (-0.2, 0.0, 0.05))
    _axes(ax, work, r_work, "W", 0.35, "tab:green")
    ax.scatter(*tool, color="tab:red", s=70, depthshade=False, zorder=5)
    ax.text(*(tool + np.array([0.3, 0.0, 0.12])), "C: compliance centre, pivot", color="tab:red")
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_zlabel("z, m")
    span = 1.1 * max(np.abs(base[:, :2]).max(), np.abs(work[:2]).max() + 0.4)
    ax.set_xlim(-span, span)
    ax.set_ylim(-span, span)
    ax.set_zlim(0.0, max(2.0, float(tool[2]) + 0.2))
    ax.set_box_aspect((1.0, 1.0, max(2.0, float(tool[2]) + 0.2) / (2 * span)))
    ax.view_init(elev=14, azim=-70)
    ax.set_title(
        f"Frames of the {platform} platform at home: base B, platform P, tool T in P,\n"
        "work W in B (x solid, y dashed, z dotted); the impedance acts at C",
        fontsize=10,
    )
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Write the figure: ``python -m stewart.workspace.figure OUT.png [--platform NAME]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", help="the PNG to write (docs/img/frames.png)")
    parser.add_argument("--platform", default="reference", help="preset or platform file")
    args = parser.parse_args(argv)
    print(f"wrote {draw_frames(args.out, args.platform)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
