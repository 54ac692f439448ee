"""The ``stewart sweep`` command: its arguments, and the sweep it runs and writes."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from stewart._core import InputError, Platform, Simulation, StewartError
from stewart.outputs import read_text
from stewart.platform import load_platform
from stewart.scenario import Scenario
from stewart.sweep.design import SECOND_ORDER_KEYS, Point, grid, latin_hypercube, overrides

SWEEP_MARKER = "sweep.json"
"""The file every sweep's folder holds: a folder with it is a previous sweep, replaced whole."""


def add_arguments(swp: argparse.ArgumentParser) -> None:
    """Add the design, backend and output options of ``stewart sweep`` (not ``--out``)."""
    design = swp.add_argument_group("design (one of --vary, --sample, --overrides)")
    design.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="FIELD=V1,V2,...",
        help="a grid axis: a dotted scenario field and its values (repeat for more axes); "
        "impedance.natural_frequency (rad/s) and impedance.damping_ratio set mass and damping "
        "keeping the stiffness",
    )
    design.add_argument(
        "--sample",
        action="append",
        default=[],
        metavar="FIELD=LOW:HIGH",
        help="a field drawn in [LOW, HIGH) by a Latin hypercube (repeat for more fields)",
    )
    design.add_argument("--samples", type=int, default=None, help="runs of the --sample design")
    design.add_argument(
        "--seed", type=int, default=0, help="seed of the --sample design (default 0)"
    )
    design.add_argument(
        "--overrides",
        default=None,
        metavar="FILE",
        help="a JSON list of tables, or a TOML file of [[run]] tables: one run each, its "
        "fields (dotted names or nested tables) set on the scenario",
    )
    where = swp.add_argument_group("where the runs go (default: this machine's threads)")
    where.add_argument("--threads", type=int, default=0, help="worker threads (0: one per core)")
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run on this Dask scheduler's cluster (extra dask)",
    )
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="start a local Dask cluster of N worker processes (extra dask)",
    )
    where.add_argument(
        "--chunk", type=int, default=None, metavar="RUNS", help="runs per cluster task"
    )
    swp.add_argument(
        "--logs", action="store_true", help="also every run's log, as logs.parquet (extra parquet)"
    )
    swp.add_argument(
        "--plot",
        dest="figures",
        action="store_true",
        help="write the figures: heat maps (sweep.png, samples.png), distributions.png",
    )
    swp.add_argument("--no-plots", action="store_true", help=argparse.SUPPRESS)
    swp.add_argument("--quiet", action="store_true", help="no progress bar")


def parse_vary(items: list[str]) -> dict[str, list[object]]:
    """``FIELD=V1,V2,...`` into a grid axis; values as numbers where they parse."""
    axes: dict[str, list[object]] = {}
    for item in items:
        name, sep, values = item.partition("=")
        if not sep or not name.strip() or not values:
            raise InputError(f"--vary {item!r}: expected FIELD=V1,V2,...")
        parsed: list[object] = []
        for v in values.split(","):
            try:
                parsed.append(json.loads(v))
            except ValueError:
                parsed.append(v)
        axes[name.strip()] = parsed
    return axes


def parse_sample(items: list[str]) -> dict[str, tuple[float, float]]:
    """``FIELD=LOW:HIGH`` into a sampled range."""
    ranges: dict[str, tuple[float, float]] = {}
    for item in items:
        name, sep, bounds = item.partition("=")
        low, colon, high = bounds.partition(":")
        try:
            lo, hi = float(low), float(high)
        except ValueError:
            lo = hi = math.nan
        if not sep or not name.strip() or not colon or not lo <= hi or not math.isfinite(hi):
            raise InputError(f"--sample {item!r}: expected FIELD=LOW:HIGH, finite, LOW <= HIGH")
        ranges[name.strip()] = (lo, hi)
    return ranges


def _flatten(table: dict[str, Any], prefix: str = "") -> Point:
    out: Point = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def read_overrides(path: str) -> list[Point]:
    """Read a JSON list of tables, or a TOML file's ``[[run]]`` tables, as dotted points."""
    p = Path(path)
    text = read_text(p, InputError, f"--overrides {p}")
    try:
        if p.suffix.lower() == ".toml":
            import tomllib

            items = tomllib.loads(text).get("run")
        else:
            items = json.loads(text)
    except ValueError as exc:
        raise InputError(f"--overrides {p}: {exc}") from None
    if not isinstance(items, list) or not items or not all(isinstance(t, dict) for t in items):
        what = "[[run]] tables" if p.suffix.lower() == ".toml" else "a JSON list of tables"
        raise InputError(f"--overrides {p}: expected {what}, at least one")
    return [_flatten(t) for t in items]


def _design(args: argparse.Namespace, base: Scenario) -> tuple[str, dict[str, Any], list[Any]]:
    """Return the design's kind, its description (for sweep.json), and its points."""
    given = [o for o, v in (("--vary", args.vary), ("--sample", args.sample)) if v]
    given += ["--overrides"] if args.overrides else []
    if len(given) != 1:
        raise InputError(
            "give one design: --vary FIELD=V1,V2 (a grid), --sample FIELD=LOW:HIGH with "
            f"--samples N, or --overrides FILE (got {', '.join(given) or 'none'})"
        )
    if args.samples is not None and not args.sample:
        raise InputError("--samples needs --sample FIELD=LOW:HIGH")
    if args.vary:
        axes = parse_vary(args.vary)
        _check_names(base, {k: v[0] for k, v in axes.items()}, "--vary")
        return "grid", {"axes": axes}, grid(base, axes)
    if args.sample:
        if args.samples is None or args.samples <= 0:
            raise InputError(f"--samples must be > 0 with --sample, got {args.samples}")
        ranges = parse_sample(args.sample)
        _check_names(base, {k: v[0] for k, v in ranges.items()}, "--sample")
        points = latin_hypercube(base, ranges, args.samples, args.seed)
        return (
            "latin_hypercube",
            {"ranges": ranges, "samples": args.samples, "seed": args.seed},
            (points),
        )
    items = read_overrides(args.overrides)
    for item in items:
        _check_names(base, item, f"--overrides {args.overrides}:")
    return "overrides", {"overrides": items}, overrides(base, items)


def _check_names(base: Scenario, point: Point, option: str) -> None:
    """Refuse a field the core does not know (or a bad value), naming the option and field."""
    platform: Platform | None = None
    machines: dict[Path, Platform] = {}  # each plant.platform file read once
    for name, value in point.items():
        if name in SECOND_ORDER_KEYS:
            continue
        try:
            sc = base.copy().set(name, value)
            platform = platform or sc.platform()
            path = sc.plant_platform_path()
            if path is not None and path not in machines:
                machines[path] = load_platform(path)
            Simulation(platform, sc.to_json(), None if path is None else machines[path])
        except StewartError as exc:
            message = " ".join(str(exc).split())
            raise InputError(f"{option} {name}={value!r}: {message}") from None


@contextlib.contextmanager
def _backend(args: argparse.Namespace) -> Iterator[Any]:
    """Yield the Dask client the options ask for, or None for this machine's threads."""
    if args.scheduler is None and args.workers is None:
        if args.chunk is not None:
            raise InputError("--chunk is for a cluster: give --scheduler or --workers too")
        yield None
        return
    from stewart.sweep.cluster import connect

    with connect(args.scheduler, args.workers) as client:
        yield client


class _Interrupt:
    """Ctrl-C (SIGINT) during a sweep's runs: stop them, keep and write what completed.

    Once :meth:`install`-ed, the first Ctrl-C raises KeyboardInterrupt (deferred to the end of
    a :meth:`hold`, so a finished run is recorded whole); later ones are ignored, so the runs
    so far are written whole. Only the main thread can take signals: elsewhere nothing changes.
    """

    def __init__(self) -> None:
        self.interrupted = False
        self._held = 0
        self._pending = False
        self._previous: Any = None

    def _handler(self, signum: int, frame: object) -> None:
        if self.interrupted:
            return  # the sweep is already stopping: its results are being written
        self.interrupted = True
        if self._held:
            self._pending = True
        else:
            raise KeyboardInterrupt

    def install(self) -> None:
        """Take SIGINT with this handler (in the main thread; elsewhere nothing changes)."""
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)

    def uninstall(self) -> None:
        """Give SIGINT back to the handler it had before :meth:`install`."""
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    @contextlib.contextmanager
    def hold(self) -> Iterator[None]:
        """Defer a Ctrl-C to the end of the block."""
        self._held += 1
        try:
            yield
        finally:
            self._held -= 1
        if not self._held and self._pending:
            self._pending = False
            raise KeyboardInterrupt


def run_command(args: argparse.Namespace, inputs: list[Path]) -> int:
    """Run ``stewart sweep``: the design's runs, then the folder of results.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    inputs : list of pathlib.Path
        The files the command reads (never written onto).

    Returns
    -------
    int
        0 when every run completed, 1 when one failed, 130 when interrupted (Ctrl-C): the runs
        completed so far are written then, ``"interrupted": true`` in sweep.json.
    """
    from stewart.extras import require
    from stewart.outputs import check_folder, replace_folder, write_text
    from stewart.scenario import load_scenario
    from stewart.sweep.runs import RunSummary, run_many
    from stewart.sweep.table import LogWriter, table, write_parquet, write_table

    base = load_scenario(args.scenario)
    if args.overrides:
        inputs = [*inputs, Path(args.overrides)]
    check_folder(args.out, SWEEP_MARKER, inputs, force=args.force)
    if args.threads < 0:
        raise InputError(f"--threads must be >= 0, got {args.threads}")
    kind, design, points = _design(args, base)
    if args.logs:
        require("pyarrow.parquet", "parquet")
    try:
        require("pyarrow.parquet", "parquet")
        parquet = True
    except StewartError as exc:
        parquet, no_parquet = False, str(exc)
    backend = "dask" if args.scheduler or args.workers else "threads"
    print(f"scenario  {base.source}: {len(points)} runs ({kind}, {backend})")
    logs_tmp: Path | None = None
    writer: LogWriter | None = None
    out_parent = Path(os.path.abspath(args.out)).parent
    if args.logs:
        fd, name = tempfile.mkstemp(dir=out_parent, prefix=".stewart-logs.", suffix=".part")
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(name, 0o666 & ~umask)  # the mode a new file gets (mkstemp's is private)
        logs_tmp = Path(name)
        writer = LogWriter(logs_tmp)

    done: dict[int, RunSummary] = {}  # the runs finished so far, by index
    interrupt = _Interrupt()

    def on_run(index: int, run: RunSummary) -> None:
        with interrupt.hold():  # a run is in the table and its log in logs.parquet, or neither
            if writer is not None and run.result is not None:
                writer.write(index, run.result.data)
            run.result = None
            done[index] = run

    interrupt.install()
    try:
        start = time.perf_counter()
        try:
            with _backend(args) as client:
                run_many(
                    [sc for _, sc in points],
                    threads=args.threads,
                    progress=not args.quiet,
                    keep_logs=args.logs,
                    client=client,
                    chunk_size=args.chunk,
                    on_run=on_run,
                )
        except KeyboardInterrupt:
            if not interrupt.interrupted:
                raise  # not the sweep's Ctrl-C (before the runs began)
        wall = time.perf_counter() - start
        if writer is not None:
            writer.close()
            writer = None
        order = sorted(done)
        runs = [done[i] for i in order]
        interrupted = len(runs) < len(points)
        if interrupted and not runs:
            print(
                f"stewart: interrupted: no run of {len(points)} had completed; nothing written",
                file=sys.stderr,
            )
            return 130
        rows = table([points[i][0] for i in order], runs)
        record = {
            "scenario": base.source,
            "design": kind,
            **design,
            "backend": backend,
            "wall_time_s": wall,
            "interrupted": interrupted,
            "runs_planned": len(points),
            "runs": [
                {
                    "run": i,
                    "point": points[i][0],
                    "summary": r.summary,
                    "events": r.events,
                    "error": r.error,
                }
                for i, r in zip(order, runs, strict=True)
            ],
        }

        def write(folder: Path) -> list[Path]:
            written = [folder / "sweep.csv", folder / SWEEP_MARKER]
            write_table(rows, written[0])
            write_text(written[1], json.dumps(record, indent=1, default=str))
            if parquet:
                written.append(folder / "sweep.parquet")
                write_parquet(rows, written[-1], runs=order)
            if logs_tmp is not None:
                written.append(folder / "logs.parquet")
                os.replace(logs_tmp, written[-1])
            if args.figures and not interrupted:
                written += _figures(rows, kind, design, folder)
            return written

        # A second Ctrl-C is ignored here: it does not lose what the first one kept.
        for path in replace_folder(args.out, write, SWEEP_MARKER, inputs, args.force):
            print(f"wrote     {path}")
    finally:
        interrupt.uninstall()
        if writer is not None:
            writer.close()
        if logs_tmp is not None:
            logs_tmp.unlink(missing_ok=True)
    if interrupted:
        figures = "; no figures (--plot) for a part of the design" if args.figures else ""
        print(
            f"stewart: interrupted: {len(runs)} of {len(points)} runs completed, written to "
            f'{args.out} (sweep.json: "interrupted": true){figures}',
            file=sys.stderr,
        )
        return 130
    if not parquet:
        print(f"no sweep.parquet: {no_parquet}")
    failed = [r for r in runs if not r.ok]
    simulated = sum(float(sc.get("duration", 0.0)) for _, sc in points)
    print(
        f"{len(runs) - len(failed)} of {len(runs)} runs completed in {wall:.1f} s wall "
        f"({len(runs) / max(wall, 1e-9):.2f} runs/s, "
        f"{simulated / max(wall, 1e-9):.1f} simulated s per wall s)"
    )
    for r in failed:
        print(f"  failed: {r.error}")
    return 0 if not failed else 1


def _figures(
    rows: list[dict[str, Any]], kind: str, design: dict[str, Any], folder: Path
) -> list[Path]:
    """Write the figures that fit the design: a heat map, a scatter, the distributions."""
    from stewart.sweep.figures import plot_distributions, plot_grid, plot_scatter

    written = [plot_distributions(rows, folder / "distributions.png")]
    if kind == "grid":
        axes = design["axes"]
        numeric = [k for k, v in axes.items() if all(isinstance(x, (int, float)) for x in v)]
        if len(axes) == 2 and len(numeric) == 2:
            written.append(plot_grid(rows, numeric[0], numeric[1], folder / "sweep.png"))
    elif kind == "latin_hypercube" and len(design["ranges"]) >= 2:
        x, y = list(design["ranges"])[:2]
        written.append(plot_scatter(rows, x, y, folder / "samples.png"))
    return written
