"""What a view or an export reads: a run's folder, its ``log.csv``, or a ``recording.csv``.

A run's folder (``stewart simulate --out DIR``) holds ``log.csv`` and ``run.json``, which names
the platform; a recording (what a machine logs, docs/formats.md) needs the platform given.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stewart._core import InputError, Platform, StewartError
from stewart.outputs import as_path
from stewart.platform import load_platform

LOG = "log.csv"
"""The log's file name in a run's folder."""
RUN = "run.json"
"""The run's record in its folder: the scenario as run (its platform) and the events."""

POSE = ("x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad")
WRENCH = ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")
REQUIRED = (
    ["time_s", "supervisor_state"]
    + [f"{k}_{a}" for k in ("meas", "ref") for a in POSE]
    + [f"est_{a}" for a in WRENCH]
    + [f"leg_length_{i}_m" for i in range(1, 7)]
    + [f"leg_rate_{i}_m_s" for i in range(1, 7)]
)
"""The log columns a view needs (docs/formats.md); a log without one is refused, naming it.
The applied wrench (``applied_*``: a simulation's) is drawn where the log has it; the drives'
force comes from ``current_filtered_*``, or ``current_raw_*`` in a sample without them (a
machine's log, the ``momentum`` and ``kalman`` estimators'); a sample without a current has none."""


class LogError(InputError):
    """A run's folder or log cannot be read; the message names the file and what is wrong."""


@dataclass
class Log:
    """A simulation log: its columns by name, the platform it ran, the supervisor's events.

    Attributes
    ----------
    source : str
        Where it came from, for messages and titles.
    columns : list of str
        Column names without units (``time_s``, ...; docs/formats.md).
    data : numpy.ndarray
        One row per controller sample, SI units as the column names say.
    platform : Platform
        The controller's platform (the scenario's).
    events : list of tuple
        The supervisor's events ``(time s, cause, state)``.
    files : list of pathlib.Path
        The files read (a view's outputs may not replace them).
    """

    source: str
    columns: list[str]
    data: np.ndarray
    platform: Platform
    events: list[tuple[float, str, str]] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)

    def column(self, name: str) -> np.ndarray:
        """Return one column by name (SI units)."""
        return np.asarray(self.data[:, self.columns.index(name)])


def _header(path: Path) -> list[str]:
    try:
        with path.open(encoding="utf-8-sig") as f:
            line = f.readline()
    except (OSError, UnicodeDecodeError) as exc:
        raise LogError(f"{path}: cannot read: {exc}") from None
    return [c.split("[")[0].strip() for c in line.strip().split(",")]


def is_log(path: Path) -> bool:
    """Return whether a CSV file is a simulation log (its first column is ``time_s``)."""
    header = _header(path)
    return bool(header) and header[0] == "time_s"


def check_columns(columns: list[str], where: str) -> None:
    """Refuse a log without a column a view needs, naming every missing one.

    Raises
    ------
    LogError
        If a column of :data:`REQUIRED` is missing (a log of an older version, say).
    """
    missing = [c for c in REQUIRED if c not in columns]
    if not {"current_filtered_1_a", "current_raw_1_a"} & set(columns):
        missing.append("current_filtered_1_a (or current_raw_1_a)")
    if missing:
        raise LogError(
            f"{where}: missing log column(s) {', '.join(missing)}; a log of an older stewart? "
            "run the scenario again with `stewart simulate`"
        )


def read_log(path: Path) -> tuple[list[str], np.ndarray]:
    """Read a ``log.csv``: its column names (units stripped) and its rows.

    Raises
    ------
    LogError
        If the file cannot be read, has fewer than 2 rows, a cell that is not a number, or
        lacks a required column (named).
    """
    columns = _header(path)
    check_columns(columns, str(path))
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise LogError(f"{path}: not a table of numbers: {exc}") from None
    if data.shape[0] < 2 or data.shape[1] != len(columns):
        raise LogError(
            f"{path}: needs at least 2 rows of {len(columns)} values, got {data.shape[0]} "
            f"row(s) of {data.shape[1]}"
        )
    return columns, data


def _read_run(run: Path) -> dict[str, object]:
    """Return a run's ``run.json`` as a dict."""
    try:
        record = json.loads(run.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise LogError(f"{run}: cannot read: {exc}") from None
    if not isinstance(record, dict):
        raise LogError(f"{run}: not a run's record (a JSON object)")
    return record


def _events(run: Path, record: dict[str, object]) -> list[tuple[float, str, str]]:
    """Return the supervisor's events a run's record holds (none in an older one).

    A simulation keeps them in ``summary.supervisor_events``, a machine's run (``stewart
    machine run``, ``record``) in ``supervisor_events``; either, or both (each event once).
    """
    summary = record.get("summary", {})
    places = [
        (
            "summary.supervisor_events",
            summary.get("supervisor_events") if isinstance(summary, dict) else None,
        ),
        ("supervisor_events", record.get("supervisor_events")),
    ]
    events: dict[tuple[float, str, str], None] = {}
    for where, items in places:
        if items is None:
            continue
        try:
            if not isinstance(items, list):
                raise TypeError(f"a list, got {type(items).__name__}")
            for e in items:
                events[(float(e["time_s"]), str(e["cause"]), str(e["state"]))] = None
        except (KeyError, TypeError, ValueError) as exc:
            raise LogError(f"{run}: malformed {where} ({exc})") from None
    return sorted(events, key=lambda e: e[0])


def _run_platform(run: Path, record: dict[str, object]) -> Platform:
    """Return the platform a run's record names.

    That is ``scenario.platform``, or for a machine's run its ``machine_file``'s platform.
    """
    machine = record.get("machine_file")
    if isinstance(machine, str):
        from stewart.machine.file import load_machine

        # Written resolved; an older record's is relative to where it ran: tried from here,
        # then from the run's folder.
        path = Path(machine)
        if not path.is_absolute() and not path.is_file() and (run.parent / path).is_file():
            path = run.parent / path
        try:
            return load_machine(path).platform()
        except StewartError as exc:
            raise LogError(f"{run}: its machine file: {exc}; give --platform") from None
    scenario = record.get("scenario")
    source = scenario.get("platform") if isinstance(scenario, dict) else None
    if not isinstance(source, str):
        raise LogError(f"{run}: no scenario.platform; give --platform")
    try:
        return load_platform(source)
    except StewartError as exc:
        raise LogError(f"{run}: its platform: {exc}; give --platform") from None


def load_log(
    source: str | os.PathLike[str], platform: Platform | str | os.PathLike[str] | None = None
) -> Log:
    """Read a run's folder, or a ``log.csv`` with its ``run.json`` beside it.

    Parameters
    ----------
    source : str or os.PathLike
        A run's folder (``stewart simulate --out DIR``) or its ``log.csv``.
    platform : Platform, str or os.PathLike, optional
        The platform (a file or preset name); default the one ``run.json`` names.

    Returns
    -------
    Log
        The log.

    Raises
    ------
    LogError
        If the folder or a file in it is missing or malformed (named), or a column is missing.
    """
    path = as_path(source, "source")
    if not path.exists():
        raise LogError(f"{path}: no such run folder or file")
    log_path = path / LOG if path.is_dir() else path
    if not log_path.is_file():
        raise LogError(f"{path}: not a run's folder: no {LOG} in it")
    run = log_path.parent / RUN
    record = _read_run(run) if run.is_file() else {}
    if isinstance(platform, Platform):
        model = platform
    elif platform is not None:
        model = load_platform(platform)
    elif record:
        model = _run_platform(run, record)
    else:
        raise LogError(f"{log_path}: no {RUN} beside it to name the platform; give --platform")
    columns, data = read_log(log_path)
    files = [log_path, run] if record else [log_path]
    return Log(str(path), columns, data, model, _events(run, record), files)
