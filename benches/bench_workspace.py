"""Cost of the workspace checks (issue 13), through the bindings (their overhead included).

Run: python benches/bench_workspace.py   (a few seconds)

- ``validate_move`` of a 2 s move sampled at 1 kHz (2001 poses: stroke, joint angles, leg-leg
  distance, condition number, leg speed, inverse dynamics for the force);
- one ``max_travel`` query (256-step scan and 50 halvings: about 300 pose checks);
- one pose check (``check_poses`` on a batch of 10 000 poses, per pose);
- the same move and query of the tool in the work frame (``frame="work", tool=True``, a
  platform file with ``[frames]``: W 0.1 m along x, the tool 0.3 m above P, starting where the
  platform's home puts it): the frames' maps at each sample on top.
Median of repeated runs.
"""

from __future__ import annotations

import time

import numpy as np

from stewart import _core
from stewart.platform import load_platform, platform_file

FRAMES = (
    "\n[frames]\n"
    "work = { position = [0.1, 0.0, 0.0], euler_zxz = [0.0, 0.0, 0.0] }\n"
    "tool = { position = [0.0, 0.0, 0.3], euler_zxz = [0.0, 0.0, 0.0] }\n"
)


def median_s(f, repeat: int = 15) -> float:
    """Median wall time of ``f()``, s."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    """Print the figures."""
    p = load_platform("reference")
    home, rot = np.asarray(p.home_position), np.asarray(p.home_rotation)
    to = home + np.array([0.2, -0.1, 0.15])
    move = median_s(lambda: _core.validate_move(p, home, rot, to, rot, 2.0, 1e-3))
    travel = median_s(lambda: _core.max_travel(p, home, rot, [1.0, 0, 0, 0, 0, 0]))
    pts = home + np.random.default_rng(1).uniform(-0.3, 0.3, (10_000, 3))
    poses = median_s(lambda: _core.check_poses(p, pts, rot), repeat=5) / len(pts)
    framed = _core.Platform.from_toml(platform_file("reference").read_text() + FRAMES)
    tool = {"frame": "work", "tool": True}
    # The tool at the platform's home, in W: the same move and query as above.
    tool_from, tool_rot = home + np.array([-0.1, 0.0, 0.3]), rot
    tool_to = tool_from + np.array([0.2, -0.1, 0.15])
    move_tool = median_s(
        lambda: _core.validate_move(
            framed, tool_from, tool_rot, tool_to, tool_rot, 2.0, 1e-3, **tool
        )
    )
    travel_tool = median_s(
        lambda: _core.max_travel(framed, tool_from, tool_rot, [1.0, 0, 0, 0, 0, 0], **tool)
    )
    print(f"validate_move, 2 s at 1 kHz (2001 poses): {move * 1e3:.2f} ms")
    print(f"  of the tool in the work frame:          {move_tool * 1e3:.2f} ms")
    print(f"max_travel, one query:                    {travel * 1e6:.0f} us")
    print(f"  of the tool in the work frame:          {travel_tool * 1e6:.0f} us")
    print(f"check_poses, per pose:                    {poses * 1e6:.2f} us")


if __name__ == "__main__":
    main()
