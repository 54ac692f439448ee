"""Run a scenario in closed loop, summarize it, and write its log, summary and plots.

The simulation itself runs in the core (``stewart._core.Simulation``); this module drives it in
chunks (progress, Ctrl-C between chunks), turns the log into arrays and files, and computes the
summary the paper's figures are read against.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import (
    ArgumentTypeError,
    InputError,
    Simulation,
    StewartError,
    admittance_step_response,
    admittance_time_constant,
    quaternion_to_rotation,
    rotation_to_euler_zxz,
    simulation_log_columns,
)
from stewart.outputs import as_paths, json_text, replace_folder, write_csv, write_file
from stewart.progress import Progress
from stewart.recording import Recording, write_recording
from stewart.scenario import Scenario, describe_error

_UNITS = {
    "s": "s",
    "m": "m",
    "rad": "rad",
    "n": "N",
    "nm": "N m",
    "a": "A",
    "m_s": "m/s",
    "m_s2": "m/s^2",
    "n_s_m": "N s/m",
    "kg": "kg",
}
_AXES = ["x", "y", "z", "rx", "ry", "rz"]


def _max_or_none(values: np.ndarray) -> float | None:
    return float(values.max()) if values.size else None


def column_unit(name: str) -> str:
    """Return the unit of a log column from its suffix (``"1"`` for flags)."""
    for suffix in ("_n_s_m", "_m_s2", "_m_s", "_nm", "_rad", "_kg", "_s", "_m", "_n", "_a"):
        if name.endswith(suffix):
            return _UNITS[suffix[1:]]
    return "1"


class ColumnError(InputError, KeyError):
    """No log column of that name; also a ``KeyError``."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class AnimationError(StewartError):
    """``--animate`` failed after the run's folder was written (without the animation).

    Attributes
    ----------
    written : list of pathlib.Path
        The files written: the run's log, recording, record and plots.
    """

    def __init__(self, message: str, written: list[Path]) -> None:
        super().__init__(message)
        self.written = written


@dataclass
class SimulationResult:
    """The log of a run (one row per controller sample) and its summary."""

    scenario: Scenario
    columns: list[str]
    data: np.ndarray
    summary: dict[str, Any] = field(default_factory=dict)
    events: list[tuple[float, str, str]] = field(default_factory=list)
    """The supervisor's events, oldest first (the last 64): ``(time s, cause, state)``."""

    def column(self, name: str) -> np.ndarray:
        """Return one column of the log by name (see docs/formats.md).

        Raises
        ------
        ColumnError
            If there is no column of that name (also a ``KeyError``).
        """
        if not isinstance(name, str):
            raise ArgumentTypeError(f"`name` must be a str, got {type(name).__name__}")
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise ColumnError(f"no log column {name!r}") from None

    def adaptation(self) -> dict[str, np.ndarray]:
        """Return what the online adaptation had learnt at the end of the run.

        Returns
        -------
        dict
            ``coulomb`` (6,) N, ``viscous`` (6,) N s/m, ``offset`` (6,) N (a constant leg
            force) and ``stribeck`` (6,) N (a Stribeck friction at the file's Stribeck
            velocity) beyond the controller's platform file, ``static_split`` (6,) N (the
            tare's share that is a constant leg force, with ``adaptation.static_split``) and
            ``load_mass`` (3,) kg (the tared load's inertia along the base axes, with
            ``estimator.tare_inertia``), from the last row of the ``adapt_*`` log columns
            (zeros with adaptation off), as ``Controller.adaptation`` gives them.
        """
        last = self.data[-1]
        learnt = {
            name: np.array(
                [last[self.columns.index(f"adapt_{key}_{i}_{unit}")] for i in range(1, 7)]
            )
            for name, key, unit in (
                ("coulomb", "coulomb", "n"),
                ("viscous", "viscous", "n_s_m"),
                ("offset", "offset", "n"),
                ("stribeck", "stribeck", "n"),
                ("static_split", "split", "n"),
            )
        }
        learnt["load_mass"] = np.array(
            [last[self.columns.index(f"adapt_load_mass_{a}_kg")] for a in "xyz"]
        )
        return learnt

    def to_pandas(self) -> Any:
        """Return the log as a pandas DataFrame (needs ``pip install 'stewart[pandas]'``)."""
        from stewart.extras import require

        return require("pandas", "pandas").DataFrame(self.data, columns=self.columns)


def run(scenario: Scenario, progress: bool = False, chunk_s: float = 0.5) -> SimulationResult:
    """Run a scenario and summarize it.

    Parameters
    ----------
    scenario : Scenario
        The scenario (see :func:`stewart.scenario.load_scenario`).
    progress : bool
        Draw a progress bar on standard error.
    chunk_s : float
        Simulated seconds per chunk between progress updates.

    Returns
    -------
    SimulationResult
        The log and its summary.

    Raises
    ------
    StewartError
        If the scenario or its platform is invalid (the message names the file and field).
    """
    if not isinstance(scenario, Scenario):
        raise ArgumentTypeError(f"`scenario` must be a Scenario, got {type(scenario).__name__}")
    if isinstance(chunk_s, bool) or not isinstance(chunk_s, int | float):
        raise ArgumentTypeError(f"`chunk_s` must be a number, got {type(chunk_s).__name__}")
    if not chunk_s > 0.0:
        raise InputError(f"`chunk_s` must be > 0 s, got {chunk_s}")
    platform = scenario.platform()
    machine = scenario.plant_platform()
    try:
        sim = Simulation(platform, scenario.to_json(), machine)
    except StewartError as exc:
        raise describe_error(scenario, exc) from None
    duration = float(scenario.get("duration", 0.0))
    t = 0.0
    with Progress(duration, "s simulated", enabled=progress) as bar:
        while not sim.done:
            # At least the next sample: a chunk below the float spacing of t (1e-20 s) left
            # t where it was and the loop spun for ever.
            t = max(t + chunk_s, sim.time)
            sim.advance(t)
            bar.advance_to(min(sim.time, duration))
    # The whole log handed over, not copied (17.6 MB for 15 s at 1 kHz).
    log = sim.take_log()
    result = SimulationResult(scenario, simulation_log_columns(), log, events=sim.events())
    result.summary = summarize(result)
    return result


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else math.nan


def _max_abs(x: np.ndarray) -> float:
    return float(np.abs(x).max()) if x.size else math.nan


def _settling_time(t: np.ndarray, dev: np.ndarray, release_s: float) -> float | None:
    """Return the settling time after a release, s.

    The time after ``release_s`` until ``|dev|`` stays within 2 % of its peak during and after
    the push (at least 1 mm) to the end of the run; None if it never does.
    """
    after = t >= release_s
    if not after.any():
        return None
    peak = float(np.abs(dev[t >= release_s - 1.0]).max())
    band = max(0.02 * peak, 1e-3)
    outside = np.flatnonzero(after & (np.abs(dev) > band))
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last + 1 >= t.size:
        return None
    return float(t[last + 1] - release_s)


def summarize(result: SimulationResult) -> dict[str, Any]:
    """Compute the summary of a run (every figure from the log; see docs/paper-scenario.md)."""
    sc = result.scenario
    col = result.column
    t = col("time_s")
    period = float(sc.get("controller.period"))
    mass = np.asarray(sc.get("impedance.mass"), dtype=float)
    damping = np.asarray(sc.get("impedance.damping"), dtype=float)
    stiffness = np.asarray(sc.get("impedance.stiffness"), dtype=float)
    applied = np.column_stack([col(f"applied_{a}") for a in ("fx_n", "fy_n", "fz_n")])
    est = np.column_stack([col(f"est_{a}") for a in ("fx_n", "fy_n", "fz_n")])
    contact = np.linalg.norm(applied, axis=1) > 1e-9
    # Ready, Running, Holding: the controller runs; Stopping, Stopped, Fault: it no longer does
    # (its last estimate is held), so those samples are left out of the free-motion figures.
    running = col("supervisor_state") <= 2
    summary: dict[str, Any] = {"samples": int(t.size), "period_s": period}
    dev = {a: col(f"true_{a}_m") - col(f"ref_{a}_m") for a in ("x", "y", "z")}
    segments = sc.get("wrench", []) or []
    # The second-order response is the platform origin's only when the impedance acts there,
    # on base axes, every axis compliant, and the push is applied there.
    at_origin = (
        list(sc.get("impedance.center", [0.0] * 3)) == [0.0] * 3
        and sc.get("impedance.frame", "base") == "base"
        and all(sc.get("impedance.selected_axes", [True] * 6))
    )
    pushes = []
    spans = [(float(seg["start"]), float(seg["end"])) for seg in segments]
    settle_s = max(
        admittance_time_constant(float(m), float(c), float(k))
        for m, c, k in zip(mass[:3], damping[:3], stiffness[:3], strict=True)
    )
    for n, seg in enumerate(segments):
        start, end = spans[n]
        # A push the run does not hold whole has no figures (before: a push after the run's
        # end, or of no length, gave a deviation of the last sample and an expected 0).
        # (A segment may start before 0 s: the core applies it from the first sample. Before,
        # one over by then gave the last sample's deviation, and one under way at 0 s a step
        # response timed from its start.)
        outside = (
            "not in the run"
            if t.size == 0 or start >= float(t[-1]) or end <= float(t[0])
            else "of no length"
            if end <= start
            else "starts before the run"
            if start < float(t[0]) - 0.5 * period
            else "ends after the run"
            if end > float(t[-1]) + 0.5 * period
            else None
        )
        if outside is not None:
            pushes.append({"start_s": start, "end_s": end, "not_compared": outside})
            continue
        k = int(np.searchsorted(t, end - 1e-9)) - 1
        entry: dict[str, Any] = {"start_s": start, "end_s": end, "at_s": float(t[k])}
        pointed = list(seg.get("point", [0.0] * 3)) != [0.0] * 3
        # Segments add up: another one over this push's span, or one that ended within five of
        # the admittance's slowest time constants before it (the platform still moving back),
        # makes it no single step from rest.
        overlapped = any(
            m != n and s1 > s0 and s0 < end and s1 > start - 5.0 * settle_s
            for m, (s0, s1) in enumerate(spans)
        )
        # The second-order step response is the expected one only for a step at the origin.
        during = (t >= start) & (t <= end)
        why_not = (
            "interrupted by a stop"
            if not running[during].all()
            else "overlaps another push"
            if overlapped
            else "ramped"
            if seg.get("ramp", 0.0)
            else "applied away from the platform origin"
            if pointed
            else "impedance not at the origin on base axes, every axis compliant"
            if not at_origin
            else None
        )
        if why_not is not None:
            entry["not_compared"] = why_not
        for i, a in enumerate(("x", "y", "z")):
            force = float(seg["value"][i])
            if force == 0.0:
                continue
            entry[f"{a}_deviation_m"] = float(dev[a][k])
            if why_not is not None:
                continue
            expected = admittance_step_response(
                mass[i], damping[i], stiffness[i], force, float(t[k]) - start
            )
            entry[f"{a}_expected_m"] = expected
            entry[f"{a}_settling_s"] = _settling_time(t, dev[a], end)
        pushes.append(entry)
    summary["pushes"] = pushes
    last = t >= t[-1] - 2.0
    summary["return"] = {f"{a}_final_deviation_m": float(dev[a][-1]) for a in ("x", "y", "z")} | {
        f"{a}_max_abs_deviation_last_2s_m": float(np.abs(dev[a][last]).max()) for a in "xyz"
    }
    err = est - applied
    pushed = contact & running
    summary["estimate_during_contact"] = {
        f"{c}_{kind}": (_rms(err[pushed, i]) if kind == "rms_n" else float(err[pushed, i].mean()))
        if pushed.any()
        else None
        for i, c in enumerate(("fx", "fy", "fz"))
        for kind in ("rms_n", "bias_n")
    }
    free = ~contact & (t > 0.05) & running
    flags = col("contact")
    servo = {a: col(f"true_{a}_m") - col(f"comp_{a}_m") for a in ("x", "y", "z")}
    summary["outside_contact"] = {
        "servo_tracking_rms_m": {a: _rms(servo[a][free]) for a in "xyz"},
        "servo_tracking_max_m": {a: _max_abs(servo[a][free]) for a in "xyz"},
        "reference_deviation_rms_m": {a: _rms(dev[a][free]) for a in "xyz"},
        "estimate_rms_n": {c: _rms(est[free, i]) for i, c in enumerate(("fx", "fy", "fz"))},
        "false_contact_fraction": float(flags[free].mean()) if free.any() else None,
    }
    lengths = np.column_stack([col(f"leg_length_{i}_m") for i in range(1, 7)])

    def legs(name: str, unit: str) -> np.ndarray:
        return np.column_stack([col(f"{name}_{i}_{unit}") for i in range(1, 7)])

    cmd = legs("leg_cmd", "m")
    # Samples whose commands the supervisor sent and a drive follows: Running, Holding,
    # Stopping (Ready sends nothing; Fault holds a faulted drive's measured position).
    state = col("supervisor_state")
    sent = (state >= 1) & (state <= 3)
    step = np.diff(cmd, axis=0) / period
    both = sent[1:] & sent[:-1]
    speed = step[both]
    three = both[1:] & both[:-1]
    accel = (np.diff(step, axis=0) / period)[three]
    platform = sc.platform()
    summary["legs"] = {
        "min_length_m": float(lengths.min()),
        "max_length_m": float(lengths.max()),
        "limit_reached": bool(
            lengths.min() <= platform.min_length or lengths.max() >= platform.max_length
        ),
        "cmd_min_length_m": float(cmd[sent].min()) if sent.any() else None,
        "cmd_max_length_m": float(cmd[sent].max()) if sent.any() else None,
        # Of the commands sent, from their differences (what a drive following them sees),
        # over consecutive samples while the supervisor commanded; and the feedforward.
        "cmd_max_speed_m_s": _max_or_none(np.abs(speed)),
        "cmd_max_acceleration_m_s2": _max_or_none(np.abs(accel)),
        "cmd_max_velocity_feedforward_m_s": _max_or_none(np.abs(legs("leg_vel_cmd", "m_s")[sent])),
        "cmd_max_acceleration_feedforward_m_s2": _max_or_none(
            np.abs(legs("leg_acc_cmd", "m_s2")[sent])
        ),
        # Samples where the controller held the admittance at a soft limit or a leg command
        # on the stroke less the margin (the reference's own share counted apart).
        "clamped_samples": int(col("clamped").sum()),
        "reference_unreachable_samples": int(col("reference_unreachable").sum()),
        # The supervisor's limits: the rate limiter changed the controller's command; the last
        # stage before the drives had to change one; braking beyond the acceleration limit.
        "rate_limited_samples": int(col("rate_limited").sum()),
        "cmd_limited_samples": int(col("cmd_limited").sum()),
        "emergency_brake_samples": int(col("emergency_brake").sum()),
        # Samples the controller should have run and did not: Running or Holding (while Ready,
        # Stopping, Stopped or Fault the supervisor does not ask for it, so those are not
        # failures; a lost or late frame is).
        "controller_failures": int(
            ((col("controller_ok") == 0) & (state >= 1) & (state <= 2)).sum()
        ),
        "samples_after_stop": int((state >= 3).sum()),
    }
    summary["supervisor_events"] = [
        {"time_s": t_s, "cause": cause, "state": state} for t_s, cause, state in result.events
    ]
    return summary


def write_log_csv(result: SimulationResult, path: Path) -> None:
    """Write the log as CSV, the header naming each column with its unit: ``time_s [s]``."""
    header = [f"{c} [{column_unit(c)}]" for c in result.columns]
    write_csv(path, result.data, header, exact_time=False)


def recording_from_result(result: SimulationResult) -> Recording:
    """Return the run's measurements as a recording (the format a real machine writes)."""
    if not isinstance(result, SimulationResult):
        raise ArgumentTypeError(f"`result` must be a SimulationResult, got {type(result).__name__}")
    col = result.column
    rotvec = np.column_stack([col(f"ref_{a}_rad") for a in ("rx", "ry", "rz")])
    angle = np.linalg.norm(rotvec, axis=1)
    axis = np.where(angle[:, None] > 0, rotvec / np.maximum(angle, 1e-300)[:, None], 0.0)
    quat = np.column_stack([np.cos(angle / 2), axis * np.sin(angle / 2)[:, None]])
    euler = rotation_to_euler_zxz(quaternion_to_rotation(quat))
    ref = np.column_stack([col("ref_x_m"), col("ref_y_m"), col("ref_z_m"), euler])
    return Recording(
        time=col("time_s"),
        leg_lengths=np.column_stack([col(f"leg_length_{i}_m") for i in range(1, 7)]),
        currents=np.column_stack([col(f"current_raw_{i}_a") for i in range(1, 7)]),
        reference=ref,
        leg_rates=np.column_stack([col(f"leg_rate_{i}_m_s") for i in range(1, 7)]),
    )


RUN_MARKER = "run.json"
"""The file every run's folder holds: a folder with it is a previous run, replaced whole."""


def write_outputs(
    result: SimulationResult,
    out_dir: str | os.PathLike[str],
    plots: bool = True,
    force: bool = False,
    inputs: Iterable[str | os.PathLike[str]] = (),
    animate: str | None = None,
) -> list[Path]:
    """Write ``log.csv``, ``recording.csv``, ``run.json`` and the plots into a run's folder.

    The folder is written whole or not at all (:func:`stewart.outputs.replace_folder`): the
    files go into a temporary folder beside it, which replaces the folder once complete, so a
    previous run is replaced only by a complete one and a failure leaves it as it was.

    Parameters
    ----------
    result : SimulationResult
        The run.
    out_dir : str or os.PathLike
        The folder: new, empty, or a previous run's (it holds ``run.json``).
    plots : bool
        Write the PNG plots too.
    force : bool
        Replace a non-empty folder that is not a previous run.
    inputs : iterable of str or os.PathLike
        Files the run read (default: the scenario's, :meth:`Scenario.files`); none may be in
        the folder.
    animate : str, optional
        ``"gif"`` or ``"mp4"``: also ``animation.gif`` (``.mp4``) of the run
        (:func:`stewart.view.animate.write_animation`).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    OutputError
        If the folder is a file, holds an input, is a non-empty folder that is not a previous
        run (and not ``force``), or cannot be written; nothing is replaced then.
    AnimationError
        If the animation failed: the folder is written without it (nothing the run produced
        is lost), its files in the error's ``written``. An error that is not a
        :class:`StewartError` (a bug, Ctrl-C) is raised as it is, the folder written too.
    """
    if not isinstance(result, SimulationResult):
        raise ArgumentTypeError(f"`result` must be a SimulationResult, got {type(result).__name__}")
    files = [*result.scenario.files(), *as_paths(inputs, "inputs")]

    def write(folder: Path) -> list[Path]:
        written = [folder / "log.csv", folder / "recording.csv", folder / RUN_MARKER]
        write_log_csv(result, written[0])
        write_recording(recording_from_result(result), written[1])
        record = {
            "scenario_file": result.scenario.source,
            "scenario": json.loads(result.scenario.to_json()),
            "summary": result.summary,
            # The controller's platform's scales and the defaults on them (a value the scenario
            # sets replaces its default: `scenario` above).
            "machine_scale": result.scenario.platform().machine_scale(),
            "columns": [{"name": c, "unit": column_unit(c)} for c in result.columns],
        }
        text = json_text(record)
        write_file(written[2], lambda p: p.write_text(text, encoding="utf-8"))
        if plots:
            from stewart.plots import plot_all

            written += plot_all(result, folder)
        if animate:
            from stewart.view.animate import write_animation

            # The run is written whatever becomes of its animation (a presentation of it).
            try:
                written.append(
                    write_animation(result, folder / f"animation.{animate}", what="--animate")
                )
            except BaseException as exc:  # noqa: BLE001 - raised below, once the run is written
                failed.append(exc)
        return written

    failed: list[BaseException] = []
    written = replace_folder(out_dir, write, RUN_MARKER, files, force)
    if failed:
        exc = failed[0]
        if not isinstance(exc, StewartError):
            raise exc
        raise AnimationError(
            f"--animate: {exc}; the run was written without animation.{animate}: "
            f"{written[0].parent}",
            written,
        ) from exc
    return written


def _why_not_compared(reason: str) -> str:
    """Return a push's ``not_compared`` reason as a sentence for the printed summary.

    Most reasons read after "the push is" ("ramped", "interrupted by a stop"); two do not
    ("overlaps another push", "impedance not at the origin ..."), which printed as "the push
    is overlaps another push".
    """
    if reason == "overlaps another push":
        return "the push overlaps another push"
    if reason.startswith("impedance not "):
        return "the impedance is not " + reason.removeprefix("impedance not ")
    return f"the push is {reason}"


def format_summary(summary: dict[str, Any]) -> str:
    """Return the summary as a plain-text table."""
    lines = []
    for p in summary.get("pushes", []):
        if "at_s" not in p:  # a push the run does not hold whole: no figures
            lines.append(f"push {p['start_s']:g}-{p['end_s']:g} s: {p['not_compared']}")
            continue
        lines.append(f"push {p['start_s']:g}-{p['end_s']:g} s, deviation at {p['at_s']:.3f} s:")
        for a in "xyz":
            if f"{a}_expected_m" in p:
                got, exp = p[f"{a}_deviation_m"], p[f"{a}_expected_m"]
                lines.append(
                    f"  {a}: {got:+.4f} m   expected {exp:+.4f} m   error {got - exp:+.4f} m"
                )
            elif f"{a}_deviation_m" in p:
                lines.append(f"  {a}: {p[f'{a}_deviation_m']:+.4f} m")
        if "not_compared" in p:
            lines.append(f"  (no second-order comparison: {_why_not_compared(p['not_compared'])})")
    r = summary["return"]
    lines.append(
        "after release: final deviation x {:+.4f} z {:+.4f} m; "
        "max |dev| last 2 s x {:.4f} z {:.4f} m".format(
            r["x_final_deviation_m"],
            r["z_final_deviation_m"],
            r["x_max_abs_deviation_last_2s_m"],
            r["z_max_abs_deviation_last_2s_m"],
        )
    )
    e = summary["estimate_during_contact"]
    if e.get("fx_rms_n") is not None:
        lines.append(
            "estimate during contact: rms error fx {:.2f} fz {:.2f} N; "
            "bias fx {:+.2f} fz {:+.2f} N".format(
                e["fx_rms_n"], e["fz_rms_n"], e["fx_bias_n"], e["fz_bias_n"]
            )
        )
    o = summary["outside_contact"]
    lines.append(
        "outside contact: servo tracking rms x {:.3f} z {:.3f} mm (max {:.3f} / {:.3f} mm); "
        "estimate rms fx {:.2f} fz {:.2f} N; false contact {:.1%}".format(
            o["servo_tracking_rms_m"]["x"] * 1e3,
            o["servo_tracking_rms_m"]["z"] * 1e3,
            o["servo_tracking_max_m"]["x"] * 1e3,
            o["servo_tracking_max_m"]["z"] * 1e3,
            o["estimate_rms_n"]["fx"],
            o["estimate_rms_n"]["fz"],
            o["false_contact_fraction"] or 0.0,
        )
    )
    g = summary["legs"]
    lines.append(
        "legs: {:.4f} .. {:.4f} m; limit reached: {}; clamped samples: {} "
        "(reference unreachable {}); controller failures: {}".format(
            g["min_length_m"],
            g["max_length_m"],
            "YES" if g["limit_reached"] else "no",
            g["clamped_samples"],
            g["reference_unreachable_samples"],
            g["controller_failures"],
        )
        + (f"; samples after a stop {g['samples_after_stop']}" if g["samples_after_stop"] else "")
    )
    lines.append(
        "leg commands: {} .. {} m, speed <= {} m/s, acceleration <= {} m/s^2; "
        "rate-limited samples {}; last-stage limited {}; emergency braking {}".format(
            *(
                "-" if g[k] is None else f"{g[k]:.4g}"
                for k in (
                    "cmd_min_length_m",
                    "cmd_max_length_m",
                    "cmd_max_speed_m_s",
                    "cmd_max_acceleration_m_s2",
                )
            ),
            g["rate_limited_samples"],
            g["cmd_limited_samples"],
            g["emergency_brake_samples"],
        )
    )
    for ev in summary.get("supervisor_events", []):
        if ev["cause"] != "reset" or ev["time_s"] > 0.0:
            lines.append(f"supervisor: {ev['time_s']:.3f} s {ev['cause']} -> {ev['state']}")
    return "\n".join(lines)
