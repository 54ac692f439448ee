"""Machine files (TOML): the platform, the CANopen bus, the six drives and the controller.

A machine file says what a real machine is made of, so that ``stewart machine`` can bring it
up (docs/machine.md has every field). Its ``[controller]``, ``[impedance]``, ``[estimator]``
and ``[supervisor]`` sections are a scenario's (:mod:`stewart.controller` reads them, errors
naming the machine file and the field); a scenario run on the machine lays its own sections
over them, field by field. Its ``[limits]`` (the platform file's keys) are the machine's own
limit layer, between the platform file's hard limits and a scenario's or session's
(docs/workspace.md): the controller holds the compliant pose to them, ``stewart check-move
--machine`` checks moves against them, a refusal names the machine file.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomllib

from stewart._core import Cia402Master, ParameterError, Platform
from stewart.controller import SECTIONS
from stewart.outputs import as_path, read_text
from stewart.platform import load_platform
from stewart.scenario import Scenario

#: The keys of a ``[limits]`` table (the platform file's, docs/workspace.md): their units.
LIMITS: dict[str, str] = {
    "base_joint_max_angle": "rad",
    "platform_joint_max_angle": "rad",
    "leg_min_distance": "m",
    "max_leg_speed": "m/s",
    "max_leg_force": "N",
    "max_condition": "",
}

#: Every key a machine file may hold, by table (None: any key, checked where it is read).
#: The longest cycle a machine file may ask for, s: the drive layer's bound (MasterParams),
#: refused here too so that the message names the machine file.
MAX_PERIOD_S: float = Cia402Master.MAX_PERIOD

FIELDS: dict[str, frozenset[str] | None] = {
    "": frozenset(
        {"description", "platform", "period", "bus", "drives", "sim", "limits", *SECTIONS}
    ),
    "limits": frozenset(LIMITS),
    "bus": frozenset({"interface", "channel", "bitrate", "sdo_timeout", "receive_window"}),
    "drives": frozenset(
        {
            "node_ids",
            "offsets",
            "rated_current",
            "following_error_limit",
            "max_missed_cycles",
            "enable_timeout",
            "max_step",
            "watchdog_periods",
            "standstill_velocity",
            "quick_stop_timeout",
        }
    ),
    "sim": frozenset({"channel", "seed", "receive_window"}),
}


class MachineFileError(ParameterError):
    """A machine file is unreadable, or a field is missing, unknown or wrong (it is named)."""


@dataclass(frozen=True)
class Bus:
    """The CAN bus as python-can takes it."""

    interface: str
    """python-can's interface (``"socketcan"``, ``"pcan"``, ``"virtual"``...)."""
    channel: str
    """The channel (``"can0"``)."""
    bitrate: int | None = None
    """Bit rate, bit/s (None: the interface's own setting)."""
    sdo_timeout: float = 1.0
    """Seconds to wait for each SDO answer."""
    receive_window: float = 0.7
    """The fraction of the period after SYNC within which its TPDOs must come."""


@dataclass(frozen=True)
class Machine:
    """A machine file, read and checked (:func:`load_machine`)."""

    source: str
    """The file, for messages."""
    platform_path: Path
    """The platform file."""
    period: float
    """The cycle (SYNC period), s."""
    bus: Bus
    node_ids: tuple[int, ...]
    """The six CANopen node ids, leg 1 first."""
    master: dict[str, Any]
    """``CanopenDrives``' settings of the drive layer: ``offsets`` (m), ``rated_current`` (A),
    ``following_error_limit`` (m), ``max_missed_cycles``, ``enable_timeout`` (s), ``max_step``
    (m), ``watchdog_periods``, ``standstill_velocity`` (m/s), ``quick_stop_timeout`` (s); the
    ones left out are the core's defaults."""
    controller: dict[str, Any] = field(default_factory=dict)
    """The controller's sections as in a scenario (may be empty)."""
    limits: dict[str, float] = field(default_factory=dict)
    """The machine file's ``[limits]`` (names as the platform file's; rad, m, m/s, N): its
    layer of limits, intersected with the platform file's and a scenario's or session's."""
    sim_channel: str = "stewart-sim"
    """The virtual bus's channel with ``--sim``."""
    sim_seed: int = 0
    """The simulated drives' noise seed."""
    sim_receive_window: float = 3.0
    """With ``--sim``: periods to wait for the simulated drives' TPDOs (they step one period
    per SYNC, so waiting changes the wall clock only)."""
    description: str = ""

    def platform(self) -> Platform:
        """Load the machine's platform file."""
        return load_platform(self.platform_path)

    def files(self) -> list[Path]:
        """Return the files this machine file reads: itself and its platform file."""
        return [Path(self.source), self.platform_path]

    def controller_scenario(self, scenario: Scenario | None = None) -> Scenario:
        """Return the controller's sections as a scenario: the machine's, ``scenario``'s over them.

        The scenario's sections are laid over the machine file's field by field (a table of
        the scenario replaces the same table's fields, not the whole section), and its
        ``controller.period`` must be the machine's ``period``.

        Raises
        ------
        MachineFileError
            If the scenario's period differs from the machine's.
        """
        fields: dict[str, Any] = {k: dict(v) for k, v in self.controller.items()}
        source = self.source
        if scenario is not None:
            for name in SECTIONS:
                given = scenario.get(name)
                if isinstance(given, dict):
                    fields.setdefault(name, {}).update(given)
                elif given is not None:
                    fields[name] = given
            source = scenario.source
            period = scenario.get("controller.period")
            if period is not None and not _same(period, self.period):
                raise MachineFileError(
                    f"{scenario.source}: `controller.period` is {period!r} s, the machine's "
                    f"`period` ({self.source}) is {self.period:g} s: they must agree"
                )
        sc = Scenario(fields, Path(self.source).parent, source)
        sc.set("controller.period", self.period)
        # The machine's limit layer: the core names it "machine file" (a scenario's own
        # controller.limits stay the scenario's layer).
        sc.set("controller.machine_limits", dict(self.limits))
        return sc


def _same(a: object, b: float) -> bool:
    return isinstance(a, int | float) and not isinstance(a, bool) and math.isclose(a, b)


def _kind(v: object) -> str:
    return "a boolean" if isinstance(v, bool) else f"{type(v).__name__} {v!r}"


class _Reader:
    """Reads fields of a machine file, each refusal naming the file and the field."""

    def __init__(self, fields: dict[str, Any], source: str) -> None:
        self.fields = fields
        self.source = source

    def fail(self, name: str, rule: str, value: object = None) -> MachineFileError:
        got = "" if value is None else f", got {_kind(value)}"
        return MachineFileError(f"{self.source}: `{name}` {rule}{got}")

    def get(self, name: str) -> Any:
        node: Any = self.fields
        for part in name.split("."):
            if not isinstance(node, dict) or part not in node:
                return None
            node = node[part]
        return node

    def number(self, name: str, default: float | None = None, positive: bool = True) -> Any:
        v = self.get(name)
        if v is None:
            if default is None:
                return None
            return default
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(name, "must be a finite number", v)
        if positive and not v > 0:
            raise self.fail(name, "must be > 0", v)
        return float(v)

    def integer(self, name: str, lo: int, hi: int) -> int | None:
        v = self.get(name)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise self.fail(name, f"must be a whole number in {lo}-{hi}", v)
        return v

    def string(self, name: str, default: str | None = None) -> str:
        v = self.get(name)
        if v is None and default is not None:
            return default
        if not isinstance(v, str) or not v:
            raise self.fail(name, "must be a non-empty string" if v is not None else "is missing")
        return v

    def six(self, name: str, kind: type) -> list[Any] | None:
        v = self.get(name)
        if v is None:
            return None
        if not isinstance(v, list) or len(v) != 6:
            n = f"{len(v)} values given" if isinstance(v, list) else _kind(v)
            raise MachineFileError(f"{self.source}: `{name}` must have 6 values, got {n}")
        for i, x in enumerate(v):
            ok = (
                isinstance(x, int)
                if kind is int
                else isinstance(x, int | float) and math.isfinite(x)
            )
            if isinstance(x, bool) or not ok:
                what = "a whole number" if kind is int else "a finite number"
                raise self.fail(f"{name}[{i}]", f"must be {what}", x)
        return list(v)


def _check_keys(fields: dict[str, Any], source: str) -> None:
    for table, keys in FIELDS.items():
        node = fields if not table else fields.get(table, {})
        if not isinstance(node, dict):
            raise MachineFileError(f"{source}: `{table}` must be a table, got {_kind(node)}")
        if keys is None:
            continue
        for k in node:
            if k not in keys:
                where = f"{table}.{k}" if table else k
                raise MachineFileError(
                    f"{source}: unknown field `{where}`; {table or 'the file'} takes: "
                    f"{', '.join(sorted(keys))}"
                )
    for name in SECTIONS:
        if name in fields and not isinstance(fields[name], dict):
            raise MachineFileError(f"{source}: `{name}` must be a table, got {_kind(fields[name])}")


def _window(r: _Reader) -> float:
    value = float(r.number("sim.receive_window", 3.0))
    if value > 10:
        raise r.fail("sim.receive_window", "must be <= 10 (periods)", value)
    return value


def read_machine(fields: dict[str, Any], base_dir: Path, source: str = "<machine>") -> Machine:
    """Check a machine file's fields and return the machine.

    Parameters
    ----------
    fields : dict
        The file's fields, as TOML gives them.
    base_dir : pathlib.Path
        The folder a relative ``platform`` path is read from.
    source : str
        Where the fields came from, for messages.

    Returns
    -------
    Machine
        The machine.

    Raises
    ------
    MachineFileError
        If a field is missing, unknown, of the wrong type or out of range (it is named).
    """
    _check_keys(fields, source)
    r = _Reader(fields, source)
    name = r.string("platform", "reference")
    path = Path(name)
    if not path.suffix:
        from stewart.platform import preset_path

        path = preset_path(name)
    elif not path.is_absolute():
        path = base_dir / path
    period = r.number("period")
    if period is None:
        raise r.fail("period", "is missing (the cycle, s)")
    if period > MAX_PERIOD_S:
        raise r.fail("period", f"must be at most {MAX_PERIOD_S:g} s (a servo cycle)", period)
    bitrate = r.integer("bus.bitrate", 1, 10_000_000)
    bus = Bus(
        interface=r.string("bus.interface"),
        channel=r.string("bus.channel"),
        bitrate=bitrate,
        sdo_timeout=r.number("bus.sdo_timeout", 1.0),
        receive_window=r.number("bus.receive_window", 0.7),
    )
    if not bus.receive_window < 1:
        raise r.fail(
            "bus.receive_window", "must be < 1 (a fraction of the period)", bus.receive_window
        )
    ids = r.six("drives.node_ids", int)
    if ids is None:
        raise r.fail("drives.node_ids", "is missing (six CANopen node ids, leg 1 first)")
    if len(set(ids)) != 6 or not all(1 <= n <= 127 for n in ids):
        raise r.fail("drives.node_ids", "must be six distinct node ids in 1-127", ids)
    master: dict[str, Any] = {}
    offsets = r.six("drives.offsets", float)
    if offsets is not None:
        master["offsets"] = [float(x) for x in offsets]
    for key in (
        "rated_current",
        "following_error_limit",
        "enable_timeout",
        "max_step",
        "standstill_velocity",
        "quick_stop_timeout",
    ):
        value = r.number(f"drives.{key}")
        if value is not None:
            master[key] = value
    watchdog = r.number("drives.watchdog_periods")
    if watchdog is not None:
        if watchdog < 1:
            raise r.fail("drives.watchdog_periods", "must be >= 1", watchdog)
        master["watchdog_periods"] = watchdog
    missed = r.integer("drives.max_missed_cycles", 0, 1000)
    if missed is not None:
        master["max_missed_cycles"] = missed
    description = fields.get("description", "")
    if not isinstance(description, str):
        raise r.fail("description", "must be a string", description)
    seed = r.integer("sim.seed", 0, 2**63 - 1)
    # Finite and > 0 here; each limit's range is the core's (LimitParams::validate), refused
    # naming `limits.NAME` when the controller or a check is built.
    limits = {k: float(r.number(f"limits.{k}")) for k in LIMITS if r.get(f"limits.{k}") is not None}
    controller = {k: fields[k] for k in SECTIONS if k in fields}
    # The sections as a scenario's: a wrong type or shape is refused now, naming the field.
    Scenario(dict(controller), base_dir, source).to_json(sections=SECTIONS)
    return Machine(
        source=source,
        platform_path=path,
        period=period,
        bus=bus,
        node_ids=tuple(ids),
        master=master,
        controller=controller,
        limits=limits,
        sim_channel=r.string("sim.channel", "stewart-sim"),
        sim_seed=seed or 0,
        sim_receive_window=_window(r),
        description=description,
    )


def load_machine(source: str | os.PathLike[str]) -> Machine:
    """Load and check a machine file (TOML).

    Parameters
    ----------
    source : str or os.PathLike
        The file.

    Returns
    -------
    Machine
        The machine; its platform file is read when it is used (:meth:`Machine.platform`).

    Raises
    ------
    MachineFileError
        If the file cannot be read, is not TOML, or a field is missing, unknown or wrong.
    ArgumentTypeError
        If ``source`` is not a str or path.
    """
    path = as_path(source, "machine")
    text = read_text(path, MachineFileError)
    try:
        fields = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MachineFileError(f"{path}: {exc}") from None
    return read_machine(fields, path.resolve().parent, str(path))
