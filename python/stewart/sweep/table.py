"""A sweep's results as a table: one row per run, written as CSV or Parquet; logs as Parquet.

Units are in the column names' suffixes (``_m``, ``_s``, ``_n``); Parquet also carries each
column's unit in its field metadata (``unit``). Parquet needs the extra ``parquet``
(``pip install 'stewart[parquet]'``: pyarrow).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import simulation_log_columns
from stewart.extras import require
from stewart.simulate import column_unit
from stewart.sweep.runs import RunSummary

#: The summary figures of a row, after the point's values and ``ok``: name, unit, where in
#: the summary (first push for the push figures).
FIGURES = (
    ("x_deviation_m", "m", "x deviation from the reference at the end of the first push"),
    ("x_expected_m", "m", "the admittance's own response there"),
    ("x_deviation_error_m", "m", "their difference"),
    ("x_settling_s", "s", "settling of x after the release: within 2 % of the peak (>= 1 mm)"),
    ("fx_rms_error_n", "N", "RMS error of the fx estimate during contact"),
    ("false_contact_fraction", "1", "fraction of the samples outside contact flagged contact"),
    ("final_state", "", "the supervisor's last state"),
    ("error", "", "why the run failed (empty if it completed)"),
    ("fz_rms_error_n", "N", "RMS error of the fz estimate during contact"),
    ("fx_bias_n", "N", "mean error of the fx estimate during contact"),
    ("x_final_deviation_m", "m", "x deviation from the reference at the end of the run"),
    ("z_final_deviation_m", "m", "z deviation from the reference at the end of the run"),
    ("x_servo_rms_m", "m", "RMS of x true - commanded (compliant) pose outside contact"),
    ("min_leg_length_m", "m", "shortest leg length of the run"),
    ("max_leg_length_m", "m", "longest leg length of the run"),
    ("limit_reached", "", "a leg reached its stroke's end"),
    ("samples", "1", "controller samples logged"),
)


def table(points: list[dict[str, Any]], runs: list[RunSummary]) -> list[dict[str, Any]]:
    """One flat row per run: the point's values, ``ok``, and the figures of :data:`FIGURES`.

    A figure a run does not have (no push, no contact, a failed run) is NaN; a failed run's
    ``limit_reached`` is None.
    """
    rows = []
    for point, run in zip(points, runs, strict=True):
        row: dict[str, Any] = dict(point)
        row["ok"] = run.ok
        s = run.summary
        push = (s.get("pushes") or [{}])[0]
        dev, exp = push.get("x_deviation_m", math.nan), push.get("x_expected_m", math.nan)
        est = s.get("estimate_during_contact", {})
        outside = s.get("outside_contact", {})
        back = s.get("return", {})
        legs = s.get("legs", {})
        row["x_deviation_m"] = dev
        row["x_expected_m"] = exp
        row["x_deviation_error_m"] = dev - exp
        row["x_settling_s"] = push.get("x_settling_s", math.nan)
        row["fx_rms_error_n"] = est.get("fx_rms_n", math.nan)
        row["false_contact_fraction"] = outside.get("false_contact_fraction", math.nan)
        row["final_state"] = run.events[-1][2] if run.events else ("error" if run.error else "")
        row["error"] = run.error or ""
        row["fz_rms_error_n"] = est.get("fz_rms_n", math.nan)
        row["fx_bias_n"] = est.get("fx_bias_n", math.nan)
        row["x_final_deviation_m"] = back.get("x_final_deviation_m", math.nan)
        row["z_final_deviation_m"] = back.get("z_final_deviation_m", math.nan)
        row["x_servo_rms_m"] = outside.get("servo_tracking_rms_m", {}).get("x", math.nan)
        row["min_leg_length_m"] = legs.get("min_length_m", math.nan)
        row["max_leg_length_m"] = legs.get("max_length_m", math.nan)
        # A yes or no a failed run has no answer to: None, empty in the CSV and null in
        # Parquet (a failed run's False read as "no leg reached its end").
        row["limit_reached"] = legs.get("limit_reached")
        row["samples"] = s.get("samples", 0)
        rows.append(
            {k: (math.nan if v is None and k != "limit_reached" else v) for k, v in row.items()}
        )
    return rows


def write_table(rows: list[dict[str, Any]], path: str | os.PathLike[str]) -> None:
    """Write the rows as CSV, units in the column names' suffixes.

    ``path`` is a str or a path, as :func:`write_parquet` takes (a str raised AttributeError).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = _keys(rows)
    lines = [",".join(keys)]
    for r in rows:
        lines.append(",".join(_cell(r.get(k, "")) for k in keys))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _keys(rows: list[dict[str, Any]]) -> list[str]:
    """Every column of the rows, in first-seen order (overrides may set different fields)."""
    keys: dict[str, None] = {}
    for r in rows:
        keys.update(dict.fromkeys(r))
    return list(keys)


def _cell(v: Any) -> str:
    # Every float as it is (the shortest text that reads back to it): at six digits an LHS
    # point's 1.076567450534129 became 1.07657 and its row no longer gave its run.
    if isinstance(v, float):
        return repr(v)
    if v is None:
        return ""
    text = json.dumps(v) if isinstance(v, (list, dict)) else str(v)
    return '"' + text.replace('"', '""') + '"' if ("," in text or '"' in text) else text


_ROT = " (rotations: {})"
#: The unit of each scenario field a sweep's point may set, as docs/formats.md lists them
#: ("" where it lists none: a count, a factor, a name; "1" for its "-"); six-axis values
#: give the translations' unit, then the rotations'.
POINT_UNITS = {
    "duration": "s",
    "controller.period": "s",
    "controller.leg_margin": "m",
    "controller.workspace_min": "m",
    "controller.workspace_max": "m",
    "controller.max_tilt": "rad",
    "plant.step": "s",
    "plant.body_step": "s",
    "plant.drive.position_gain": "1/s",
    "plant.drive.velocity_gain": "A s/m",
    "plant.drive.velocity_integral_gain": "A/m",
    "plant.drive.current_bandwidth_hz": "Hz",
    "plant.drive.current_limit": "A",
    "plant.drive.voltage_limit": "V",
    "plant.drive.velocity_filter": "s",
    "plant.drive.current_filter": "s",
    "impedance.mass": "kg" + _ROT.format("kg m^2"),
    "impedance.damping": "N s/m" + _ROT.format("N m s/rad"),
    "impedance.stiffness": "N/m" + _ROT.format("N m/rad"),
    "impedance.natural_frequency": "rad/s",
    "impedance.damping_ratio": "1",
    "impedance.wrench_desired": "N" + _ROT.format("N m"),
    "impedance.center": "m",
    "estimator.current_process_noise": "A^2/s",
    "estimator.current_measurement_noise": "A^2",
    "estimator.contact_threshold": "N",
    "estimator.bandwidth": "rad/s",
    "estimator.force_noise": "N^2/s",
    "estimator.contact_filter": "s",
    "estimator.start_tare": "s",
    "estimator.wrench_deadband": "N" + _ROT.format("N m"),
    "estimator.gate_join": "1",
    "estimator.gate_close_fraction": "1",
    "estimator.gate_time_constant": "s",
    "estimator.noise_sigmas": "1",
    "estimator.velocity_lag": "s",
    "estimator.current_lag": "s",
    "estimator.adaptation.time_constant": "s",
    "estimator.adaptation.prior": "s",
    "estimator.adaptation.reference_speed": "m/s",
    "estimator.adaptation.min_speed": "m/s",
    "estimator.adaptation.settle": "s",
    "estimator.adaptation.freeze_force": "N",
    "estimator.adaptation.freeze_moment": "N m",
    "estimator.adaptation.lookback": "s",
    "estimator.adaptation.warmup": "s",
    "estimator.adaptation.max_coulomb": "N",
    "estimator.adaptation.max_viscous": "N s/m",
    "estimator.adaptation.max_offset": "N",
    "mismatch.payload_mass": "kg",
    "mismatch.stribeck_velocity": "m/s",
    "mismatch.current_offset": "A",
    "supervisor.velocity_limit": "m/s",
    "supervisor.acceleration_limit": "m/s^2",
    "supervisor.jerk_limit": "m/s^3",
    "supervisor.contact_force_limit": "N",
    "supervisor.wrench_limit": "N" + _ROT.format("N m"),
    "supervisor.emergency_deceleration": "m/s^2",
    "supervisor.measurement_acceleration_limit": "m/s^2",
    "supervisor.stop_time": "s",
    **{f"reference.{a}": "m" for a in ("x", "y", "z")},
    **{f"reference.{a}": "rad" for a in ("phi", "theta", "psi")},
    **{f"reference.{a}.{k}": "m" for a in "xyz" for k in ("value", "offset", "amplitude")},
    **{
        f"reference.{a}.{k}": "rad"
        for a in ("phi", "theta", "psi")
        for k in ("value", "offset", "amplitude")
    },
    **{f"reference.{a}.frequency_hz": "Hz" for a in ("x", "y", "z", "phi", "theta", "psi")},
    **{f"reference.{a}.phase": "rad" for a in ("x", "y", "z", "phi", "theta", "psi")},
}


def _unit(name: str) -> str:
    """Return a table column's unit: a figure's, a point field's (docs/formats.md), or ""."""
    for key, unit, _ in FIGURES:
        if key == name:
            return unit
    return POINT_UNITS.get(name, "")


_YES_NO = ("ok", "limit_reached")
"""The table's yes-or-no columns (a failed run's ``limit_reached`` is None)."""


def write_parquet(
    rows: list[dict[str, Any]], path: str | os.PathLike[str], runs: list[int] | None = None
) -> None:
    """Write the rows as one Parquet file, a column's unit in its field metadata ``unit``.

    The column ``run`` is each row's run index in the sweep: ``runs`` (an interrupted sweep's
    completed runs), by default ``0, 1, ...``.

    A column of mixed or nested values (an override that sets a list, say) is written as its
    values' JSON text.

    Raises
    ------
    MissingDependencyError
        If pyarrow is not installed.
    """
    pa = require("pyarrow", "parquet")
    pq = require("pyarrow.parquet", "parquet")
    arrays, fields = [], []
    if runs is None:
        runs = list(range(len(rows)))
    elif len(runs) != len(rows):
        raise ValueError(f"write_parquet: {len(runs)} run indices for {len(rows)} rows")
    for name in ["run", *_keys(rows)]:
        values = runs if name == "run" else [r.get(name) for r in rows]
        try:
            array = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            array = pa.array([None if v is None else json.dumps(v) for v in values], pa.string())
        if pa.types.is_null(array.type):
            # Every value missing: a yes-or-no column stays one (a sweep whose runs all failed
            # wrote limit_reached as strings, and its table no longer read with another's).
            array = array.cast(pa.bool_() if name in _YES_NO else pa.string())
        arrays.append(array)
        fields.append(pa.field(name, array.type, metadata={"unit": _unit(name)}))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), path)


class LogWriter:
    """Every run's log into one Parquet file, a row group per run, as the runs finish.

    Columns: ``run`` (the run's index in the sweep) and the log's columns
    (:func:`stewart._core.simulation_log_columns`, docs/formats.md), units in metadata.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Raises
    ------
    MissingDependencyError
        If pyarrow is not installed.
    """

    def __init__(self, path: Path) -> None:
        self._pa = require("pyarrow", "parquet")
        pq = require("pyarrow.parquet", "parquet")
        self.columns = simulation_log_columns()
        fields = [self._pa.field("run", self._pa.int32(), metadata={"unit": ""})]
        fields += [
            self._pa.field(c, self._pa.float64(), metadata={"unit": column_unit(c)})
            for c in self.columns
        ]
        self._schema = self._pa.schema(fields)
        self._writer = pq.ParquetWriter(path, self._schema, compression="zstd")

    def write(self, run: int, log: np.ndarray) -> None:
        """Append one run's log (rows x the log's columns)."""
        pa = self._pa
        arrays = [pa.array(np.full(log.shape[0], run, dtype=np.int32))]
        arrays += [pa.array(np.ascontiguousarray(log[:, j])) for j in range(log.shape[1])]
        self._writer.write_table(pa.Table.from_arrays(arrays, schema=self._schema))

    def close(self) -> None:
        """Finish the file (its footer)."""
        self._writer.close()
