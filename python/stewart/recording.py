"""Recordings from real machines (CSV) and the wrench estimated from them.

Format (docs/formats.md): a header row, then one row per sample. Required columns: ``time``
(s), ``leg_length_1`` .. ``leg_length_6`` (m, joint centre to joint centre),
``motor_current_1`` .. ``motor_current_6`` (A). Optional: ``ref_x, ref_y, ref_z`` (m),
``ref_phi, ref_theta, ref_psi`` (rad, ZXZ), ``leg_rate_1`` .. ``leg_rate_6`` (m/s, the drives'
velocities). Header names may carry a unit in brackets (``time [s]``), which must then be the
documented one (:data:`UNITS`); other columns are kept but not used. Sampling may be
non-uniform; short gaps restart the estimator.
"""

from __future__ import annotations

import csv
import math
import os
import re
from array import array
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import (
    ArgumentTypeError,
    InputError,
    Platform,
    PlatformFileError,
    estimate_wrench,
)
from stewart.outputs import as_path, write_csv
from stewart.plots import save_figure

LEGS = [f"leg_length_{i}" for i in range(1, 7)]
CURRENTS = [f"motor_current_{i}" for i in range(1, 7)]
RATES = [f"leg_rate_{i}" for i in range(1, 7)]
REFS = ["ref_x", "ref_y", "ref_z", "ref_phi", "ref_theta", "ref_psi"]
WRENCH = ["fx", "fy", "fz", "mx", "my", "mz"]
UNITS = (
    {"time": "s"}
    | {c: "m" for c in LEGS}
    | {c: "A" for c in CURRENTS}
    | {c: "m/s" for c in RATES}
    | {c: ("m" if c in ("ref_x", "ref_y", "ref_z") else "rad") for c in REFS}
)
"""The documented unit of each column a recording is read for (docs/formats.md)."""
MAX_INTERVAL_S = 1.0
"""A recording's median interval must be below this (s): else its time is not in seconds."""


class RecordingError(PlatformFileError):
    """A recording file is malformed; the message names the line and the column."""


@dataclass
class Recording:
    """A recording: arrays of one row per sample."""

    time: np.ndarray
    leg_lengths: np.ndarray
    currents: np.ndarray
    reference: np.ndarray | None = None
    leg_rates: np.ndarray | None = None


def _check_type(value: object, kind: type, name: str) -> None:
    """Raise ArgumentTypeError unless ``value`` is a ``kind``."""
    if not isinstance(value, kind):
        raise ArgumentTypeError(f"`{name}` must be a {kind.__name__}, got {type(value).__name__}")


def _name(header: str) -> str:
    return header.split("[")[0].strip().lower()


def header_names(path: Path, header: list[str], units: dict[str, str]) -> list[str]:
    """Return the column names of a CSV header, the units in brackets checked.

    Parameters
    ----------
    path : pathlib.Path
        The file, for messages.
    header : list of str
        The header's cells: ``name`` or ``name [unit]``.
    units : dict
        The documented unit of each column that is read; other columns are not checked.

    Returns
    -------
    list of str
        The names, lower case, without units.

    Raises
    ------
    RecordingError
        If a column that is read gives a unit other than its documented one, or a name appears
        twice (which of them to read would be a guess).
    """
    names: list[str] = []
    for k, cell in enumerate(header, start=1):
        name = _name(cell)
        if name and name in names:
            raise RecordingError(
                f"{path}: line 1, column {k}: {name!r} again (first in column "
                f"{names.index(name) + 1}); give each column once"
            )
        names.append(name)
        if "[" not in cell or name not in units:
            continue
        given = cell.split("[", 1)[1].rstrip().removesuffix("]").strip()
        if given != units[name]:
            raise RecordingError(
                f"{path}: line 1, column {name!r}: unit [{given}], expected [{units[name]}] "
                "(values are read in SI units; convert the column)"
            )
    return names


def check_row_lengths(path: Path, rows: list[list[str]], width: int, first_line: int = 2) -> None:
    """Refuse a row with more cells than the header has columns (values of no column).

    Trailing empty cells (a spreadsheet's export) hold nothing and pass.

    Raises
    ------
    RecordingError
        Naming the line, its number of cells and the header's.
    """
    for n, row in enumerate(rows, start=first_line):
        if len(row) > width and any(c.strip() for c in row[width:]):
            raise RecordingError(
                f"{path}: line {n}: {len(row)} cells, the header has {width} columns"
            )


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Read and check a recording CSV.

    A UTF-8 byte order mark before the header (a spreadsheet's export) and blank lines at the
    end are allowed.

    Raises
    ------
    RecordingError
        For a missing required column, a column named twice, columns separated by semicolons
        or tabs instead of commas, a row with more cells than the header, a value that is not
        a number, NaN or an empty cell in a column that is read, time not strictly
        increasing, samples 1 s or more apart (a time not in seconds), leg rates ten times
        off the lengths' rate of change (mm/s), part of an optional group, absurd values, or a
        unit in the header other than the documented one; the message names line and column.
    ArgumentTypeError
        If ``path`` is not a str or path.
    """
    path = as_path(path, "path")
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:
            return _read_rows(path, csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise RecordingError(f"{path}: cannot read: {exc}") from exc


class CsvColumns:
    """The columns a CSV file is read for (a recording's, a reference's), row by row.

    Filled as floats: one array of doubles per column, never the rows' text (a 10-minute
    recording at 1 kHz, 190 MB of CSV, took 1.3 GB as lists of cells: a hostile review). Each
    column keeps its first bad cell's message, raised in the caller's order once every row
    is read, as ``error_class`` (the file's error class).
    """

    def __init__(
        self,
        path: Path,
        header: list[str],
        names: list[str],
        error_class: type[PlatformFileError] = RecordingError,
    ) -> None:
        # header: the names of every column (`header_names`); names: those read.
        self.path, self.width, self.error_class = path, len(header), error_class
        self.index = {name: header.index(name) for name in names}
        self.values = {name: array("d") for name in names}
        self.error: dict[str, str] = {}
        self.rows = 0

    def take(self, line: int, row: list[str]) -> None:
        """Add one row (line number ``line``) to every column."""
        check_row_lengths(self.path, [row], self.width, first_line=line)
        for name, j in self.index.items():
            cell = row[j] if j < len(row) else ""
            try:
                value = float(cell) if cell.strip() else math.nan
                if "_" in cell:  # float("1_5") is 15: Python's literal, not a CSV number
                    raise ValueError(cell)
            except ValueError:
                value = math.nan
                self.error.setdefault(
                    name, f"{self.path}: line {line}, column {name!r}: not a number: {cell!r}"
                )
            if not math.isfinite(value):
                self.error.setdefault(
                    name, f"{self.path}: line {line}, column {name!r}: missing or not finite"
                )
            self.values[name].append(value)
        self.rows += 1

    def column(self, name: str) -> np.ndarray:
        """Return the column's values; raise its first bad cell's error."""
        if name in self.error:
            raise self.error_class(self.error[name])
        return np.frombuffer(self.values[name], dtype=float).copy()


def _meant(head: list[str], header: list[str], missing: list[str]) -> str:
    """Say which header cell looks meant as the first of ``missing`` columns, if one does.

    ``head`` is the header's cells as written, ``header`` their names (:func:`header_names`).
    """
    for name in missing:
        if name[-1] == "6" and name[:-1] + "0" in header:
            return f" (legs are numbered 1 to 6, not from 0: the file has {name[:-1]}0)"
        pattern = re.compile(rf"(?<![a-z0-9]){re.escape(name)}(?![0-9])")
        for k, (cell, got) in enumerate(zip(head, header, strict=True), start=1):
            if got != name and pattern.search(cell.lower()):
                return (
                    f" (column {k}, {cell.strip()!r}, is not read as {name!r}: name it "
                    f"'{name}' or '{name} [{UNITS[name]}]', the unit in brackets)"
                )
    return ""


def _read_rows(path: Path, rows: Iterator[list[str]]) -> Recording:
    """Read a recording from its CSV rows (``csv.reader``), one row at a time."""
    head = next(rows, None)
    if head is not None and len(head) == 1:
        for sep, name in ((";", "semicolons"), ("\t", "tabs")):
            if sep in head[0]:
                raise RecordingError(
                    f"{path}: line 1: one column whose name holds {name}: the columns must "
                    "be separated by commas (docs/formats.md)"
                )
    header = header_names(path, head or [], UNITS)
    cols = CsvColumns(path, header, [c for c in UNITS if c in header])
    blank: list[int] = []  # blank lines not yet followed by a row: at the end they hold nothing
    for line, row in enumerate(rows, start=2):
        if not any(c.strip() for c in row):
            blank.append(line)
            continue
        for empty in blank:
            cols.take(empty, [])
        blank.clear()
        cols.take(line, row)
    if head is None or cols.rows < 2:
        raise RecordingError(f"{path}: needs a header and at least 2 samples")
    missing = [c for c in ["time", *LEGS, *CURRENTS] if c not in header]
    if missing:
        raise RecordingError(
            f"{path}: line 1: missing column(s): {', '.join(missing)}"
            + _meant(head or [], header, missing)
        )
    for group, what in ((REFS, "the pose reference"), (RATES, "the leg rates")):
        # Part of a group was dropped whole and silently (`ref_phi (deg)`, or leg_rate_0..5:
        # the estimate moved by up to 41 N, exit 0; a hostile review).
        lacking = [c for c in group if c not in header]
        if 0 < len(lacking) < len(group):
            given = [c for c in group if c in header]
            raise RecordingError(
                f"{path}: line 1: {', '.join(given)} without {', '.join(lacking)}: give the six "
                f"columns of {what} or none" + _meant(head or [], header, lacking)
            )
    time = cols.column("time")
    bad = np.nonzero(np.diff(time) <= 0)[0]
    if bad.size:
        n = int(bad[0]) + 3
        raise RecordingError(f"{path}: line {n}, column 'time': must increase strictly")
    median = float(np.median(np.diff(time)))
    if median >= MAX_INTERVAL_S:
        # Time in ms (or us, ns) under a header without a unit: the estimate ran at a period
        # of 20 s and wrote forces of hundreds of N, contact throughout, exit 0 (hostile review).
        raise RecordingError(
            f"{path}: column 'time': samples {median:g} s apart (median interval): time is read "
            "in seconds and drives sample far faster; is the column in ms, us or ns? Convert it "
            "to s (docs/formats.md)"
        )
    legs = np.column_stack([cols.column(c) for c in LEGS])
    currents = np.column_stack([cols.column(c) for c in CURRENTS])
    for arr, names, lo, hi, what in (
        (legs, LEGS, 1e-3, 100.0, "a leg length in (0.001, 100] m"),
        (currents, CURRENTS, -1e4, 1e4, "a current within +-1e4 A"),
    ):
        out = np.argwhere((arr <= lo) | (arr > hi))
        if out.size:
            r, c = out[0]
            raise RecordingError(
                f"{path}: line {r + 2}, column {names[c]!r}: {arr[r, c]} is not {what}"
            )
    reference = None
    if all(c in header for c in REFS):
        # Where given, every sample's (the estimate reads each; a gap would be refused there
        # without its line: a hostile review).
        reference = np.column_stack([cols.column(c) for c in REFS])
    rates = None
    if all(c in header for c in RATES):
        rates = np.column_stack([cols.column(c) for c in RATES])
        _check_rate_units(path, time, legs, rates)
    return Recording(time, legs, currents, reference, rates)


def _check_rate_units(path: Path, time: np.ndarray, legs: np.ndarray, rates: np.ndarray) -> None:
    """Refuse leg rates in another unit than the leg lengths' own rate of change.

    Rates in mm/s under a header without a unit were read as m/s: the estimate wrote forces of
    7 MN, contact throughout, exit 0 (a hostile review). Compared where the legs move (the
    lengths' rms speed above 1 mm/s): a drive's velocity is the lengths' within a few per
    cent, not ten times off. And per leg that moves so, the rate must go with the length's
    change, not against it (a drive whose velocity has the opposite sign to its position:
    the correlation is then about -1, refused below -0.5).
    """
    speed = np.diff(legs, axis=0) / np.diff(time)[:, None]
    moving = float(np.sqrt(np.mean(speed**2)))
    if moving <= 1e-3:
        return
    mid = 0.5 * (rates[1:] + rates[:-1])
    for i in range(6):
        s_i, r_i = speed[:, i], mid[:, i]
        norm = float(np.linalg.norm(s_i) * np.linalg.norm(r_i))
        if not (np.sqrt(np.mean(s_i**2)) > 1e-3 and norm > 0.0):
            continue
        correlation = float(s_i @ r_i) / norm
        if correlation < -0.5:
            raise RecordingError(
                f"{path}: column leg_rate_{i + 1}: runs against the rate of change of "
                f"leg_length_{i + 1} (correlation {correlation:.2f}): the drive's "
                "velocity has the opposite sign to its position? Negate the column, or leave "
                "the leg rates out"
            )
    ratio = float(np.sqrt(np.mean(mid**2))) / moving
    if not 0.1 < ratio < 10.0:
        raise RecordingError(
            f"{path}: columns leg_rate_1..6: {ratio:.3g} times the rate of change of the leg "
            "lengths (rms): they must be in m/s as the lengths are in m and time in s (mm/s? "
            "convert them, or leave them out)"
        )


def write_recording(recording: Recording, path: str | os.PathLike[str]) -> None:
    """Write a recording in the documented format (units in the header).

    Written whole or not at all (:func:`stewart.outputs.write_file`); raises ``OutputError``
    if the path cannot be written.
    """
    _check_type(recording, Recording, "recording")
    cols = [recording.time[:, None], recording.leg_lengths, recording.currents]
    header = ["time [s]", *(f"{c} [m]" for c in LEGS), *(f"{c} [A]" for c in CURRENTS)]
    if recording.reference is not None:
        cols.append(recording.reference)
        header += ["ref_x [m]", "ref_y [m]", "ref_z [m]", "ref_phi [rad]", "ref_theta [rad]"]
        header += ["ref_psi [rad]"]
    if recording.leg_rates is not None:
        cols.append(recording.leg_rates)
        header += [f"{c} [m/s]" for c in RATES]
    write_csv(path, np.hstack(cols), header, digits=12)


@dataclass
class WrenchEstimate:
    """The estimated wrench per sample (base frame, about the platform origin).

    ``adaptation`` is what the online adaptation had learnt by the last sample, as
    ``Controller.adaptation`` gives it: ``coulomb`` (N), ``viscous`` (N s/m), ``offset`` (N),
    ``stribeck`` (N) and ``static_split`` (N), one value per leg, and ``load_mass`` (kg), the
    tared load's inertia along the base axes x, y, z.
    """

    time: np.ndarray
    wrench: np.ndarray
    sigma: np.ndarray
    contact: np.ndarray
    valid: np.ndarray
    gaps: list[int]
    adaptation: dict[str, np.ndarray] = field(default_factory=dict)


def _check_stroke(platform: Platform, recording: Recording) -> None:
    """Refuse a recording whose legs leave the platform's stroke: it is another machine's.

    On another machine's recording (legs 0.60-0.71 m against the reference's 1.2-2.2 m) the
    estimate ran and wrote forces of hundreds of kN with exit 0 (hostile review). A recording
    of the platform itself stays inside its stroke, up to the encoders' resolution.
    """
    lengths = np.asarray(recording.leg_lengths, dtype=float)
    if lengths.size == 0 or not np.isfinite(lengths).any():
        return
    low, high = float(np.nanmin(lengths)), float(np.nanmax(lengths))
    margin = 1e-3 * (platform.max_length - platform.min_length)
    if low < platform.min_length - margin or high > platform.max_length + margin:
        raise InputError(
            f"the recording's leg lengths {low:.4g}-{high:.4g} m leave this platform's stroke "
            f"{platform.min_length:.4g}-{platform.max_length:.4g} m: is it the recording's "
            "platform? (stewart estimate: --platform FILE)"
        )


#: How many times the platform model's own current scale a recording's currents may be
#: (:func:`_check_current_scale`): a load of a hundred times the platform's weight is no
#: machine's, and currents in mA read as A are a thousand times.
CURRENT_SCALE_LIMIT = 100.0


def _check_inputs(platform: Platform, recording: Recording) -> None:
    """Check the arguments of :func:`estimate` and :func:`identify` (types, stroke, currents)."""
    _check_type(recording, Recording, "recording")
    _check_type(platform, Platform, "platform")
    _check_stroke(platform, recording)
    _check_current_scale(platform, recording)


def _check_current_scale(platform: Platform, recording: Recording) -> None:
    """Refuse a recording whose currents are far beyond what this platform's drives draw.

    Currents logged in mA under a header without a unit were read as A: the estimate wrote
    forces of about 2 MN with exit 0 (hostile review 21; nothing else in the file can tell).
    The scale is the core's current model (:meth:`Platform.motor_current`, a calibrated file's
    K_t factors and offsets included): the larger of the currents holding the platform at
    home and the friction's current at 0.1 m/s, rms over the legs. The recording's is the
    median over samples of the rms over the legs.
    """
    currents = np.asarray(recording.currents, dtype=float)
    if currents.size == 0 or not np.isfinite(currents).any():
        return
    level = float(np.nanmedian(np.sqrt(np.nanmean(currents**2, axis=1))))
    zero = np.zeros(6)
    pos, rot = platform.home_position, platform.home_rotation
    hold = platform.motor_current(platform.inverse_dynamics(pos, rot, zero, zero), zero, zero)
    moving = platform.motor_current(zero, np.full(6, 0.1), zero)
    friction = moving - platform.motor_current(zero, zero, zero)
    scale = max(float(np.sqrt(np.mean(hold**2))), float(np.sqrt(np.mean(friction**2))))
    if scale > 0.0 and level > CURRENT_SCALE_LIMIT * scale:
        raise InputError(
            f"the recording's motor currents (median {level:.4g} A rms over the legs) are "
            f"{level / scale:.3g} times what this platform's drives draw to hold it at home or "
            f"to move against friction ({scale:.3g} A): they must be in A (mA? convert them), "
            "and the recording this platform's (stewart estimate: --platform FILE)"
        )


def estimate(
    platform: Platform,
    recording: Recording,
    method: str = "momentum",
    use_leg_rates: bool = True,
    **settings: Any,
) -> WrenchEstimate:
    """Estimate the external wrench over a recording (see ``stewart._core.estimate_wrench``).

    Parameters
    ----------
    platform : Platform
        The platform's (calibrated) model.
    recording : Recording
        The recording.
    method : str
        ``"momentum"``, ``"kalman"`` or ``"paper"``.
    use_leg_rates : bool
        Use the drives' velocities where the recording has them.
    **settings : float, bool or dict
        ``bandwidth``, ``process_noise``, ``force_noise``, ``current_noise_std``,
        ``contact_on``, ``contact_off`` (N; by default half the platform file's force scale
        and half of that, 10 and 5 N on the reference platform: docs/estimation.md, "Defaults
        that follow the machine"), ``contact_filter`` (s, the time constant of the
        low-pass the contact flag looks at; default 0.02), ``noise_sigmas`` (the contact
        levels are at least this many times the rms magnitude of the force estimate's own
        deviation, as in the loop; default the loop's ``estimator.noise_sigmas``, 3; 0: the
        fixed levels only), ``condition_limit``, ``gap_factor``, ``tare_at``,
        ``tare_window``, ``adaptation`` (a dict of any keys of the controller's
        ``estimator.adaptation`` section, read by the same reader: ``lookback``,
        ``static_split``, ``time_constant``, ...; docs/formats.md), ``adapt`` (bool, that
        section's ``enabled``, default true: friction and offsets adapted online while free,
        as in the control loop; docs/estimation.md), ``warmup`` (s, the section's
        ``warmup``, default 0: the recording's first seconds are free of contact, and the
        adaptation learns without freezing then). A setting given both as ``adapt`` or
        ``warmup`` and in ``adaptation`` is refused. Where the recording has the pose
        reference (its ``ref_*`` columns), the adaptation learns, as in the loop, only legs the
        reference's own motion moves: a push on a platform held at one pose is not learnt as
        friction (docs/estimation.md, "Only what the reference commands"). ``current_lag``
        (s, default 0: none): the time constant of the drives' first-order filter on the
        current they report, undone by inverting that filter as in the loop
        (``estimator.current_lag``; docs/estimation.md, "Drives that filter their reported
        current"); at most twice the recording's median interval, and 0 when that is above
        5 ms (else ``ParameterError``).

    Returns
    -------
    WrenchEstimate
        Wrench, uncertainty, contact and validity per sample.
    """
    _check_inputs(platform, recording)
    rates = recording.leg_rates if use_leg_rates else None
    out = estimate_wrench(
        platform,
        recording.time,
        recording.leg_lengths,
        recording.currents,
        method=method,
        leg_rates=rates,
        reference=recording.reference,
        **settings,
    )
    return WrenchEstimate(
        recording.time,
        out["wrench"],
        out["sigma"],
        out["contact"],
        out["valid"],
        out["gaps"],
        out["adaptation"],
    )


def write_estimate(est: WrenchEstimate, path: str | os.PathLike[str]) -> None:
    """Write ``time, fx..mz, contact, valid, sigma_fx..sigma_mz`` with units in the header.

    Written whole or not at all; raises ``OutputError`` if the path cannot be written.
    """
    _check_type(est, WrenchEstimate, "est")
    units = ["N", "N", "N", "N m", "N m", "N m"]
    header = ["time [s]", *(f"{c} [{u}]" for c, u in zip(WRENCH, units, strict=True))]
    header += ["contact [1]", "valid [1]"]
    header += [f"sigma_{c} [{u}]" for c, u in zip(WRENCH, units, strict=True)]
    data = np.column_stack(
        [est.time, est.wrench, est.contact.astype(float), est.valid.astype(float), est.sigma]
    )
    write_csv(path, data, header)


def plot_estimate(est: WrenchEstimate, path: str | os.PathLike[str]) -> None:
    """Plot the estimated forces with one-sigma bands and the contact flag.

    The format follows the suffix (``.png``, ``.pdf``, ``.svg``; others raise
    ``OutputError``); written whole or not at all.
    """
    _check_type(est, WrenchEstimate, "est")
    from stewart.extras import require

    require("matplotlib").use("Agg")
    plt = require("matplotlib.pyplot")

    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for ax, i in zip(axes[:3], range(3), strict=True):
        w, s = est.wrench[:, i], est.sigma[:, i]
        ax.plot(est.time, w, lw=0.7)
        ax.fill_between(est.time, w - s, w + s, alpha=0.3, lw=0)
        ax.set_ylabel(f"{WRENCH[i]} [N]")
    axes[3].step(est.time, est.contact.astype(int), where="post", label="contact")
    axes[3].step(est.time, est.valid.astype(int), where="post", label="valid", ls="--")
    axes[3].set(xlabel="time [s]", ylabel="flag")
    axes[3].legend()
    axes[0].set_title("Estimated external force (one-sigma band)")
    try:
        save_figure(fig, path)
    finally:
        plt.close(fig)


def identify(
    platform: Platform,
    recording: Recording,
    stribeck: float | str | None = None,
    **settings: float,
) -> dict[str, object]:
    """Calibrate a platform from a recording of free motion (see :mod:`stewart.identify`).

    Spans showing contact are found and left out; parameters the recording does not excite
    are held at their nominal values and listed in ``held``.

    Parameters
    ----------
    platform : Platform
        The nominal platform.
    recording : Recording
        The recording.
    stribeck : float or "auto" or None
        Fit each leg's Stribeck friction with this Stribeck velocity (m/s), or the best of a
        grid (``"auto"``); None holds the platform file's (see
        :func:`stewart.identify.identify_arrays`).
    **settings : float
        Passed to :func:`stewart.identify.identify_arrays`.

    Returns
    -------
    dict
        The identified parameters, their standard deviations, the held ones, the spans used and
        rejected, the fit, and ``platform_toml``, the text of the calibrated platform file.
    """
    from stewart.identify import identify_arrays

    _check_inputs(platform, recording)
    return identify_arrays(
        platform,
        recording.time,
        recording.leg_lengths,
        recording.currents,
        stribeck=stribeck,
        **settings,
    )
