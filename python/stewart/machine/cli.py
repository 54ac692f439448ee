"""``stewart machine``: bring a machine up over CANopen, step by step (docs/machine.md).

``check`` (read-only), ``enable`` and ``hold`` (Operation enabled at the measured position,
holding, then a quick stop), ``record`` (position mode along a trajectory: a recording for
``stewart identify`` and ``replay``), ``run`` (the supervised compliance loop), ``reset`` (the
operator's fault reset). Each works against the machine file's bus or, with ``--sim``, six
simulated CiA 402 drives on python-can's virtual bus.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import InputError
from stewart.machine.file import MAX_PERIOD_S, Machine
from stewart.machine.file import load_machine as _load_machine

#: ``--sim-fault LEG:KIND[:VALUE]@TIME``: a fault injected into a simulated drive.
_SIM_FAULT = re.compile(
    r"^(?P<leg>[1-6]):(?P<kind>fault|following_error|silent|late)"
    r"(?::(?P<value>0x[0-9a-fA-F]+|-?\d+))?"
    r"@(?P<at>\d+(?:\.\d*)?)$"
)


def _machine(args: argparse.Namespace) -> Machine:
    """Return the machine file, its period replaced by ``--period`` when given."""
    machine = _load_machine(args.machine)
    if args.period is None:
        return machine
    if not (np.isfinite(args.period) and 0 < args.period <= MAX_PERIOD_S):
        raise InputError(
            f"--period must be a number > 0 and at most {MAX_PERIOD_S:g} s, got {args.period}"
        )
    return dataclasses.replace(machine, period=float(args.period))


def _sim_fault(text: str) -> tuple[int, str, int, float]:
    """Parse ``--sim-fault`` (an ``argparse`` type)."""
    m = _SIM_FAULT.match(text)
    if not m:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected LEG:KIND[:VALUE]@TIME, LEG 1-6, KIND fault (VALUE its 0x603F "
            "code, default 0x2310), following_error (VALUE counts, default 2000000), silent "
            "or late (VALUE SYNCs answered one SYNC late, default 3), TIME s "
            "(e.g. 3:fault:0x2310@1.0)"
        )
    kind = m["kind"]
    default = {"fault": 0x2310, "following_error": 2_000_000, "silent": 0, "late": 3}[kind]
    value = int(m["value"], 0) if m["value"] else default
    if kind == "fault" and not 0 < value <= 0xFFFF:
        raise argparse.ArgumentTypeError(f"{text!r}: the error code must be 0x0001-0xFFFF")
    if kind == "late" and not 0 < value <= 1000:
        raise argparse.ArgumentTypeError(f"{text!r}: late takes 1-1000 SYNCs")
    return int(m["leg"]), m["kind"], value, float(m["at"])


def _open(args: argparse.Namespace, machine: Machine, scenario: Any = None) -> Any:
    from stewart.machine.session import MachineSession

    where = (
        f"simulated drives on virtual bus {machine.sim_channel!r}"
        if args.sim
        else (f"{machine.bus.interface} {machine.bus.channel}")
    )
    print(f"machine   {machine.source} ({where}, {1 / machine.period:g} Hz)")
    session = MachineSession(machine, sim=args.sim, scenario=scenario)
    try:
        session.configure()
    except BaseException:
        session.close()
        raise
    return session


def _hex8(value: int | None) -> str:
    return "n/a" if value is None else f"0x{value:08X}"


def _print_check(report: Any) -> bool:
    for ident in report.identities:
        serial = "n/a" if ident.serial is None else ident.serial
        print(
            f"node {ident.node_id:>3}  vendor 0x{ident.vendor_id:08X} product "
            f"{_hex8(ident.product_code)} revision {_hex8(ident.revision)} serial "
            f"{serial}  rated {ident.rated_current_a:g} A"
        )
    lo, hi = report.stroke
    print(f"stroke    {lo:.4f} .. {hi:.4f} m")
    print("  leg   state                 length [m]   to min [mm]   to max [mm]")
    for i, (state, x, ok) in enumerate(
        zip(report.drive_states, report.leg_lengths, report.inside, strict=True)
    ):
        flag = "" if ok else "   OUTSIDE THE STROKE"
        print(
            f"  {i + 1:<4}  {state or '?':<20}  {x:>10.5f}  {(x - lo) * 1e3:>12.2f}"
            f"  {(hi - x) * 1e3:>12.2f}{flag}"
        )
    if report.position is not None and report.euler is not None:
        pos = np.array2string(report.position, precision=4, suppress_small=True)
        euler = np.array2string(report.euler, precision=4, suppress_small=True)
        print(f"pose      position {pos} m, ZXZ {euler} rad (forward kinematics)")
    else:
        print("pose      forward kinematics did not converge from these legs")
    if report.fault is not None:
        leg, kind, code, _ = report.fault
        print(f"fault     leg {leg}: {kind}, error code 0x{code:04X}")
    wraps = [i + 1 for i, ok in enumerate(report.in_counts) if not ok]
    if wraps:
        print(
            f"counts    legs {wraps}: the stroke leaves the 32-bit position counts (0x6064 "
            "wraps inside it): set the drives' home offset 0x607C and drives.offsets"
        )
    return bool(
        all(report.inside) and not wraps and report.fault is None and report.position is not None
    )


def _check(args: argparse.Namespace) -> int:
    machine = _machine(args)
    with _open(args, machine) as s:
        ok = _print_check(s.check())
    print("nothing moved; " + ("ready to enable" if ok else "NOT ready to enable"))
    return 0 if ok else 1


def _hold(args: argparse.Namespace) -> int:
    if not (np.isfinite(args.duration) and args.duration > 0):
        raise InputError(f"--duration must be a finite number > 0 s, got {args.duration}")
    machine = _machine(args)
    with _open(args, machine) as s:
        s.enable()
        print(f"enabled   at {np.array2string(s.master.targets, precision=5)} m")
        try:
            dev = s.hold(args.duration)
            print(f"held      {args.duration:g} s, legs within {dev * 1e6:.1f} um")
        except KeyboardInterrupt:
            print("interrupted")
        finally:
            s.disable()
        print(f"disabled  ({s.master.state})")
    return 0


def _follow(args: argparse.Namespace, position_mode: bool) -> int:
    from stewart.controller import load_controller
    from stewart.machine.session import STATES
    from stewart.outputs import check_folder, replace_folder
    from stewart.recording import Recording, write_recording
    from stewart.scenario import load_scenario
    from stewart.simulate import RUN_MARKER, column_unit

    machine = _machine(args)
    scenario = load_scenario(args.scenario)
    if position_mode:
        scenario = scenario.copy().set("controller.compliance", False)
    inputs = [*machine.files(), *scenario.files()]
    check_folder(args.out, RUN_MARKER, inputs, force=args.force)
    if args.sim_fault and not args.sim:
        raise InputError("--sim-fault: only with --sim (it injects into a simulated drive)")
    duration = float(scenario.get("duration", 0.0))
    config = machine.controller_scenario(scenario)
    on_cycle = _injector(args.sim_fault)
    with _open(args, machine, scenario if args.sim else None) as s:
        from stewart.machine.session import reference_of

        controller = load_controller(config, s.platform)
        # The moves are checked against the machine file's limits too (the controller's).
        moves = scenario.copy()
        limits = config.get("controller.machine_limits")
        if limits is not None:
            moves.set("controller.machine_limits", limits)
        reference = reference_of(moves, s.platform)
        s.enable()
        print(f"enabled   {'position mode' if position_mode else 'compliance'}, {duration:g} s")
        log = s.follow(controller, reference, duration, on_cycle=on_cycle)
        tx_errors = int(s.drives.tx_errors)
    col = log.column
    legs = np.column_stack([col(f"leg_length_{i}_m") for i in range(1, 7)])
    currents = np.column_stack([col(f"current_raw_{i}_a") for i in range(1, 7)])
    rates = np.column_stack([col(f"leg_rate_{i}_m_s") for i in range(1, 7)])
    reference_cols = np.column_stack([col("ref_x_m"), col("ref_y_m"), col("ref_z_m")])
    ok = np.all(np.isfinite(legs), axis=1) & np.all(np.isfinite(currents), axis=1)
    ok &= col("time_s") >= args.settle  # the platform joining the reference: not free motion
    # Only while the controller ran: not the stop, nor the drives off (no current, braked).
    ok &= col("supervisor_state") == STATES.index("running")
    # Only cycles whose six drives all answered their SYNC: a stale answer is never used (it
    # reads NaN), so such a cycle is a gap in the recording, its samples at their SYNC's time.
    tpdos = {
        "cycles": len(log.data),
        "cycles_incomplete": int(np.sum(col("drives_answered") < 6)),
        "stale_frames": int(np.sum(col("stale_tpdos"))),
        "recorded": int(np.sum(ok)),
        "tx_errors": tx_errors,
    }
    recording = Recording(
        time=col("time_s")[ok],
        leg_lengths=legs[ok],
        currents=currents[ok],
        reference=np.hstack([reference_cols, log.reference_euler])[ok],
        leg_rates=rates[ok],
    )
    record = {
        # Resolved: the run's folder is viewed and exported from anywhere (its platform).
        "machine_file": str(Path(machine.source).resolve()),
        "scenario_file": scenario.source,
        "simulated": bool(args.sim),
        "mode": "position" if position_mode else "compliance",
        "period_s": machine.period,
        "identities": [vars(i) for i in s.identities],
        "fault": None
        if log.fault is None
        else dict(zip(("leg", "kind", "error_code", "time_s"), log.fault, strict=True)),
        "stop_time_s": log.stop_time,
        "tpdos": tpdos,
        "supervisor_events": [
            {"time_s": t, "cause": cause, "state": state} for t, cause, state in log.events
        ],
        "columns": [{"name": c, "unit": column_unit(c)} for c in log.columns],
    }

    def write(folder: Path) -> list[Path]:
        from stewart.outputs import json_text, write_csv, write_text

        written = [folder / "log.csv", folder / "recording.csv", folder / RUN_MARKER]
        header = [f"{c} [{column_unit(c)}]" for c in log.columns]
        write_csv(written[0], log.data, header, exact_time=False)
        write_recording(recording, written[1])
        write_text(written[2], json_text(record))
        return written

    for path in replace_folder(args.out, write, RUN_MARKER, inputs, args.force):
        print(f"wrote     {path}")
    if tpdos["cycles_incomplete"] or tpdos["stale_frames"]:
        print(
            f"tpdos     {tpdos['cycles_incomplete']} of {tpdos['cycles']} cycles without every "
            f"drive's answer to its SYNC ({tpdos['stale_frames']} late TPDOs dropped as stale); "
            "not in recording.csv"
        )
    if tx_errors:
        print(f"bus       {tx_errors} frames the interface refused to transmit (lost)")
    for t, cause, state in log.events:
        if cause != "reset" or t > 0.0:
            print(f"supervisor: {t:.3f} s {cause} -> {state}")
    if log.fault is not None:
        leg, kind, code, t = log.fault
        stop = "" if log.stop_time is None else f"; drives off {log.stop_time:.3f} s later"
        print(f"FAULT     leg {leg}: {kind}, error code 0x{code:04X} at {t:.3f} s{stop}")
        print("the drives stay disabled: `stewart machine reset` once the cause is gone")
        return 1
    print(f"stopped   {len(log.data)} cycles; drives disabled")
    return 0


def _injector(
    faults: list[tuple[int, str, int, float]] | None,
) -> Callable[[float, Any], None] | None:
    """Return the ``on_cycle`` that injects ``--sim-fault`` faults at their times."""
    if not faults:
        return None
    pending = sorted(faults, key=lambda f: f[3])

    def on_cycle(t: float, session: Any) -> None:
        while pending and t >= pending[0][3]:
            leg, kind, value, _ = pending.pop(0)
            sim = session.sim
            if kind == "fault":
                sim.inject_fault(leg, value)
            elif kind == "following_error":
                sim.inject_following_error(leg, value)
            elif kind == "late":
                sim.delay(leg, value)
            else:
                sim.silence(leg)
            print(f"injected  {kind} into simulated drive {leg} at {t:.3f} s")

    return on_cycle


def _record(args: argparse.Namespace) -> int:
    return _follow(args, position_mode=True)


def _run(args: argparse.Namespace) -> int:
    return _follow(args, position_mode=False)


def _reset(args: argparse.Namespace) -> int:
    machine = _machine(args)
    with _open(args, machine) as s:
        if not s.fault_reset():
            print("no drive in fault: nothing to reset")
            return 0
        print(f"reset     the drives' faults; they are disabled ({s.master.drive_states})")
    return 0


def add_machine_parser(
    sub: Any, folder_output: Callable[[argparse.ArgumentParser, str], None]
) -> None:
    """Add ``stewart machine`` and its sub-commands to the ``stewart`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``stewart`` command's sub-parsers.
    folder_output : callable
        Adds ``--out FOLDER`` and ``--force`` to a command that writes a run's folder.
    """
    machine = sub.add_parser(
        "machine", help="bring a machine up over CANopen: check, enable, record, run, reset"
    )
    cmds = machine.add_subparsers(dest="machine_command", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("machine", help="machine file (TOML, docs/machine.md)")
        p.add_argument(
            "--sim",
            action="store_true",
            help="six simulated CiA 402 drives on python-can's virtual bus, not the machine's",
        )
        p.add_argument(
            "--period",
            type=float,
            default=None,
            metavar="S",
            help="the cycle, s, instead of the machine file's `period`",
        )

    chk = cmds.add_parser("check", help="read identities and positions, report the pose")
    common(chk)
    chk.set_defaults(func=_check)
    for name, default, text in (
        ("enable", 1.0, "enable at the measured position, hold briefly, quick stop"),
        ("hold", 10.0, "enable at the measured position and hold (Ctrl-C ends)"),
    ):
        p = cmds.add_parser(name, help=text)
        common(p)
        p.add_argument(
            "--duration", type=float, default=default, help=f"seconds held (default {default})"
        )
        p.set_defaults(func=_hold)
    for name, target, text, func in (
        ("record", "TRAJECTORY", "position mode along a scenario's reference", _record),
        ("run", "SCENARIO", "the supervised compliance loop of a scenario", _run),
    ):
        p = cmds.add_parser(name, help=text + "; writes log.csv, recording.csv, run.json")
        common(p)
        p.add_argument("scenario", metavar=target, help="scenario TOML file or shipped name")
        folder_output(p, "run")
        p.add_argument(
            "--settle",
            type=float,
            default=0.5 if name == "record" else 0.0,
            metavar="S",
            help="leave the first S seconds out of recording.csv (kept in log.csv; default "
            + ("0.5: the platform, at rest, joins the trajectory)" if name == "record" else "0)"),
        )
        p.add_argument(
            "--sim-fault",
            type=_sim_fault,
            action="append",
            metavar="LEG:KIND[:VALUE]@TIME",
            help="with --sim: inject a fault into a simulated drive at TIME s (repeatable; "
            "late:N: it answers the next N SYNCs one SYNC late)",
        )
        p.set_defaults(func=func)
    rst = cmds.add_parser("reset", help="the operator's fault reset (drives stay disabled)")
    common(rst)
    rst.set_defaults(func=_reset)
