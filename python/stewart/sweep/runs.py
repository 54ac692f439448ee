"""Running a sweep's scenarios: on this machine's Rust threads, or chunk by chunk on a cluster.

A run is shipped as a :class:`RunTask`: its scenario's fields, the core's JSON of it and the
text of its platform file, so a worker on another machine needs none of this machine's files
(only ``stewart`` installed). Both backends end in the same code: the core's
``Batch`` runs the scenario JSON on the platform built from that text, and
:func:`stewart.simulate.summarize` reads its log. The same scenario (its ``plant.seed``
included) therefore gives the same summary, bit for bit, wherever it runs.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import (
    ArgumentTypeError,
    Batch,
    InputError,
    Platform,
    StewartError,
    simulation_log_columns,
)
from stewart.platform import load_platform
from stewart.progress import Progress
from stewart.scenario import Scenario
from stewart.simulate import SimulationResult, summarize

Events = list[tuple[float, str, str]]

_MAX_POLL_S = 3600.0
"""The longest wait for a finished run between two looks at the progress bar and Ctrl-C."""


@dataclass
class RunSummary:
    """One run of a batch: its scenario, summary and supervisor events, or its error."""

    scenario: Scenario
    summary: dict[str, Any] = field(default_factory=dict)
    events: Events = field(default_factory=list)
    error: str | None = None
    result: SimulationResult | None = None
    """The whole log, when ``keep_logs`` was set."""

    @property
    def ok(self) -> bool:
        """Whether the run completed."""
        return self.error is None


@dataclass
class RunTask:
    """What a worker needs to run one scenario: nothing of the machine that made it."""

    index: int
    fields: dict[str, Any]
    base_dir: str
    source: str
    scenario_json: str
    platform_toml: str
    plant_platform_toml: str | None = None
    """The text of the machine's own platform file (``plant.platform``), if it names one."""


@dataclass
class RunOutcome:
    """What a worker sends back for one run."""

    index: int
    summary: dict[str, Any] = field(default_factory=dict)
    events: Events = field(default_factory=list)
    error: str | None = None
    log: np.ndarray | None = None
    pid: int = 0
    """The process that ran it (the worker's)."""


class _ShippedScenario(Scenario):
    """A scenario whose platform comes from the text shipped with it, not from a file."""

    def __init__(self, task: RunTask, platform: Platform, plant: Platform | None = None) -> None:
        super().__init__(task.fields, Path(task.base_dir), task.source)
        self._platform = platform
        self._plant = plant

    def platform(self) -> Platform:
        """Return the platform built from the shipped text."""
        return self._platform

    def plant_platform(self) -> Platform | None:
        """Return the machine's platform from the shipped text, or None."""
        return self._plant


def make_tasks(scenarios: list[Scenario]) -> list[RunTask]:
    """Return each scenario as a task (paths resolved, reference CSV and platform read here).

    Raises
    ------
    StewartError
        If a scenario's fields or platform files (``platform``, ``plant.platform``) cannot be
        read (names the scenario's index).
    """
    texts: dict[Path, str] = {}
    tasks = []
    for i, sc in enumerate(scenarios):
        platform, machine = sc.platform_path(), sc.plant_platform_path()
        for path in (platform, machine):
            if path is not None and path not in texts:
                load_platform(path)  # refuses a bad platform file here, naming it
                texts[path] = path.read_text(encoding="utf-8")
        try:
            text = sc.to_json()
        except StewartError as exc:
            raise type(exc)(f"scenario {i}: {exc}") from None
        plant = None if machine is None else texts[machine]
        tasks.append(
            RunTask(i, sc.fields, str(sc.base_dir), sc.source, text, texts[platform], plant)
        )
    return tasks


def check_tasks(tasks: list[RunTask]) -> None:
    """Check every task's scenario here, as the threads backend does, before any is sent.

    The core's ``Batch`` reads every scenario first and refuses a bad one naming its index; a
    batch made only for that is cancelled before its first run has gone far.

    Raises
    ------
    StewartError
        The first invalid scenario's error, naming its index (``scenario 3: ...``).
    """
    models, plants = _platforms(tasks)
    batch = Batch(models, [t.scenario_json for t in tasks], 1, plants)
    batch.cancel()
    batch.close()


_LOCAL_INDEX = re.compile(r"^run \d+: ")


def _platforms(tasks: list[RunTask]) -> tuple[list[Platform], list[Platform | None]]:
    """Each task's platform and machine platform (or None), each text built once."""
    built: dict[str, Platform] = {}

    def build(text: str) -> Platform:
        if text not in built:
            built[text] = Platform.from_toml(text)
        return built[text]

    models = [build(t.platform_toml) for t in tasks]
    plants = [
        None if t.plant_platform_toml is None else build(t.plant_platform_toml) for t in tasks
    ]
    return models, plants


def run_batch(
    tasks: list[RunTask], threads: int, keep_logs: bool, poll_s: float = 0.2
) -> Iterator[RunOutcome]:
    """Run tasks on the core's Batch and yield each outcome as it finishes (any order).

    Parameters
    ----------
    tasks : list of RunTask
        The runs.
    threads : int
        Rust threads (0: one per core).
    keep_logs : bool
        Send each log back in ``RunOutcome.log``.
    poll_s : float
        Seconds between checks for a finished run (a Ctrl-C is seen between two).

    Yields
    ------
    RunOutcome
        A failed run (its run or its summary) has ``error`` set, naming the task's index.

    Raises
    ------
    StewartError
        If a scenario is invalid (names its index in ``tasks``); nothing runs then.
    """
    models, plants = _platforms(tasks)
    batch = Batch(models, [t.scenario_json for t in tasks], threads, plants)
    columns = simulation_log_columns()
    pid = os.getpid()
    left = len(tasks)
    try:
        while left:
            taken = batch.take_next(poll_s)
            if taken is None:
                continue
            k, finished, error = taken
            left -= 1
            task = tasks[k]
            out = RunOutcome(task.index, pid=pid)
            if finished is None:
                out.error = f"run {task.index}: " + _LOCAL_INDEX.sub("", error or "failed")
            else:
                log, events = finished
                scenario = _ShippedScenario(task, models[k], plants[k])
                try:
                    out.summary = summarize(SimulationResult(scenario, columns, log, events=events))
                except Exception as exc:  # a run's failure is recorded, not raised
                    out.error = f"run {task.index}: summary failed: {type(exc).__name__}: {exc}"
                out.events = events
                out.log = log if keep_logs else None
            yield out
    finally:
        batch.close()


def run_chunk(tasks: list[RunTask], keep_logs: bool = False) -> list[RunOutcome]:
    """Run a chunk of tasks on one Rust thread: what a cluster's worker does with a task.

    Parameters
    ----------
    tasks : list of RunTask
        A few runs.
    keep_logs : bool
        Send each log back.

    Returns
    -------
    list of RunOutcome
        One per task, a failed run with its error.
    """
    return sorted(run_batch(tasks, 1, keep_logs), key=lambda o: o.index)


def run_many(
    scenarios: list[Scenario],
    threads: int = 0,
    progress: bool = False,
    keep_logs: bool = False,
    poll_s: float = 0.2,
    client: Any = None,
    chunk_size: int | None = None,
    on_run: Callable[[int, RunSummary], None] | None = None,
) -> list[RunSummary]:
    """Run scenarios in parallel and summarize each: on Rust threads, or on a Dask cluster.

    Parameters
    ----------
    scenarios : list of Scenario
        The runs; each may name its own platform.
    threads : int
        Worker threads on this machine (0: one per core); not used with ``client``.
    progress : bool
        Draw a progress bar (runs, rate, ETA) on standard error.
    keep_logs : bool
        Keep every run's whole log in ``RunSummary.result`` (memory: about 12 MB per 15 s at
        1 kHz).
    poll_s : float
        Seconds between progress updates (threads).
    client : distributed.Client, optional
        Run on this Dask cluster instead (:func:`stewart.sweep.cluster.connect`), in tasks of
        ``chunk_size`` runs; a lost worker's tasks are run again by Dask.
    chunk_size : int, optional
        Runs per cluster task (default: :func:`stewart.sweep.cluster.default_chunk_size`).
    on_run : callable, optional
        Called as ``on_run(index, run)`` as each run finishes (in the order they finish); it
        may set ``run.result = None`` to drop a log it has written.

    Returns
    -------
    list of RunSummary
        In the order of ``scenarios``; a failed run has ``error`` set and an empty summary.

    Raises
    ------
    StewartError
        If a scenario is invalid (the message names its index); nothing runs then.
    """
    # (Before: threads="2" or None raised a bare TypeError from the comparison, a poll_s of
    # 1e30 s a PanicException from the core's timeout, one of -1 or NaN "timeout must be ...".)
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer):
        raise ArgumentTypeError(f"`threads` must be a whole number, got {type(threads).__name__}")
    if threads < 0:
        raise InputError(f"threads must be >= 0, got {threads}")
    if isinstance(poll_s, bool) or not isinstance(poll_s, int | float | np.floating):
        raise ArgumentTypeError(f"`poll_s` must be a number, got {type(poll_s).__name__}")
    if not (math.isfinite(poll_s) and poll_s > 0.0):
        raise InputError(f"`poll_s` must be finite and > 0 s, got {poll_s}")
    # It only paces the progress bar and Ctrl-C: a run that finishes is taken at once.
    poll_s = min(float(poll_s), _MAX_POLL_S)
    if isinstance(scenarios, Scenario | str | bytes) or not isinstance(scenarios, Iterable):
        raise ArgumentTypeError(
            f"`scenarios` must be a list of Scenario, got {type(scenarios).__name__}"
        )
    scenarios = list(scenarios)
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise ArgumentTypeError(f"`scenarios[{i}]` must be a Scenario, got {type(sc).__name__}")
    tasks = make_tasks(scenarios)
    outcomes: Iterable[RunOutcome]
    if client is None:
        outcomes = run_batch(tasks, threads, keep_logs, poll_s)
    else:
        from stewart.sweep.cluster import run_on_cluster

        check_tasks(tasks)
        outcomes = run_on_cluster(client, tasks, chunk_size, keep_logs)
    out = [RunSummary(sc) for sc in scenarios]
    columns = simulation_log_columns()
    failed = 0
    try:
        with Progress(len(scenarios), "runs", enabled=progress) as bar:
            for o in outcomes:
                run = out[o.index]
                run.summary, run.events, run.error = o.summary, o.events, o.error
                if o.log is not None:
                    run.result = SimulationResult(
                        run.scenario, columns, o.log, run.summary, o.events
                    )
                if on_run is not None:
                    on_run(o.index, run)
                failed += o.error is not None
                if failed:
                    bar.note(f"{failed} failed")
                bar.update(1)
    finally:
        # Leaving early (a Ctrl-C): the runs under way are cancelled now, not when collected.
        close = getattr(outcomes, "close", None)
        if close is not None:
            close()
    return out
