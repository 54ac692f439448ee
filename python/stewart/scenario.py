"""Scenario files (TOML): load, change fields, and turn into what the core runs.

A scenario names its platform file (relative to the scenario file), the duration, the
controller period, the plant step, the reference trajectory per axis or a CSV of poses, the
external wrench profile, contact walls, the impedance, the estimator settings, the noise seed
and the mismatch between machine and model. See docs/formats.md for every field.
"""

from __future__ import annotations

import copy
import json
import math
import os
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from stewart._core import ArgumentTypeError, Platform, PlatformFileError, StewartError
from stewart.outputs import as_path
from stewart.platform import load_platform, named_file, shipped_file

_SCENARIOS = Path(__file__).resolve().parent / "scenarios"
_CSV_COLUMNS = ["time", "x", "y", "z", "phi", "theta", "psi"]
_CSV_UNITS = {"time": "s", "x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad"}


class Scenario:
    """A scenario: its fields as a nested dict, and the folder its file paths are relative to.

    Parameters
    ----------
    fields : dict
        The scenario's fields, as in the TOML file.
    base_dir : pathlib.Path
        Folder that relative paths (platform, reference CSV) are resolved against.
    source : str
        Where it came from, for error messages.
    """

    def __init__(self, fields: dict[str, Any], base_dir: Path, source: str = "<scenario>") -> None:
        if not isinstance(fields, dict):
            raise ArgumentTypeError(f"`fields` must be a dict, got {type(fields).__name__}")
        if not isinstance(source, str):
            raise ArgumentTypeError(f"`source` must be a str, got {type(source).__name__}")
        self.fields = fields
        self.base_dir = as_path(base_dir, "base_dir")
        self.source = source

    def copy(self) -> Scenario:
        """Return a deep copy, to change fields without touching this one."""
        return Scenario(copy.deepcopy(self.fields), self.base_dir, self.source)

    def set(self, dotted: str, value: Any) -> Scenario:
        """Set a field by its dotted name (``"impedance.stiffness"``); returns ``self``.

        Parameters
        ----------
        dotted : str
            Dotted path of the field; intermediate tables are created.
        value : Any
            The new value.

        Returns
        -------
        Scenario
            This scenario, for chaining.
        """
        node = self.fields
        parts = _dotted(dotted).split(".")
        for i, p in enumerate(parts[:-1]):
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                where = ".".join(parts[: i + 1])
                raise PlatformFileError(f"{self.source}: `{where}` is not a table")
        node[parts[-1]] = value
        return self

    def get(self, dotted: str, default: Any = None) -> Any:
        """Return a field by its dotted name, or ``default``."""
        node: Any = self.fields
        for p in _dotted(dotted).split("."):
            if not isinstance(node, dict) or p not in node:
                return default
            node = node[p]
        return node

    def platform_path(self) -> Path:
        """Return the platform file's path (default: the reference preset).

        Raises
        ------
        PlatformFileError
            If ``platform`` is not a string, or names no preset.
        """
        name = self._path_field("platform", "reference")
        path = Path(name)
        if not path.suffix:
            from stewart.platform import preset_path

            return preset_path(str(name))
        return path if path.is_absolute() else (self.base_dir / path)

    def reference_csv_path(self) -> Path | None:
        """Return the reference CSV's path, or None when the reference is given per axis.

        Raises
        ------
        PlatformFileError
            If ``reference.csv`` is not a string.
        """
        ref = self.fields.get("reference")
        if not isinstance(ref, dict) or "csv" not in ref:
            return None
        path = Path(self._path_field("reference.csv", ""))
        return path if path.is_absolute() else (self.base_dir / path)

    def files(self) -> list[Path]:
        """Return the files this scenario reads: its own, the platform's, the reference CSV.

        The command line refuses to write onto any of them (:mod:`stewart.outputs`).
        """
        out = [Path(self.source)] if Path(self.source).is_file() else []
        out.append(self.platform_path())
        csv_path = self.reference_csv_path()
        if csv_path is not None:
            out.append(csv_path)
        return out

    def _path_field(self, dotted: str, default: str) -> str:
        """Return a field that names a file: a non-empty string, else PlatformFileError."""
        value = self.get(dotted, default)
        if not isinstance(value, str) or not value:
            raise PlatformFileError(
                f"{self.source}: `{dotted}`: must be a file path (a string), "
                f"got {type(value).__name__} {value!r}"
            )
        return value

    def platform(self) -> Platform:
        """Load the scenario's platform (the controller's nominal model)."""
        return load_platform(self.platform_path())

    def to_json(self, sections: tuple[str, ...] | None = None) -> str:
        """Return the scenario as the core reads it: paths resolved, CSV loaded, JSON text.

        JSON has no infinity: ``inf`` (a TOML value, for "no limit") is passed as the largest
        float, which every limit in the core treats as none. NaN is refused here, naming the
        field, rather than as a JSON syntax error in the core.

        Parameters
        ----------
        sections : tuple of str, optional
            Only these top-level sections (the controller's, say); nothing else is resolved
            or read then.

        Raises
        ------
        PlatformFileError
            If a field is NaN, or the reference CSV cannot be read.
        """
        if sections is not None:
            if isinstance(sections, str | bytes) or not all(
                isinstance(x, str) for x in _iterable(sections, "sections")
            ):
                raise ArgumentTypeError(
                    f"`sections` must be a tuple of str, got {type(sections).__name__}"
                )
            part = {k: v for k, v in self.fields.items() if k in sections}
            return json.dumps(_finite(part, "", self.source))
        fields = copy.deepcopy(self.fields)
        fields["platform"] = str(self.platform_path())
        ref = fields.get("reference", {})
        csv_path = self.reference_csv_path()
        if csv_path is not None:
            ref.pop("csv")
            ref["samples"] = read_reference_csv(csv_path).tolist()
        return json.dumps(_finite(fields, "", self.source))


def _iterable(value: object, name: str) -> list[object]:
    """``value`` as a list, or ArgumentTypeError naming ``name``."""
    if not isinstance(value, Iterable):
        raise ArgumentTypeError(f"`{name}` must be a sequence, got {type(value).__name__}")
    return list(value)


def _dotted(dotted: object) -> str:
    """Return a dotted field name, or raise ArgumentTypeError."""
    if not isinstance(dotted, str):
        raise ArgumentTypeError(f"`dotted` must be a str, got {type(dotted).__name__}")
    return dotted


def _finite(node: Any, path: str, source: str) -> Any:
    """``node`` with infinities as the largest float; NaN refused with its dotted path."""
    if isinstance(node, np.ndarray | np.generic):
        node = node.tolist()
    if isinstance(node, dict):
        return {k: _finite(v, f"{path}.{k}" if path else str(k), source) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_finite(v, f"{path}[{i}]", source) for i, v in enumerate(node)]
    if isinstance(node, float):
        if math.isnan(node):
            raise PlatformFileError(f"{source}: `{path}`: NaN is not a value")
        if math.isinf(node):
            return math.copysign(sys.float_info.max, node)
    if node is not None and not isinstance(node, str | int | float):
        raise PlatformFileError(
            f"{source}: `{path}`: a {type(node).__name__} is not a value a scenario takes"
        )
    return node


def read_reference_csv(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a reference trajectory CSV with columns time, x, y, z, phi, theta, psi.

    The header names the columns (units in brackets are allowed, and must be the SI ones:
    ``time [s]``, ``x [m]``, ``phi [rad]``); ZXZ angles. Returns an (n, 7) array.

    Raises
    ------
    PlatformFileError
        If the file cannot be read, a column is missing, a unit is not the column's, or a value
        is not a number.
    """
    path = as_path(path, "path")
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise PlatformFileError(f"{path}: cannot read: {exc}") from exc
    if not lines:
        raise PlatformFileError(f"{path}: empty reference CSV")
    from stewart.recording import header_names

    header = header_names(path, lines[0].split(","), _CSV_UNITS)
    missing = [c for c in _CSV_COLUMNS if c not in header]
    if missing:
        raise PlatformFileError(f"{path}: line 1: missing column(s) {', '.join(missing)}")
    index = [header.index(c) for c in _CSV_COLUMNS]
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        try:
            rows.append([float(cells[i]) for i in index])
        except (ValueError, IndexError) as exc:
            raise PlatformFileError(f"{path}: line {n}: {exc}") from None
    return np.asarray(rows, dtype=float).reshape(-1, 7)


def scenario_path(name: str) -> Path:
    """Return the path of a shipped scenario (``"paper"``, ``"paper-1khz"``, ``"push"``)."""
    return shipped_file(_SCENARIOS, name, "scenario")


def scenario_file(source: str | os.PathLike[str]) -> Path:
    """Return the file a scenario source names (see :func:`stewart.platform.named_file`)."""
    return named_file(source, _SCENARIOS, "scenario")


def load_scenario(source: str | os.PathLike[str]) -> Scenario:
    """Load a scenario file (TOML), or a shipped scenario by name.

    Parameters
    ----------
    source : str or os.PathLike
        Path of the file, or the name of a shipped scenario (``"paper"``).

    Returns
    -------
    Scenario
        The scenario; its fields are checked when it runs (errors name the field).

    Raises
    ------
    PlatformFileError
        If the file cannot be read or is not valid TOML.
    ArgumentTypeError
        If ``source`` is not a str or path.
    """
    path = scenario_file(source)
    try:
        fields = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise PlatformFileError(f"{path}: cannot read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise PlatformFileError(f"{path}: {exc}") from None
    return Scenario(fields, path.resolve().parent, str(path))


def describe_error(scenario: Scenario, exc: StewartError) -> StewartError:
    """Return the same kind of error with the scenario's file name in front."""
    return type(exc)(f"{scenario.source}: {exc}")
