"""The ``stewart`` command line."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from stewart._core import InputError, ParameterError, Platform, StewartError
from stewart.platform import load_platform

INPUT_ARGUMENTS = ("recording", "scenario", "platform")
"""Arguments that name files a command reads (a preset or shipped name means its file)."""
OUTPUT_ARGUMENTS = ("out", "plot", "save_calibration")
"""Arguments that name what a command writes: ``--out`` (a file, or a folder where the command
sets ``out_kind="folder"``), ``--plot`` and ``--save-calibration`` (a file)."""


def _inputs(args: argparse.Namespace) -> list[Path]:
    """Return the files a command reads, from its arguments (a scenario's own files too)."""
    from stewart.platform import platform_file
    from stewart.scenario import load_scenario

    files: list[Path] = []
    for name in INPUT_ARGUMENTS:
        value = getattr(args, name, None)
        if value is None:
            continue
        if name == "scenario":
            files += load_scenario(value).files()
        elif name == "platform":
            files.append(platform_file(value))
        else:
            files.append(Path(value))
    return files


def refuse_overwriting_inputs(args: argparse.Namespace) -> list[Path]:
    """Refuse, before any work, a command whose output arguments name one of its inputs.

    Run by :func:`main` for every command, so none can forget it; each command's writes go
    through :mod:`stewart.outputs` as well.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    list of pathlib.Path
        The command's inputs.

    Raises
    ------
    OutputError
        If ``--out``, ``--plot`` or ``--save-calibration`` is an input (or, for a folder,
        holds one), a file output is a folder or goes into a file, or ``--plot`` has an unknown
        suffix.
    """
    from stewart.outputs import check_file, check_image, refuse_inputs

    inputs = _inputs(args)
    for name in OUTPUT_ARGUMENTS:
        value = getattr(args, name, None)
        if value is None:
            continue
        if name == "plot":
            check_image(value, inputs)
        elif name == "out" and getattr(args, "out_kind", "file") == "folder":
            refuse_inputs(value, inputs, f"--{name}", folder=True)
        else:
            check_file(value, inputs, "--" + name.replace("_", "-"))
    return inputs


#: ``stewart info``'s mass per leg on the reference platform, kg: 71.06 reflected, 4 rod, 8
#: cylinder and 20 of the platform's 120 (the simulated drives' gains are tuned to it).
REFERENCE_MASS_PER_LEG_KG = 103.06


def _info(args: argparse.Namespace) -> int:
    if args.platform_file and args.platform and args.platform_file != args.platform:
        raise InputError(
            f"two platforms given: {args.platform_file!r} and --platform {args.platform!r}; "
            "give one"
        )
    args.platform = args.platform_file or args.platform or "reference"
    p = load_platform(args.platform)
    pos, rot = p.home_position, p.home_rotation
    ik = p.inverse_kinematics(pos, rot)
    zero = np.zeros(6)
    forces = p.inverse_dynamics(pos, rot, zero, zero)
    torque = p.leg_force_to_motor_torque(forces)
    # The current each leg's drive draws for it (a calibrated file's K_t factor and offset).
    current = p.motor_current(forces, zero, zero)
    params = p.parameters()
    legs = params["legs"]
    print(f"platform file      {args.platform}")
    print(f"platform mass      {params['platform']['mass']:.3f} kg")
    rod, cyl = legs["rod"], legs["cylinder"]
    print(f"leg masses         rod {rod['mass']:.3f} kg, cylinder {cyl['mass']:.3f} kg")
    print(f"leg stroke         {p.min_length:.4f} .. {p.max_length:.4f} m")
    print(f"home position      {np.array2string(pos, precision=4)} m")
    print(f"condition number   {float(p.condition_number(pos, rot)):.3f} (scaled Jacobian, home)")
    print(f"reflected inertia  {p.reflected_inertia:.2f} kg per leg (motor + screw)")
    # The drive gains' rule of thumb (docs/formats.md, `plant.drive.*`): what one leg's drive
    # moves, its reflected inertia, its rod and cylinder and a sixth of the platform.
    per_leg = p.reflected_inertia + rod["mass"] + cyl["mass"] + params["platform"]["mass"] / 6
    print(
        f"mass per leg       {per_leg:.2f} kg (reflected + rod + cylinder + platform / 6;"
        f" the reference's {REFERENCE_MASS_PER_LEG_KG:g} kg: scale the drive gains by it)"
    )
    print(f"force per amp      {p.force_per_amp:.1f} N/A")
    s = p.machine_scale()
    print(
        f"machine scales     F {s['force_n']:.4g} N, M {s['moment_n_m']:.4g} N m, "
        f"v {s['speed_m_s']:.4g} m/s (the force and speed defaults' unit)"
    )
    print(
        f"defaults on them   contact {s['contact_threshold_n']:.4g} N, freeze "
        f"{s['freeze_force_n']:.4g} N / {s['freeze_moment_n_m']:.4g} N m, stop above "
        f"{s['contact_force_limit_n']:.4g} N / {s['moment_limit_n_m']:.4g} N m"
    )
    print("at home, at rest:")
    print("  leg   length [m]   force [N]   torque [N m]   current [A]")
    for i in range(6):
        print(
            f"  {i + 1:<4}  {ik['lengths'][i]:>10.5f}  {forces[i]:>10.3f}"
            f"  {torque[i]:>13.5f}  {current[i]:>12.5f}"
        )
    return 0


def _check_save_calibration(args: argparse.Namespace, inputs: list[Path]) -> Path | None:
    """Check ``--save-calibration FILE`` before any work: not an input nor the other output."""
    from stewart.outputs import OutputError, check_file, same_file

    if args.save_calibration is None:
        return None
    save = check_file(args.save_calibration, inputs, "--save-calibration")
    out = Path(args.out)
    if getattr(args, "out_kind", "file") == "folder":
        if out.resolve() == save.resolve():  # not there yet: the run would make it a folder
            raise OutputError(
                f"--save-calibration {save}: is the --out folder, which the run writes; "
                "give a file outside it"
            )
        if out.resolve() in save.resolve().parents:
            raise OutputError(
                f"--save-calibration {save}: is inside the --out folder {out}, which is "
                "replaced whole; give a file outside it"
            )
    elif same_file(save, out):
        raise OutputError(f"--save-calibration {save}: is the --out file")
    return save


def _comment(text: str) -> str:
    r"""Return ``text`` as one TOML comment line (``# text`` and a newline).

    The header of a calibrated file names the command's arguments, paths a user typed: a
    newline or another control character in one (which TOML does not allow in a comment) is
    written escaped (``\n``), as is a file name's byte that is not UTF-8 (``\xff``), so that
    the file is one the platform reader reads.
    """
    text = os.fsencode(text).decode("utf-8", "backslashreplace")
    # TOML 1.0 allows in a comment a tab and every character but U+0000-U+001F and U+007F.
    text = "".join(c if c == "\t" or " " <= c != "\x7f" else repr(c)[1:-1] for c in text)
    return f"# {text}\n"


def _save_calibration(
    save: Path,
    platform: Platform,
    adaptation: dict[str, Any],
    header: str,
    inputs: list[Path],
) -> None:
    """Write what the online adaptation learnt as a calibrated platform file, or refuse.

    The file's text is the core's (``_core.adapted_platform_toml``: the platform's
    ``[calibration]`` plus the corrections), read back as :func:`stewart.load_platform` reads
    it before it is written; a file the reader would refuse raises ``StewartError`` naming the
    field, and nothing is written. Where the adaptation learnt nothing (every correction zero:
    off, or frozen all run) the file is still written, and its header and a note say so.
    """
    from stewart._core import adapted_platform_toml
    from stewart.outputs import write_text

    learnt = any(
        np.any(np.asarray(adaptation[key]) != 0.0)
        for key in ("coulomb", "viscous", "offset", "stribeck")
        if adaptation.get(key) is not None
    )
    if not learnt:
        header += _comment(
            "The adaptation learnt nothing (every correction zero): the drives' values are "
            "the platform file's."
        )
    text = adapted_platform_toml(
        platform,
        adaptation["coulomb"],
        adaptation["viscous"],
        adaptation["offset"],
        adaptation.get("stribeck"),
    )
    text = header + text
    Platform.from_toml(text)  # what load_platform does with the file
    write_text(save, text, inputs, "--save-calibration")
    print(f"wrote     {save}")
    if not learnt:
        print(
            "note      the adaptation learnt nothing (every correction zero: off, or frozen all"
            " run), so the file holds the platform file's own drive values"
        )


def _simulate(args: argparse.Namespace) -> int:
    from stewart.extras import require
    from stewart.outputs import check_folder
    from stewart.scenario import load_scenario
    from stewart.simulate import RUN_MARKER, AnimationError, format_summary, run, write_outputs

    scenario = load_scenario(args.scenario)
    inputs = _inputs(args)
    check_folder(args.out, RUN_MARKER, inputs, force=args.force)
    save = _check_save_calibration(args, inputs)
    if not args.no_plots or args.animate:
        require("matplotlib")  # before the run, not after it
    if args.animate:
        from stewart.view.commands import check_animation

        check_animation(f"animation.{args.animate}")
    print(f"scenario  {scenario.source}")
    result = run(scenario, progress=not args.quiet)
    failed = None
    try:
        outputs = write_outputs(
            result, args.out, not args.no_plots, args.force, inputs, args.animate
        )
    except AnimationError as exc:  # the run is written: said, then the failure
        outputs, failed = exc.written, exc
    for path in outputs:
        print(f"wrote     {path}")
    print(format_summary(result.summary))
    if save is not None:
        header = _comment(
            f"Calibrated online (the adaptation's corrections) by `stewart simulate "
            f"{args.scenario}` from {scenario.platform_path()}."
        )
        _save_calibration(save, scenario.platform(), result.adaptation(), header, inputs)
    if failed is not None:
        raise failed
    return 0


# The estimator's fields as `stewart estimate` takes them.
_ESTIMATE_FLAGS = {
    "estimator.bandwidth": ("--bandwidth",),
    "estimator.contact_on": ("--contact-on",),
    "estimator.contact_off": ("--contact-on", "--contact-off"),
    "estimator.contact_filter": ("--contact-filter",),
    "estimator.tare_at": ("--tare-at",),
    "estimator.adaptation.warmup": ("--warmup",),
    "estimator.noise_sigmas": ("--noise-sigmas",),
    "estimator.current_lag": ("--current-lag",),
    "estimator.adaptation": ("--adaptation",),
    # The binding's own checks name its arguments.
    "contact_on": ("--contact-on",),
    "contact_off": ("--contact-off",),
    "tare_at": ("--tare-at",),
    "bandwidth": ("--bandwidth",),
}


def _adaptation_settings(items: list[str]) -> dict[str, object]:
    """``--adaptation KEY=VALUE`` items as the ``estimator.adaptation`` section's keys.

    Each value is read as a TOML value (``0.2``, ``true``), as in a scenario file; the keys
    and values are checked by the core's reader of that section.

    Raises
    ------
    InputError
        For an item without ``=``, a key given twice, or a value that is not a TOML value.
    """
    import tomllib

    out: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"--adaptation {item!r}: expected KEY=VALUE, e.g. lookback=0.2")
        if key in out:
            raise InputError(f"--adaptation {key}: given twice")
        try:
            out[key] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError as err:
            raise InputError(f"--adaptation {item!r}: {value!r} is not a value ({err})") from None
    return out


def _flags_named(message: str, args: argparse.Namespace) -> str:
    """Add the flags that set the estimator field the core names, and their values."""
    for field, flags in _ESTIMATE_FLAGS.items():
        section = field == "estimator.adaptation" and f"`{field}." in message
        given_here = any(getattr(args, f[2:].replace("-", "_")) is not None for f in flags)
        if (f"`{field}`" in message or section) and given_here:
            given = ", ".join(f"{f} {getattr(args, f[2:].replace('-', '_'))}" for f in flags)
            return f"{message} (given: {given})"
    return message


def _estimate(args: argparse.Namespace) -> int:
    from stewart.extras import require
    from stewart.outputs import OutputError, check_file, check_image, same_file
    from stewart.recording import estimate, plot_estimate, read_recording, write_estimate

    inputs = _inputs(args)
    out = check_file(args.out, inputs)
    plot = check_image(args.plot if args.plot else out.with_suffix(".png"), inputs)
    if same_file(out, plot):
        raise OutputError(f"--plot {plot}: is the --out file")
    require("matplotlib")
    platform = load_platform(args.platform)
    rec = read_recording(args.recording)
    settings = {"bandwidth": args.bandwidth, "contact_on": args.contact_on}
    settings["contact_off"] = args.contact_off
    settings["contact_filter"] = args.contact_filter
    settings["noise_sigmas"] = args.noise_sigmas
    settings["current_lag"] = args.current_lag
    adaptation = _adaptation_settings(args.adaptation)
    if args.no_adapt:
        settings["adapt"] = False
    if args.warmup is not None:
        settings["warmup"] = args.warmup
    if adaptation:
        settings["adaptation"] = adaptation
    if args.tare_at is not None:
        settings["tare_at"] = args.tare_at
    try:
        est = estimate(platform, rec, method=args.method, **settings)
    except ParameterError as err:
        raise ParameterError(_flags_named(str(err), args)) from None
    write_estimate(est, out)
    print(f"wrote     {out}")
    plot_estimate(est, plot)
    print(f"wrote     {plot}")
    ok = est.valid
    print(
        f"{int(ok.sum())} of {ok.size} samples valid; contact in {int(est.contact.sum())}; "
        f"gaps after samples {est.gaps or 'none'}"
    )
    return 0


def _stribeck_arg(text: str | None) -> float | str | None:
    """``--stribeck``: a Stribeck velocity in m/s, ``auto``, or absent."""
    if text is None or text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise InputError(
            f"identify: --stribeck must be a Stribeck velocity in m/s or 'auto', got {text!r}"
        ) from None


def _identify(args: argparse.Namespace) -> int:
    from stewart.identify import report
    from stewart.outputs import check_file, write_text
    from stewart.recording import identify, read_recording

    inputs = _inputs(args)
    out = check_file(args.out, inputs)
    platform = load_platform(args.platform)
    settings = {
        "reject_sigmas": args.reject_sigmas,
        "max_vif": args.max_vif,
        "lag_correction": args.lag_correction,
    }
    stribeck = _stribeck_arg(args.stribeck)
    # Refusals (StewartError) come before anything is written: main prints them, exit 2.
    result = identify(platform, read_recording(args.recording), stribeck=stribeck, **settings)
    header = _comment(f"Calibrated by `stewart identify {args.recording}` from {args.platform}.")
    text = header + str(result["platform_toml"])
    Platform.from_toml(text)  # what load_platform does with the file: as written, header too
    write_text(out, text, inputs)  # whole or not at all; OutputError names --out
    print(f"wrote     {out}")
    print(report(result))
    return 0


def _replay(args: argparse.Namespace) -> int:
    from stewart.controller import load_controller
    from stewart.outputs import check_file
    from stewart.recording import read_recording
    from stewart.replay import replay, write_replay
    from stewart.scenario import load_scenario

    inputs = _inputs(args)
    out = check_file(args.out, inputs)
    save = _check_save_calibration(args, inputs)
    platform = load_platform(args.platform) if args.platform else None
    rec = read_recording(args.recording)
    controller = load_controller(args.scenario, platform)
    result = replay(controller, rec)
    write_replay(result, out)
    print(f"wrote     {out}")
    offset = np.abs(result.offset(rec.leg_lengths))
    ran = result.state.count("running")
    print(f"{ran} of {len(result.state)} samples running; final state {result.state[-1]}")
    if np.isfinite(offset).any():
        leg = int(np.nanargmax(np.nanmax(offset, axis=0))) + 1
        print(f"largest command - measured: {np.nanmax(offset) * 1e3:.3f} mm (leg {leg})")
    force = np.linalg.norm(result.wrench_est[:, :3], axis=1)
    if np.isfinite(force).any():
        print(f"largest estimated force: {np.nanmax(force):.1f} N")
    for t, cause, state in result.events:
        print(f"supervisor: {t:.3f} s {cause} -> {state}")
    if save is not None:
        if platform is None:
            platform = load_scenario(args.scenario).platform()
        header = _comment(
            f"Calibrated online (the adaptation's corrections) by `stewart replay "
            f"{args.recording}` from {args.platform or args.scenario + ' (its platform)'}."
        )
        _save_calibration(save, platform, controller.adaptation, header, inputs)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from stewart.sweep.command import run_command

    return run_command(args, _inputs(args))


def _folder_output(parser: argparse.ArgumentParser, kind: str) -> None:
    """Add ``--out FOLDER`` (replaced whole) and ``--force`` to a command that writes a folder."""
    parser.add_argument(
        "--out",
        required=True,
        help=f"output folder: new, empty, or a previous {kind}'s (replaced whole once complete)",
    )
    parser.add_argument(
        "--force", action="store_true", help=f"replace a non-empty folder that is not a {kind}"
    )
    parser.set_defaults(out_kind="folder")


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of the ``stewart`` command.

    Returns
    -------
    argparse.ArgumentParser
        The parser with its sub-commands.
    """
    parser = argparse.ArgumentParser(
        prog="stewart", description="Sensorless compliance control of Stewart platforms."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="summarize a platform file and its home pose")
    info.add_argument(
        "platform_file",
        nargs="?",
        metavar="PLATFORM",
        help="platform TOML file or preset name (the same as --platform)",
    )
    info.add_argument(
        "--platform",
        default=None,
        help="platform TOML file or preset name (default: reference)",
    )
    info.set_defaults(func=_info)
    sim = sub.add_parser(
        "simulate", help="run a scenario in closed loop; write log, summary, plots"
    )
    sim.add_argument(
        "scenario",
        help="scenario TOML file or shipped name (paper, paper-1khz, paper-mismatch, push, "
        "tool-push, identify)",
    )
    _folder_output(sim, "run")
    sim.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.add_argument(
        "--save-calibration",
        default=None,
        metavar="FILE",
        help="write what the online adaptation learnt as a calibrated platform file",
    )
    from stewart.view.commands import add_animate_flag, add_commands

    add_animate_flag(sim)
    sim.set_defaults(func=_simulate)
    est = sub.add_parser("estimate", help="estimate the external wrench from a recording (CSV)")
    est.add_argument("recording", help="recording CSV (docs/formats.md)")
    est.add_argument("--platform", default="reference", help="platform TOML or preset name")
    est.add_argument("--method", choices=["momentum", "kalman", "paper"], default="momentum")
    est.add_argument(
        "--bandwidth",
        type=float,
        default=None,
        help="momentum observer, rad/s (default: the loop's, 50 and at most 0.15 / period)",
    )
    est.add_argument(
        "--no-adapt",
        action="store_true",
        help="no online adaptation of friction and offsets (on by default)",
    )
    est.add_argument(
        "--adaptation",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting of the online adaptation, any key of the controller's "
        "estimator.adaptation section (docs/formats.md), e.g. lookback=0.2 or "
        "static_split=true; repeat for several",
    )
    est.add_argument(
        "--noise-sigmas",
        type=float,
        default=None,
        help="the contact levels are at least this many standard deviations of the estimate, "
        "as in the loop (default: the loop's, estimator.noise_sigmas; 0: the fixed levels)",
    )
    est.add_argument(
        "--contact-on",
        type=float,
        default=None,
        help="contact threshold, N (default: half the force scale, 10 N on the reference)",
    )
    est.add_argument(
        "--contact-off",
        type=float,
        default=None,
        help="contact release, N (default: half of --contact-on)",
    )
    est.add_argument(
        "--contact-filter",
        type=float,
        default=0.02,
        help="time constant of the low-pass the contact flag looks at, s (0: raw)",
    )
    est.add_argument("--tare-at", type=float, default=None, help="zero the estimate at t, s")
    est.add_argument(
        "--current-lag",
        type=float,
        default=0.0,
        help="time constant of the drives' filter on the current they report, s, undone by "
        "inverting that filter; at most twice the recording's period, which must be 5 ms or "
        "less (default 0: none)",
    )
    est.add_argument(
        "--warmup",
        type=float,
        default=None,
        help="the recording's first seconds are free of contact: the adaptation learns "
        "without freezing meanwhile, s (default 0)",
    )
    est.add_argument("--out", required=True, help="output CSV")
    est.add_argument(
        "--plot", default=None, help="output PNG, PDF or SVG (default: PNG next to the CSV)"
    )
    est.set_defaults(func=_estimate)
    idf = sub.add_parser("identify", help="calibrate friction, offsets, K_t and payload")
    idf.add_argument(
        "recording", help="recording CSV of free motion; spans showing contact are left out"
    )
    idf.add_argument("--platform", default="reference", help="platform TOML or preset name")
    idf.add_argument("--out", required=True, help="calibrated platform TOML")
    idf.add_argument(
        "--reject-sigmas",
        type=float,
        default=5.0,
        help="contact: a windowed leg-force residual beyond this many robust sigmas (MAD)",
    )
    idf.add_argument(
        "--max-vif",
        type=float,
        default=1e4,
        help="hold a parameter whose variance inflation factor exceeds this",
    )
    idf.add_argument(
        "--lag-correction",
        type=float,
        default=0.5,
        metavar="SAMPLES",
        help="correct a lag of the currents behind the positions beyond this many sample"
        " periods: shift them by it and fit again (inf: never)",
    )
    idf.add_argument(
        "--stribeck",
        default=None,
        metavar="V|auto",
        help="also fit each leg's Stribeck friction with this Stribeck velocity (m/s), or 'auto':"
        " the best of 2-50 mm/s by residual (default: the platform file's, held)",
    )
    idf.set_defaults(func=_identify)
    rep = sub.add_parser("replay", help="replay a recording through the compliance controller")
    rep.add_argument("recording", help="recording CSV (docs/formats.md)")
    rep.add_argument(
        "--scenario", required=True, help="scenario whose controller sections configure it"
    )
    rep.add_argument("--platform", default=None, help="platform (default: the scenario's)")
    rep.add_argument("--out", required=True, help="output CSV")
    rep.add_argument(
        "--save-calibration",
        default=None,
        metavar="FILE",
        help="write what the online adaptation learnt as a calibrated platform file",
    )
    rep.set_defaults(func=_replay)
    swp = sub.add_parser(
        "sweep", help="run a grid, a sample or a list of scenario variants in parallel"
    )
    swp.add_argument("scenario", help="scenario TOML file or shipped name")
    from stewart.sweep.command import add_arguments

    add_arguments(swp)
    _folder_output(swp, "sweep")
    swp.set_defaults(func=_sweep)
    from stewart.machine.cli import add_machine_parser

    add_machine_parser(sub, _folder_output)
    add_commands(sub)
    from stewart.workspace.cli import add_commands as add_workspace_commands

    add_workspace_commands(sub, _folder_output)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 2 on an error the user can fix (printed on one line, the
        file, field or argument named; no traceback), 130 when interrupted (Ctrl-C).
    """
    args = build_parser().parse_args(argv)
    try:
        refuse_overwriting_inputs(args)
        return int(args.func(args))
    except StewartError as exc:
        print(f"stewart: error: {type(exc).__name__}: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # Ctrl-C: one line, and the status of a program stopped by SIGINT (128 + 2). A sweep
        # writes the runs completed so far itself and returns 130 as well.
        print("stewart: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (`stewart info | head -1`): stop quietly, as a
        # program killed by SIGPIPE does, and keep the interpreter's last flush from failing.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as exc:
        # A file written or read outside stewart.outputs and the readers: still the user's to fix.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"stewart: error: OutputError: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


def _one_line(exc: BaseException) -> str:
    """Return the message of an error on one line."""
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
