"""The ``stewart`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from stewart._core import StewartError
from stewart.platform import load_platform


def _info(args: argparse.Namespace) -> int:
    p = load_platform(args.platform)
    pos, rot = p.home_position, p.home_rotation
    ik = p.inverse_kinematics(pos, rot)
    zero = np.zeros(6)
    forces = p.inverse_dynamics(pos, rot, zero, zero)
    torque = p.leg_force_to_motor_torque(forces)
    current = p.motor_torque_to_current(torque)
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
    print(f"force per amp      {p.force_per_amp:.1f} N/A")
    print("at home, at rest:")
    print("  leg   length [m]   force [N]   torque [N m]   current [A]")
    for i in range(6):
        print(
            f"  {i + 1:<4}  {ik['lengths'][i]:>10.5f}  {forces[i]:>10.3f}"
            f"  {torque[i]:>13.5f}  {current[i]:>12.5f}"
        )
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from stewart.scenario import load_scenario
    from stewart.simulate import format_summary, run, write_outputs

    scenario = load_scenario(args.scenario)
    print(f"scenario  {scenario.source}")
    result = run(scenario, progress=not args.quiet)
    out = Path(args.out)
    for path in write_outputs(result, out, plots=not args.no_plots):
        print(f"wrote     {path}")
    print(format_summary(result.summary))
    return 0


def _estimate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from stewart.recording import estimate, plot_estimate, read_recording, write_estimate

    platform = load_platform(args.platform)
    rec = read_recording(args.recording)
    settings = {"bandwidth": args.bandwidth, "contact_on": args.contact_on}
    settings["contact_off"] = args.contact_off
    if args.tare_at is not None:
        settings["tare_at"] = args.tare_at
    est = estimate(platform, rec, method=args.method, **settings)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_estimate(est, out)
    print(f"wrote     {out}")
    plot = Path(args.plot) if args.plot else out.with_suffix(".png")
    plot_estimate(est, plot)
    print(f"wrote     {plot}")
    ok = est.valid
    print(
        f"{int(ok.sum())} of {ok.size} samples valid; contact in {int(est.contact.sum())}; "
        f"gaps after samples {est.gaps or 'none'}"
    )
    return 0


def _identify(args: argparse.Namespace) -> int:
    from pathlib import Path

    from stewart.recording import identify, read_recording

    platform = load_platform(args.platform)
    result = identify(platform, read_recording(args.recording))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    text = str(result["platform_toml"])
    header = f"# Calibrated by `stewart identify {args.recording}` from {args.platform}.\n"
    out.write_text(header + text, encoding="utf-8")
    print(f"wrote     {out}")
    std = dict(result["std"])  # type: ignore[call-overload]
    cal = dict(result["calibration"])  # type: ignore[call-overload]
    print("  leg  coulomb [N]      viscous [N s/m]    offset [A]          K_t scale")
    for i in range(6):
        cells = []
        for key, fmt in (
            ("coulomb_friction", "7.2f"),
            ("viscous_friction", "7.1f"),
            ("current_offset", "+.4f"),
            ("torque_constant_scale", ".4f"),
        ):
            sd = std[f"calibration.{key}[{i + 1}]"]
            cells.append(f"{cal[key][i]:{fmt}} +- {sd:{fmt.lstrip('+')}}")
        print(f"  {i + 1}    " + "  ".join(cells))
    com = result["payload_com"]
    print(
        f"payload   {result['payload_mass']:+.2f} +- {std['payload_mass']:.2f} kg"
        f" at {com} m (platform frame)"
    )
    print(
        f"fit       rms residual {result['rms_residual']:.4f} A, R^2 {result['r_squared']:.4f},"
        f" {result['samples']} samples, condition {result['condition']:.3g}"
    )
    return 0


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
        "--platform",
        default="reference",
        help="platform TOML file or preset name (default: reference)",
    )
    info.set_defaults(func=_info)
    sim = sub.add_parser(
        "simulate", help="run a scenario in closed loop; write log, summary, plots"
    )
    sim.add_argument(
        "scenario", help="scenario TOML file or shipped name (paper, paper-1khz, push)"
    )
    sim.add_argument("--out", required=True, help="output folder")
    sim.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(func=_simulate)
    est = sub.add_parser("estimate", help="estimate the external wrench from a recording (CSV)")
    est.add_argument("recording", help="recording CSV (docs/formats.md)")
    est.add_argument("--platform", default="reference", help="platform TOML or preset name")
    est.add_argument("--method", choices=["momentum", "paper"], default="momentum")
    est.add_argument("--bandwidth", type=float, default=50.0, help="momentum observer, rad/s")
    est.add_argument("--contact-on", type=float, default=10.0, help="contact threshold, N")
    est.add_argument("--contact-off", type=float, default=5.0, help="contact release, N")
    est.add_argument("--tare-at", type=float, default=None, help="zero the estimate at t, s")
    est.add_argument("--out", required=True, help="output CSV")
    est.add_argument("--plot", default=None, help="output PNG (default: next to the CSV)")
    est.set_defaults(func=_estimate)
    idf = sub.add_parser("identify", help="calibrate friction, offsets, K_t and payload")
    idf.add_argument("recording", help="contact-free recording CSV (docs/formats.md)")
    idf.add_argument("--platform", default="reference", help="platform TOML or preset name")
    idf.add_argument("--out", required=True, help="calibrated platform TOML")
    idf.set_defaults(func=_identify)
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
        Exit status: 0 on success, 2 on an error the user can fix.
    """
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except StewartError as exc:
        print(f"stewart: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
