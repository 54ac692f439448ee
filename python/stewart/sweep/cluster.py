"""The Dask backend of a sweep: runs in tasks of a few each, results streamed back as they finish.

``connect`` gives a ``distributed.Client``: to an existing scheduler (``tcp://HOST:8786``), or
to a :class:`distributed.LocalCluster` of worker processes it starts on this machine (one
thread each: a task's runs go on one Rust thread). :func:`run_on_cluster` maps the tasks over
it and yields each run's outcome as its task finishes. Dask runs a lost worker's tasks again
on another (up to its ``distributed.scheduler.allowed-failures``, 3 by default); a task that
still fails, or whose code raises, is recorded as an error of each of its runs, and the sweep
goes on. Needs the extra ``dask`` (``pip install 'stewart[dask]'``), and ``stewart`` of the
same version on every worker.
"""

from __future__ import annotations

import contextlib
import logging
import math
import re
from collections.abc import Iterator
from typing import Any

from stewart._core import InputError
from stewart.extras import require
from stewart.sweep.runs import RunOutcome, RunTask, run_chunk

_ADDRESS = re.compile(r"^(tcp|tls|ucx|ws|wss)://(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")
MAX_CHUNK = 10
"""The most runs :func:`default_chunk_size` puts in one task."""


def check_address(address: str) -> str:
    """Return a scheduler address if it reads ``PROTOCOL://HOST:PORT``, else raise InputError.

    Raises
    ------
    InputError
        Naming the address, e.g. ``--scheduler 'localhost'``.
    """
    m = _ADDRESS.match(address) if isinstance(address, str) else None
    if m is None or not 0 < int(m.group(3)) < 65536:
        raise InputError(
            f"--scheduler {address!r}: expected a scheduler address tcp://HOST:PORT "
            "(e.g. tcp://10.0.0.5:8786)"
        )
    return address


@contextlib.contextmanager
def connect(
    scheduler: str | None = None, workers: int | None = None, timeout_s: float = 10.0
) -> Iterator[Any]:
    """Open a Dask client: to ``scheduler``, or to a local cluster of ``workers`` processes.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler, ``tcp://HOST:PORT``.
    workers : int, optional
        Worker processes of a local cluster started here (and stopped at the end), one thread
        each, bound to 127.0.0.1 (its dashboard on a free port there).
    timeout_s : float
        Seconds to wait for the scheduler.

    Yields
    ------
    distributed.Client
        The client; closed (and the local cluster stopped) on leaving.

    Raises
    ------
    MissingDependencyError
        If ``distributed`` is not installed (says what to install).
    InputError
        If both or neither are given, ``workers <= 0``, the address is malformed, or no
        scheduler answers there (each names the option and value).
    """
    if (scheduler is None) == (workers is None):
        raise InputError("give one of --scheduler ADDRESS or --workers N")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise InputError(f"--workers must be an integer, got {workers!r}")
    if workers is not None and workers <= 0:
        raise InputError(f"--workers must be > 0, got {workers}")
    if scheduler is not None:
        check_address(scheduler)
    distributed = require("distributed", "dask")
    with contextlib.ExitStack() as stack:
        if workers is not None:
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",
                    silence_logs=logging.CRITICAL,
                )
            )
            client = stack.enter_context(distributed.Client(cluster))
        else:
            try:
                client = distributed.Client(scheduler, timeout=f"{timeout_s}s")
            except (OSError, TimeoutError) as exc:
                raise InputError(
                    f"--scheduler {scheduler}: no scheduler answered within {timeout_s:g} s "
                    f"({type(exc).__name__}: {exc})"
                ) from None
            stack.enter_context(client)
        yield client


def default_chunk_size(runs: int, threads: int) -> int:
    """Return the runs per task: about four tasks per worker thread, at most :data:`MAX_CHUNK`.

    Small tasks keep every worker busy to the end and lose little when a worker dies; a few
    runs per task keep the scheduler's overhead (a few ms a task) small against the runs'.
    """
    return max(1, min(MAX_CHUNK, math.ceil(runs / max(4 * threads, 1))))


def run_on_cluster(
    client: Any, tasks: list[RunTask], chunk_size: int | None = None, keep_logs: bool = False
) -> Iterator[RunOutcome]:
    """Run the tasks on a Dask cluster in chunks; yield each outcome as its chunk finishes.

    Parameters
    ----------
    client : distributed.Client
        The cluster (see :func:`connect`).
    tasks : list of RunTask
        The runs (:func:`stewart.sweep.runs.make_tasks`).
    chunk_size : int, optional
        Runs per task (default: :func:`default_chunk_size` over the cluster's threads).
    keep_logs : bool
        Send every log back.

    Yields
    ------
    RunOutcome
        Every task's runs, chunk by chunk in the order the chunks finish. A chunk that failed
        as a whole (its worker lost more often than Dask retries, say) gives each of its runs
        the error.

    Raises
    ------
    InputError
        If ``chunk_size <= 0``.
    """
    distributed = require("distributed", "dask")
    if chunk_size is None:
        chunk_size = default_chunk_size(len(tasks), sum(client.nthreads().values()))
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size <= 0:
        raise InputError(f"--chunk must be an integer > 0, got {chunk_size!r}")
    chunks = [tasks[i : i + chunk_size] for i in range(0, len(tasks), chunk_size)]
    futures = client.map(run_chunk, chunks, keep_logs=keep_logs, pure=False)
    chunk_of = {f.key: c for f, c in zip(futures, chunks, strict=True)}
    try:
        for future in distributed.as_completed(futures):
            try:
                outcomes = future.result()
            except Exception as exc:  # a task's failure is its runs' error
                reason = f"{type(exc).__name__}: {exc}"
                outcomes = [
                    RunOutcome(t.index, error=f"run {t.index}: task failed: {reason}")
                    for t in chunk_of[future.key]
                ]
            future.release()
            yield from outcomes
    finally:
        client.cancel([f for f in futures if not f.done()])
