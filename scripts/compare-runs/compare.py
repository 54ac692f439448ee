"""Compare two folders of closed-loop logs written by compare-runs (one .bin per scenario).

Per scenario: whether the logs are equal bit for bit, and the largest difference in the
platform's true pose (m, rad), the leg position commands (m) and the estimated wrench (N, N m),
with the time of the first difference above 1e-9.
"""

import pathlib
import sys

import numpy as np


def main() -> None:
    """Print one line per scenario."""
    a, b = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    cols = (a / "columns.txt").read_text().split("\n")
    assert cols == (b / "columns.txt").read_text().split("\n"), "different log columns"
    pose_names = ("x", "y", "z", "rx", "ry", "rz")
    groups = {
        "true pose": [
            k for k, c in enumerate(cols) if c.startswith("true_") and c.split("_")[1] in pose_names
        ],
        "leg commands": [k for k, c in enumerate(cols) if c.startswith("leg_cmd_")],
        "estimate": [k for k, c in enumerate(cols) if c.startswith("est_")],
    }
    for f in sorted(a.glob("*.bin")):
        if not (b / f.name).exists():
            print(f"{f.stem:24s} not in {b}")
            continue
        x = np.fromfile(f, "<f8").reshape(-1, len(cols))
        y = np.fromfile(b / f.name, "<f8").reshape(-1, len(cols))
        line = f"{f.stem:24s} bits equal: {np.array_equal(x.view('<u8'), y.view('<u8'))!s:5s}"
        for name, ks in groups.items():
            d = np.abs(x[:, ks] - y[:, ks])
            d[(x[:, ks] == y[:, ks]) | (np.isnan(x[:, ks]) & np.isnan(y[:, ks]))] = 0.0
            d[np.isnan(d)] = np.inf
            above = np.nonzero(d.max(axis=1) > 1e-9)[0]
            first = f"{x[above[0], 0]:.3f} s" if len(above) else "-"
            line += f"  {name} {d.max():.3g} (first > 1e-9: {first})"
        print(line)


if __name__ == "__main__":
    main()
