"""Plots of a run after the paper's figures 5, 7 and 8, and the estimated wrench (PNG).

With a compliance centre away from the platform origin (``impedance.center``), a fifth figure,
``compliance_center.png``: the centre's and the origin's displacement from the reference, and
the platform's rotation, so a rotation about the centre shows as the centre standing still.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from stewart.outputs import check_image, write_file

if TYPE_CHECKING:
    from stewart.simulate import SimulationResult


def save_figure(fig: Any, path: str | os.PathLike[str], what: str = "--plot") -> Path:
    """Save a matplotlib figure whole or not at all, in the format its suffix names.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or os.PathLike
        Where: ``.png``, ``.pdf`` or ``.svg``.
    what : str
        The option that named the path, for messages.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputError
        For another suffix, or a path that cannot be written.
    """
    p = check_image(path, what=what)
    fmt = p.suffix.lower().lstrip(".")
    return write_file(
        p, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight", format=fmt), what=what
    )


def plot_all(result: SimulationResult, out_dir: Path) -> list[Path]:
    """Write the four figures into ``out_dir``; returns their paths."""
    from stewart.extras import require

    require("matplotlib").use("Agg")
    plt = require("matplotlib.pyplot")

    t = result.column("time_s")
    paths = []

    def save(fig: Any, path: Path) -> Path:
        try:
            return save_figure(fig, path, what="--out")
        finally:
            plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, result.column("current_raw_1_a"), lw=0.5, color="0.6", label="measured (raw)")
    ax.plot(t, result.column("current_filtered_1_a"), lw=1.2, label="Kalman-filtered")
    ax.plot(t, result.column("current_model_1_a"), lw=0.8, ls="--", label="model")
    ax.set(xlabel="time [s]", ylabel="motor current, leg 1 [A]", title="Motor current (cf. fig. 5)")
    ax.legend()
    paths.append(save(fig, out_dir / "fig5_current.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, result.column("ref_z_m"), label="desired z_d")
    ax.plot(t, result.column("true_z_m"), label="actual z")
    ax.set(xlabel="time [s]", ylabel="z [m]", title="Z: desired and actual (cf. fig. 7)")
    ax.legend()
    paths.append(save(fig, out_dir / "fig7_z.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    for a in ("x", "z"):
        ax.plot(t, result.column(f"true_{a}_m") - result.column(f"ref_{a}_m"), label=f"{a} - {a}_d")
    ax.set(
        xlabel="time [s]", ylabel="displacement [m]", title="Compliant displacement (cf. fig. 8)"
    )
    ax.axhline(0.0, color="0.7", lw=0.5)
    ax.legend()
    paths.append(save(fig, out_dir / "fig8_displacement.png"))

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, c in zip(axes, ("fx", "fy", "fz"), strict=True):
        ax.plot(t, result.column(f"est_{c}_n"), lw=0.6, label="estimated")
        ax.plot(t, result.column(f"applied_{c}_n"), lw=1.2, label="applied")
        ax.set_ylabel(f"{c} [N]")
    axes[0].set_title("External force: estimated from currents vs applied")
    axes[0].legend()
    axes[-1].set_xlabel("time [s]")
    paths.append(save(fig, out_dir / "wrench.png"))

    if any(float(v) != 0.0 for v in result.scenario.get("impedance.center", [0.0] * 3)):
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for a in ("x", "y", "z"):
            dc = result.column(f"true_center_{a}_m") - result.column(f"ref_center_{a}_m")
            do = result.column(f"true_{a}_m") - result.column(f"ref_{a}_m")
            axes[0].plot(t, dc * 1e3, label=f"centre {a}")
            axes[0].plot(t, do * 1e3, lw=0.8, ls="--", label=f"origin {a}")
        axes[0].set(ylabel="displacement [mm]", title="Compliance centre and platform origin")
        axes[0].legend(ncol=2, fontsize="small")
        for a in ("rx", "ry", "rz"):
            rot = result.column(f"true_{a}_rad") - result.column(f"ref_{a}_rad")
            axes[1].plot(t, rot * 1e3, label=a)
        axes[1].set(xlabel="time [s]", ylabel="rotation [mrad]")
        axes[1].legend()
        paths.append(save(fig, out_dir / "compliance_center.png"))
    return paths
