"""Scenario files (TOML): load, change fields, and turn into what the core runs.

A scenario names its platform file (relative to the scenario file), the duration, the
controller period, the plant step, the reference trajectory per axis or a CSV of poses, the
external wrench profile, contact walls, the impedance, the estimator settings, the noise seed
and the mismatch between machine and model. See docs/formats.md for every field.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import re
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from stewart._core import (
    ArgumentTypeError,
    ParameterError,
    Platform,
    PlatformFileError,
    StewartError,
)
from stewart.outputs import as_path, read_text
from stewart.platform import load_platform, named_file, shipped_file

_SCENARIOS = Path(__file__).resolve().parent / "scenarios"
_CSV_COLUMNS = ["time", "x", "y", "z", "phi", "theta", "psi"]
_CSV_UNITS = {"time": "s", "x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad"}


class ScenarioError(ParameterError):
    """A scenario file is malformed: TOML syntax, a field of the wrong type or shape, a value.

    The message names the scenario file and the field's dotted path as written in it. A
    :class:`stewart.ParameterError` (not a :class:`stewart.PlatformFileError`: a scenario is
    not a platform file); the platform file a scenario names raises its own errors.
    """


_AXES = ("x", "y", "z", "phi", "theta", "psi")
_U32 = 2**32 - 1
_I64 = 2**63 - 1
FIELD_SHAPES: dict[str, tuple[str, int, int]] = {
    **{
        f: ("numbers", 6, 6)
        for f in (
            *(f"impedance.{k}" for k in ("mass", "damping", "stiffness", "wrench_desired")),
            "estimator.wrench_deadband",
            "supervisor.wrench_limit",
            "mismatch.current_offset",
            "wrench[].value",
            "reference.moves[].to",
        )
    },
    **{
        f: ("numbers", 3, 3)
        for f in (
            "controller.workspace_min",
            "controller.workspace_max",
            "impedance.center",
            "wrench[].point",
            *(f"walls[].{k}" for k in ("point", "normal", "tool_point")),
        )
    },
    **{f"reference.{a}.points": ("pairs", 2, 2) for a in _AXES},
    **{
        f"reference.{a}.{k}": ("number", 0, 0)
        for a in _AXES
        for k in ("value", "offset", "amplitude", "frequency_hz", "phase")
    },
    "impedance.selected_axes": ("bools", 6, 6),
    "plant.seed": ("integer", 0, _I64),
    "supervisor.max_consecutive_faults": ("integer", 0, _U32),
    "supervisor.watchdog_periods": ("periods", 1, _U32),
    "faults[].leg": ("integer", 1, 6),
    "reference.moves[].start": ("time", 0, 0),
    "reference.moves[].duration": ("time", 0, 0),
    "faults[].at": ("time", 0, 0),
    "faults[].start": ("time", 0, 0),
    "faults[].end": ("time", 0, 0),
}
"""The shape of each scenario field whose type or length is checked before the core reads it.

``("numbers", n, n)``: an array of ``n`` numbers (the core would read a longer one as a JSON
syntax error); ``("bools", n, n)``: an array of ``n`` booleans; ``("pairs", 2, 2)``: an array
of ``[t, v]`` pairs; ``("number", 0, 0)``: a number; ``("integer", lo, hi)``: a TOML integer
in ``[lo, hi]``; ``("periods", 1, hi)``: a whole number of periods in ``[1, hi]``, written as
an integer or a float (``3.0``), not ``2.5``; ``("time", 0, 0)``: a time, s, a number
``>= 0``. Paths with ``[]`` apply to every table of an array of tables (``[[faults]]``). Every
other field is checked by the core, whose messages are mapped back to the field as written
(:func:`describe_error`).
"""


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
                raise ScenarioError(f"{self.source}: `{where}` is not a table")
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
        ScenarioError
            If ``platform`` is not a string.
        PlatformFileError
            If it names no preset.
        """
        return self._platform_file("platform", "reference")

    def plant_platform_path(self) -> Path | None:
        """Return the machine's own platform file (``plant.platform``), or None.

        With it the simulated machine is built from that file (the ``[mismatch]`` applied on
        top) while the controller runs on :meth:`platform_path`: a calibrated file against
        the machine it was fitted on, or a machine whose geometry is not the file's. Resolved
        as ``platform`` is: relative to the scenario's folder, or a preset's name.

        Raises
        ------
        ScenarioError
            If ``plant.platform`` is not a string.
        PlatformFileError
            If it names no preset.
        """
        if self.get("plant.platform") is None:
            return None
        return self._platform_file("plant.platform", "")

    def _platform_file(self, dotted: str, default: str) -> Path:
        """Resolve a field that names a platform file or a preset."""
        name = self._path_field(dotted, default)
        path = Path(name)
        if not path.suffix:
            from stewart.platform import preset_path

            return preset_path(str(name))
        return path if path.is_absolute() else (self.base_dir / path)

    def reference_csv_path(self) -> Path | None:
        """Return the reference CSV's path, or None when the reference is given per axis.

        Raises
        ------
        ScenarioError
            If ``reference.csv`` is not a string.
        """
        ref = self.fields.get("reference")
        if not isinstance(ref, dict) or "csv" not in ref:
            return None
        path = Path(self._path_field("reference.csv", ""))
        return path if path.is_absolute() else (self.base_dir / path)

    def files(self) -> list[Path]:
        """Return the files this scenario reads: its own, the platforms', the reference CSV.

        The platforms: the controller's and, if ``plant.platform`` names one, the machine's.
        The command line refuses to write onto any of them (:mod:`stewart.outputs`).
        """
        out = [Path(self.source)] if Path(self.source).is_file() else []
        out.append(self.platform_path())
        machine = self.plant_platform_path()
        if machine is not None:
            out.append(machine)
        csv_path = self.reference_csv_path()
        if csv_path is not None:
            out.append(csv_path)
        return out

    def _path_field(self, dotted: str, default: str) -> str:
        """Return a field that names a file: a non-empty string, else ScenarioError."""
        value = self.get(dotted, default)
        if not isinstance(value, str) or not value:
            raise ScenarioError(
                f"{self.source}: `{dotted}`: must be a file path (a string), "
                f"got {type(value).__name__} {value!r}"
            )
        return value

    def platform(self) -> Platform:
        """Load the scenario's platform (the controller's nominal model)."""
        return load_platform(self.platform_path())

    def plant_platform(self) -> Platform | None:
        """Load the machine's own platform file (``plant.platform``), or None if not named."""
        path = self.plant_platform_path()
        return None if path is None else load_platform(path)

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
        ScenarioError
            If a field is NaN, an integer out of TOML's 64-bit range, or of another type or
            shape than :data:`FIELD_SHAPES` gives it.
        PlatformFileError
            If the reference CSV cannot be read.
        """
        if sections is not None:
            if isinstance(sections, str | bytes) or not all(
                isinstance(x, str) for x in _iterable(sections, "sections")
            ):
                raise ArgumentTypeError(
                    f"`sections` must be a tuple of str, got {type(sections).__name__}"
                )
            part = {k: v for k, v in self.fields.items() if k in sections}
            check_fields(part, self.source)
            return json.dumps(_finite(part, "", self.source))
        check_fields(self.fields, self.source)
        fields = copy.deepcopy(self.fields)
        fields["platform"] = str(self.platform_path())
        machine = self.plant_platform_path()
        if machine is not None:
            fields["plant"]["platform"] = str(machine)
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
            raise ScenarioError(f"{source}: `{path}`: NaN is not a value")
        if math.isinf(node):
            return math.copysign(sys.float_info.max, node)
    if node is not None and not isinstance(node, str | int | float):
        raise ScenarioError(
            f"{source}: `{path}`: a {type(node).__name__} is not a value a scenario takes"
        )
    return node


def read_reference_csv(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a reference trajectory CSV with columns time, x, y, z, phi, theta, psi.

    The header names the columns (units in brackets are allowed, and must be the SI ones:
    ``time [s]``, ``x [m]``, ``phi [rad]``); ZXZ angles; a UTF-8 byte order mark before it is
    allowed. Returns an (n, 7) array.

    Raises
    ------
    PlatformFileError
        If the file cannot be read, a column is missing or named twice, a unit is not the
        column's, a row has more cells than the header, or a value is not a number.
    """
    path = as_path(path, "path")
    from stewart.recording import CsvColumns, header_names

    try:
        with path.open(newline="", encoding="utf-8-sig") as f:
            rows = csv.reader(f)
            head = next(rows, None)
            if head is None:
                raise PlatformFileError(f"{path}: empty reference CSV")
            header = header_names(path, head, _CSV_UNITS)
            # The cells are read as a recording's are: quoted fields, and strict numbers
            # (`float("1_5")` is 15, a NaN is refused by line and column).
            cols = CsvColumns(
                path, header, [c for c in _CSV_COLUMNS if c in header], PlatformFileError
            )
            for line, row in enumerate(rows, start=2):
                if any(c.strip() for c in row):
                    cols.take(line, row)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise PlatformFileError(f"{path}: cannot read: {exc}") from exc
    missing = [c for c in _CSV_COLUMNS if c not in header]
    if missing:
        raise PlatformFileError(f"{path}: line 1: missing column(s) {', '.join(missing)}")
    return np.column_stack([cols.column(c) for c in _CSV_COLUMNS]).reshape(-1, 7)


def scenario_path(name: str) -> Path:
    """Return the path of a shipped scenario (``"paper"``, ``"push"``, ...: ``scenarios/``)."""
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
    ScenarioError
        If the file cannot be read or is not valid TOML.
    PlatformFileError
        If ``source`` is a name without a suffix that is neither a file nor shipped.
    ArgumentTypeError
        If ``source`` is not a str or path.
    """
    path = scenario_file(source)
    text = read_text(path, ScenarioError)
    try:
        fields = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    return Scenario(fields, path.resolve().parent, str(path))


_CORE_FILE_ERROR = re.compile(
    r"^(?:[a-z ]+: )?(?:platform file|controller config|scenario(?: \d+)?): `(?P<field>[^`]*)`: "
    r"(?P<message>.*?)"
    r"(?: at line \d+ column \d+)?$",
    re.DOTALL,
)
_CORE_PARAMETER_ERROR = re.compile(
    r"^(?:scenario(?: \d+)?: |controller config: (?=invalid parameter))"
)
_SERDE_TYPES = {
    "f64": "a number",
    "u64": "a whole number >= 0",
    "u32": "a whole number >= 0",
    "usize": "a whole number >= 0",
    "a boolean": "true or false",
    "a string": "a string",
}


def _core_message(field: str, message: str) -> str:
    """Return the core's reading error (serde's words) in the scenario's, for ``field``."""
    m = re.fullmatch(r"invalid type: (?P<got>.+), expected (?P<want>.+)", message, re.DOTALL)
    if m:
        want = m["want"]
        n = re.fullmatch(r"an array of length (\d+)", want)
        want = f"an array of {n[1]} numbers" if n else _SERDE_TYPES.get(want, want)
        return f"`{field}` must be {want}, got {m['got']}"
    m = re.fullmatch(r"invalid length (?P<got>\d+), expected (?P<want>.+)", message, re.DOTALL)
    if m:
        n = re.search(r"\d+", m["want"])
        want = f"{n[0]} values" if n else m["want"]
        return f"`{field}` must have {want}, got {m['got']}"
    if message.startswith("trailing characters"):
        return f"`{field}` has more values than it takes"
    if message.startswith("invalid value: integer"):
        return f"`{field}`: {message.removeprefix('invalid value: ')}"
    # The scenario's top level (a section missing) has no field to name: "``: missing field".
    return f"`{field}`: {message}" if field else message


def describe_error(scenario: Scenario, exc: StewartError) -> StewartError:
    """Return the core's error about a scenario as the scenario's: its file and field named.

    The core reads the scenario as JSON (:meth:`Scenario.to_json`) and names a field of the
    wrong type as a platform file's, with a position in that JSON. This gives a
    :class:`ScenarioError` naming the scenario file and the field's dotted path as written,
    the position left out, and what was expected; a rule a value breaks (ParameterError) is a
    ScenarioError too. Other errors keep their class, the file name put in front.

    Parameters
    ----------
    scenario : Scenario
        The scenario the core read.
    exc : StewartError
        The core's error.

    Returns
    -------
    StewartError
        The error to raise.
    """
    if isinstance(exc, ScenarioError):
        return exc  # raised here, in Python: the file is named already
    text = " ".join(str(exc).split())
    m = _CORE_FILE_ERROR.match(text)
    if isinstance(exc, ParameterError) and m:
        return ScenarioError(f"{scenario.source}: {_core_message(m['field'], m['message'])}")
    if isinstance(exc, ParameterError):
        return ScenarioError(f"{scenario.source}: {_CORE_PARAMETER_ERROR.sub('', text)}")
    return type(exc)(f"{scenario.source}: {text}")


def _at(node: Any, parts: list[str], path: str) -> Iterable[tuple[str, Any]]:
    """Yield the values a :data:`FIELD_SHAPES` path names in ``node``, with dotted paths."""
    if not parts:
        yield path, node
        return
    head, rest = parts[0], parts[1:]
    many = head.endswith("[]")
    key = head.removesuffix("[]")
    if not isinstance(node, dict) or key not in node:
        return
    value = node[key]
    where = f"{path}.{key}" if path else key
    if not many:
        yield from _at(value, rest, where)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _at(item, rest, f"{where}[{i}]")


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _kind(value: object) -> str:
    return f"{type(value).__name__} {value!r}"


def _check_shape(where: str, value: Any, kind: str, lo: int, hi: int) -> str | None:
    """Return the problem with one field's value (:data:`FIELD_SHAPES`), or None."""
    if kind in ("numbers", "pairs"):
        if not isinstance(value, list | tuple):
            item = f"{lo} numbers" if kind == "numbers" else "[t, v] pairs"
            return f"`{where}` must be an array of {item}, got {_kind(value)}"
        if kind == "numbers" and len(value) != lo:
            return f"`{where}` must have {lo} values, got {len(value)}"
        for i, v in enumerate(value):
            if kind == "pairs":
                problem = _check_shape(f"{where}[{i}]", v, "numbers", lo, hi)
                if problem:
                    return problem
            elif not _is_number(v):
                return f"`{where}[{i}]` must be a number, got {_kind(v)}"
        return None
    if kind == "bools":
        if not isinstance(value, list | tuple) or len(value) != lo:
            return f"`{where}` must be an array of {lo} booleans, got {_kind(value)}"
        for i, v in enumerate(value):
            if not isinstance(v, bool):
                return f"`{where}[{i}]` must be true or false, got {_kind(v)}"
        return None
    if kind == "number":
        return None if _is_number(value) else f"`{where}` must be a number, got {_kind(value)}"
    if kind in ("integer", "periods"):
        what = "a whole number of periods" if kind == "periods" else "an integer"
        whole = isinstance(value, int) and not isinstance(value, bool)
        if kind == "periods" and isinstance(value, float):
            whole = math.isfinite(value) and value.is_integer()
        if not whole:
            return f"`{where}` must be {what}, got {_kind(value)}"
        if not lo <= value <= hi:
            return f"`{where}` must be {what} in [{lo}, {hi}], got {value!r}"
        return None
    if not _is_number(value) or not value >= 0:  # "time"
        return f"`{where}` must be a time >= 0 s, got {_kind(value)}"
    return None


def _plain(node: Any) -> Any:
    """Return ``node`` with numpy arrays and scalars as Python lists and numbers."""
    if isinstance(node, np.ndarray | np.generic):
        return node.tolist()
    if isinstance(node, dict):
        return {k: _plain(v) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_plain(v) for v in node]
    return node


def _check_integers(node: Any, path: str, source: str) -> None:
    """Refuse an integer beyond TOML's 64-bit range anywhere (the core would read a float)."""
    if isinstance(node, dict):
        for k, v in node.items():
            _check_integers(v, f"{path}.{k}" if path else str(k), source)
    elif isinstance(node, list | tuple):
        for i, v in enumerate(node):
            _check_integers(v, f"{path}[{i}]", source)
    elif isinstance(node, int) and not isinstance(node, bool) and not -_I64 - 1 <= node <= _I64:
        raise ScenarioError(
            f"{source}: `{path}`: {node} is out of range (integers are 64-bit, as in TOML)"
        )


def check_fields(fields: dict[str, Any], source: str = "<scenario>") -> None:
    """Check the types and shapes of a scenario's fields that the core cannot report well.

    Every field of :data:`FIELD_SHAPES` present in ``fields``, and every integer (64-bit, as
    in TOML). The rest is checked by the core when the scenario runs.

    Parameters
    ----------
    fields : dict
        The scenario's fields, as in the TOML file.
    source : str
        The scenario file, for the message.

    Raises
    ------
    ScenarioError
        Naming the file and the field's dotted path, what it must be and what it is.
    """
    fields = _plain(fields)
    _check_integers(fields, "", source)
    for pattern, (kind, lo, hi) in FIELD_SHAPES.items():
        for where, value in _at(fields, pattern.split("."), ""):
            problem = _check_shape(where, value, kind, lo, hi)
            if problem:
                raise ScenarioError(f"{source}: {problem}")
