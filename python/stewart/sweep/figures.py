"""A sweep's figures: heat maps over two parameters, and the figures' distributions (PNG)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from stewart.extras import require
from stewart.plots import save_figure

#: What the figures show: a row's column, its title, and the scale to the unit shown.
SHOWN = (
    ("x_deviation_error_m", "x deviation - expected at push end [mm]", 1e3),
    ("x_settling_s", "x settling after release [s]", 1.0),
    ("fx_rms_error_n", "fx estimate rms error in contact [N]", 1.0),
)


def _pyplot() -> Any:
    require("matplotlib").use("Agg")
    return require("matplotlib.pyplot")


def _value(row: dict[str, Any], key: str, scale: float) -> float:
    v = row.get(key)
    return float(v) * scale if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def plot_grid(rows: list[dict[str, Any]], x: str, y: str, path: Path) -> Path:
    """Heat maps over a two-axis grid: deviation error, settling time, estimate error.

    Each cell is one grid point; a point run more than once (other axes) shows the last.
    """
    plt = _pyplot()
    xs = sorted({r[x] for r in rows})
    ys = sorted({r[y] for r in rows})
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for ax, (key, title, scale) in zip(axes, SHOWN, strict=True):
        z = np.full((len(ys), len(xs)), np.nan)
        for r in rows:
            z[ys.index(r[y]), xs.index(r[x])] = _value(r, key, scale)
        im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(title)
        for (i, j), v in np.ndenumerate(z):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.3g}", ha="center", va="center", color="w", fontsize=8)
        fig.colorbar(im, ax=ax)
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)


def plot_scatter(rows: list[dict[str, Any]], x: str, y: str, path: Path) -> Path:
    """Plot the same three figures over two sampled parameters: one dot per run, coloured."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    xv = np.array([_value(r, x, 1.0) for r in rows])
    yv = np.array([_value(r, y, 1.0) for r in rows])
    for ax, (key, title, scale) in zip(axes, SHOWN, strict=True):
        c = np.array([_value(r, key, scale) for r in rows])
        sc = ax.scatter(xv, yv, c=c, cmap="viridis", s=28, plotnonfinite=True)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(title)
        fig.colorbar(sc, ax=ax)
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)


def plot_distributions(rows: list[dict[str, Any]], path: Path) -> Path:
    """Histograms of the three figures over the completed runs (failed runs left out)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8), constrained_layout=True)
    done = [r for r in rows if r.get("ok")]
    for ax, (key, title, scale) in zip(axes, SHOWN, strict=True):
        v = np.array([_value(r, key, scale) for r in done])
        finite = v[np.isfinite(v)]
        if finite.size:
            ax.hist(finite, bins=min(40, max(5, int(np.sqrt(finite.size)))), color="tab:blue")
        ax.set_title(title)
        ax.set_ylabel(f"runs (of {finite.size} with the figure, {len(rows)} in all)")
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)
