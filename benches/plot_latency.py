"""Plot the latency histograms written by the latency benchmark.

Run: cargo bench -p stewart-core --bench latency -- --json latency.json
     python benches/plot_latency.py latency.json docs/img/latency.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main() -> None:
    """Read the JSON series and draw one step histogram per series of interest."""
    parser = argparse.ArgumentParser()
    parser.add_argument("json", type=Path)
    parser.add_argument("png", type=Path)
    args = parser.parse_args()
    series = json.loads(args.json.read_text())
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    for s in series:
        if not (s["name"].startswith("full update") or s["name"].startswith("control")):
            continue
        edges = np.asarray(s["bin_edges_ns"]) / 1e3
        counts = np.asarray(s["counts"], dtype=float)
        # Bin k holds samples below edge k; the first bin starts at 0, the last is overflow.
        lower = np.concatenate([[edges[0] / np.sqrt(2)], edges])
        upper = np.concatenate([edges, [edges[-1] * np.sqrt(2)]])
        centres = np.sqrt(lower * upper)
        label = f"{s['name']} (median {s['median_us']:.2f}, p99.9 {s['p999_us']:.1f} us)"
        ax.step(centres, np.maximum(counts, 0.5), where="mid", label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("latency per update [us]")
    ax.set_ylabel("samples per bin (of 1,000,000)")
    ax.set_title("Control tick latency, one thread, 2-core VM")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    args.png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.png, dpi=110)


if __name__ == "__main__":
    main()
