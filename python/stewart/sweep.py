"""Many closed-loop runs in parallel: batches, parameter grids, and tuning studies.

The runs go to :class:`stewart._core.Batch`, which runs them on Rust worker threads (one per
core by default) while Python waits with its lock released. Each finished log is summarized
(:func:`stewart.simulate.summarize`) and dropped unless asked to keep it, so a thousand runs
need the memory of the runs in flight, not of a thousand logs.

>>> from stewart.scenario import load_scenario
>>> from stewart.sweep import grid, run_many
>>> base = load_scenario("paper-1khz").set("duration", 0.5)
>>> axes = {"impedance.natural_frequency": [3.0, 5.0], "impedance.damping_ratio": [0.7]}
>>> points = grid(base, axes)
>>> runs = run_many([sc for _, sc in points], threads=2)
>>> [r.ok for r in runs]
[True, True]
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import (
    Batch,
    InputError,
    Platform,
    impedance_from_second_order,
    simulation_log_columns,
)
from stewart.scenario import Scenario
from stewart.simulate import SimulationResult, progress_bar, summarize

#: Grid keys that set the impedance through its second-order form (equation 41), per axis,
#: keeping each axis's stiffness (its static compliance).
SECOND_ORDER_KEYS = ("impedance.natural_frequency", "impedance.damping_ratio")


@dataclass
class RunSummary:
    """One run of a batch: its scenario, summary and supervisor events, or its error."""

    scenario: Scenario
    summary: dict[str, Any] = field(default_factory=dict)
    events: list[tuple[float, str, str]] = field(default_factory=list)
    error: str | None = None
    result: SimulationResult | None = None
    """The whole log, when ``keep_logs`` was set."""

    @property
    def ok(self) -> bool:
        """Whether the run completed."""
        return self.error is None


def run_many(
    scenarios: list[Scenario],
    threads: int = 0,
    progress: bool = False,
    keep_logs: bool = False,
    poll_s: float = 0.2,
) -> list[RunSummary]:
    """Run scenarios in parallel on Rust threads and summarize each.

    Parameters
    ----------
    scenarios : list of Scenario
        The runs; each may name its own platform.
    threads : int
        Worker threads (0: one per core).
    progress : bool
        Draw a progress bar on standard error.
    keep_logs : bool
        Keep every run's whole log in ``RunSummary.result`` (memory: about 12 MB per 15 s at
        1 kHz).
    poll_s : float
        Seconds between progress updates.

    Returns
    -------
    list of RunSummary
        In the order of ``scenarios``; a failed run has ``error`` set and an empty summary.

    Raises
    ------
    StewartError
        If a scenario is invalid (the message names its index); nothing runs then.
    """
    if threads < 0:
        raise InputError(f"threads must be >= 0, got {threads}")
    platforms: dict[Path, Platform] = {}
    models = []
    for sc in scenarios:
        path = sc.platform_path()
        if path not in platforms:
            platforms[path] = sc.platform()
        models.append(platforms[path])
    batch = Batch(models, [sc.to_json() for sc in scenarios], threads)
    columns = simulation_log_columns()
    out = [RunSummary(sc) for sc in scenarios]
    done = 0
    start = time.perf_counter()
    try:
        while done < len(scenarios):
            taken = batch.take_next(poll_s)
            if taken is not None:
                i, finished, error = taken
                done += 1
                if finished is None:
                    out[i].error = error
                else:
                    log, events = finished
                    result = SimulationResult(scenarios[i], columns, log, events=events)
                    out[i].summary = summarize(result)
                    out[i].events = events
                    out[i].result = result if keep_logs else None
            if progress:
                elapsed = time.perf_counter() - start
                progress_bar(
                    done, len(scenarios), f"{done}/{len(scenarios)} runs, {elapsed:6.1f} s"
                )
    finally:
        batch.close()
    if progress:
        print(file=sys.stderr)
    return out


def grid(base: Scenario, axes: dict[str, list[Any]]) -> list[tuple[dict[str, Any], Scenario]]:
    """Return the Cartesian product of field values, as ``(point, scenario)`` pairs.

    Parameters
    ----------
    base : Scenario
        The scenario every point starts from (not changed).
    axes : dict
        Dotted field name to the list of its values. ``impedance.natural_frequency`` (rad/s)
        and ``impedance.damping_ratio`` set mass and damping of every axis from equation (41),
        keeping that axis's stiffness: ``M = K / w^2``, ``C = 2 xi sqrt(K M)``.

    Returns
    -------
    list of (dict, Scenario)
        Each point's values and its scenario.

    Raises
    ------
    InputError
        If an axis has no values, or a second-order key meets an axis without stiffness.
    """
    for name, values in axes.items():
        if not isinstance(values, (list, tuple)) or not values:
            raise InputError(f"grid axis {name!r} needs a non-empty list of values")
    names = list(axes)
    points = []
    for combo in itertools.product(*(axes[n] for n in names)):
        point = dict(zip(names, combo, strict=True))
        sc = base.copy()
        for name, value in point.items():
            if name not in SECOND_ORDER_KEYS:
                sc.set(name, value)
        if any(k in point for k in SECOND_ORDER_KEYS):
            _set_second_order(sc, point)
        points.append((point, sc))
    return points


def _set_second_order(sc: Scenario, point: dict[str, Any]) -> None:
    stiffness = [float(k) for k in sc.get("impedance.stiffness")]
    mass = [float(m) for m in sc.get("impedance.mass")]
    damping = [float(c) for c in sc.get("impedance.damping")]
    new_mass, new_damping = [], []
    for axis, (k, m, c) in enumerate(zip(stiffness, mass, damping, strict=True)):
        if k <= 0.0:
            raise InputError(
                f"impedance axis {axis}: a natural frequency needs stiffness > 0 (got {k})"
            )
        w = float(point.get("impedance.natural_frequency", math.sqrt(k / m)))
        xi = float(point.get("impedance.damping_ratio", c / (2.0 * math.sqrt(k * m))))
        m_new, c_new, _ = impedance_from_second_order(w, xi, 1.0 / k)
        new_mass.append(m_new)
        new_damping.append(c_new)
    sc.set("impedance.mass", new_mass).set("impedance.damping", new_damping)


def table(points: list[dict[str, Any]], runs: list[RunSummary]) -> list[dict[str, Any]]:
    """One flat row per run: the point's values and the figures a tuning study compares.

    For the first push of each run: the x deviation at its end and the admittance's expected
    value, their difference, the x settling time after release, and the RMS error of the force
    estimate during contact; then the false-contact fraction outside contact and the
    supervisor's final state.
    """
    rows = []
    for point, run in zip(points, runs, strict=True):
        row: dict[str, Any] = dict(point)
        row["ok"] = run.ok
        s = run.summary
        push = (s.get("pushes") or [{}])[0]
        dev, exp = push.get("x_deviation_m", math.nan), push.get("x_expected_m", math.nan)
        row["x_deviation_m"] = dev
        row["x_expected_m"] = exp
        row["x_deviation_error_m"] = dev - exp
        row["x_settling_s"] = push.get("x_settling_s", math.nan)
        est = s.get("estimate_during_contact", {})
        row["fx_rms_error_n"] = est.get("fx_rms_n", math.nan)
        outside = s.get("outside_contact", {})
        row["false_contact_fraction"] = outside.get("false_contact_fraction", math.nan)
        row["final_state"] = run.events[-1][2] if run.events else ("error" if run.error else "")
        row["error"] = run.error or ""
        rows.append({k: (math.nan if v is None else v) for k, v in row.items()})
    return rows


def write_table(rows: list[dict[str, Any]], path: Path) -> None:
    """Write the rows as CSV, units in the column names' suffixes."""
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = list(rows[0]) if rows else []
    lines = [",".join(keys)]
    for r in rows:
        lines.append(",".join(_cell(r[k]) for k in keys))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    text = str(v)
    return f'"{text}"' if "," in text else text


def plot_grid(rows: list[dict[str, Any]], x: str, y: str, path: Path) -> None:
    """Heat maps over a two-axis grid: deviation error, settling time, estimate error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = sorted({r[x] for r in rows})
    ys = sorted({r[y] for r in rows})
    figures = [
        ("x_deviation_error_m", "x deviation - expected at push end [mm]", 1e3),
        ("x_settling_s", "x settling after release [s]", 1.0),
        ("fx_rms_error_n", "fx estimate rms error in contact [N]", 1.0),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for ax, (key, title, scale) in zip(axes, figures, strict=True):
        z = np.full((len(ys), len(xs)), np.nan)
        for r in rows:
            z[ys.index(r[y]), xs.index(r[x])] = float(r[key]) * scale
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
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
