"""The ``stewart sweep`` command: its arguments, and the sweep it runs and writes."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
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
from stewart.sweep.design import (
    MAX_SAMPLES,
    Point,
    apply_point,
    check_second_order,
    grid,
    latin_hypercube,
    overrides,
)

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
        if name.strip() in axes:
            raise InputError(
                f"--vary {name.strip()}: given twice; give each field once, with all its values"
            )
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
        if name.strip() in ranges:
            raise InputError(f"--sample {name.strip()}: given twice; give each field once")
        ranges[name.strip()] = (lo, hi)
    return ranges


def _flatten(table: dict[str, Any], prefix: str = "") -> Point:
    """Return a nested table as dotted fields.

    A table with a ``kind`` (a reference axis's profile) is one value, which replaces the
    base's whole (merged field by field, a sine's ``offset`` was left in a constant and
    refused: a sweep could not switch an axis's kind).
    """
    out: Point = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and "kind" not in value:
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

            data = tomllib.loads(text)
            unknown = [k for k in data if k != "run"]
            if unknown:
                raise InputError(
                    f"--overrides {p}: unknown top-level "
                    + ("keys " if len(unknown) > 1 else "key ")
                    + ", ".join(f"`{k}`" for k in unknown)
                    + ": expected only [[run]] tables (a field for every run belongs in the "
                    "scenario)"
                )
            items = data.get("run")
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
        check_second_order(list(axes), "--vary: ")
        _check_points(base, [(f"--vary {k}={v!r}", {k: v}) for k, vs in axes.items() for v in vs])
        return "grid", {"axes": axes}, _prefixed("--vary", grid, base, axes)
    if args.sample:
        if args.samples is None or args.samples <= 0:
            raise InputError(f"--samples must be > 0 with --sample, got {args.samples}")
        if args.samples > MAX_SAMPLES:
            raise InputError(f"--samples {args.samples}: at most {MAX_SAMPLES} runs in one sweep")
        if args.seed < 0:
            raise InputError(f"--seed must be >= 0, got {args.seed}")
        ranges = parse_sample(args.sample)
        check_second_order(list(ranges), "--sample: ")
        checks = [(f"--sample {k}={b[0]!r}:{b[1]!r}", {k: v}) for k, b in ranges.items() for v in b]
        _check_points(base, checks)
        points = _prefixed("--sample", latin_hypercube, base, ranges, args.samples, args.seed)
        return (
            "latin_hypercube",
            {"ranges": ranges, "samples": args.samples, "seed": args.seed},
            points,
        )
    items = read_overrides(args.overrides)
    where = f"--overrides {args.overrides}"
    _check_points(base, [(f"{where}: overrides[{i}]", item) for i, item in enumerate(items)])
    return "overrides", {"overrides": items}, _prefixed(where, overrides, base, items)


def _prefixed(option: str, design: Any, *args: Any) -> list[tuple[Point, Scenario]]:
    """Run a design function; an error it raises names the option first."""
    try:
        points: list[tuple[Point, Scenario]] = design(*args)
    except StewartError as exc:
        raise InputError(f"{option}: {' '.join(str(exc).split())}") from None
    return points


_FIELD_ERROR = re.compile(r"^(?:scenario: )?(?:platform file: (?=`))?")
"""The core's words for a scenario field's error (not a platform file's): dropped."""


def _check_points(base: Scenario, points: list[tuple[str, Point]]) -> None:
    """Refuse a field the core does not know (or a bad value), naming the option and field.

    Each point (a ``--vary`` value, a ``--sample`` bound, an overrides table) is set on the
    base whole and its scenario built as a run's is (its platform files read once each).
    """
    platforms: dict[Path, Platform] = {}  # each platform file read once

    def platform(path: Path) -> Platform:
        if path not in platforms:
            platforms[path] = load_platform(path)
        return platforms[path]

    for label, point in points:
        try:
            sc = apply_point(base, point)
            machine = sc.plant_platform_path()
            model = platform(sc.platform_path())
            Simulation(model, sc.to_json(), None if machine is None else platform(machine))
        except StewartError as exc:
            message = _FIELD_ERROR.sub("", " ".join(str(exc).split()))
            if message.startswith(f"{base.source}: "):
                message = message[len(base.source) + 2 :]  # a field's error, not the file's
            raise InputError(f"{label}: {message}") from None


def _check_backend(args: argparse.Namespace) -> None:
    """Refuse bad backend options before anything is said or run (connect checks them too)."""
    from stewart.sweep.cluster import check_address

    if args.scheduler is not None and args.workers is not None:
        raise InputError("give one of --scheduler ADDRESS or --workers N")
    if args.workers is not None and args.workers <= 0:
        raise InputError(f"--workers must be > 0, got {args.workers}")
    if args.scheduler is not None:
        check_address(args.scheduler)
    if args.chunk is not None and args.scheduler is None and args.workers is None:
        raise InputError("--chunk is for a cluster: give --scheduler or --workers too")
    if args.chunk is not None and args.chunk <= 0:
        raise InputError(f"--chunk must be an integer > 0, got {args.chunk}")


_SCENARIO_INDEX = re.compile(r"^(?:scenario: )?(?:platform file: )?`?scenario (\d+)`?: ")


@contextlib.contextmanager
def _points_named(args: argparse.Namespace, points: list[tuple[Point, Scenario]]) -> Iterator[None]:
    """Say a scenario the core refuses (``scenario 3: ...``) as the design's point it is."""
    try:
        yield
    except StewartError as exc:
        message = " ".join(str(exc).split())
        m = _SCENARIO_INDEX.match(message)
        if m is None or int(m.group(1)) >= len(points):
            raise
        i = int(m.group(1))
        option = "--vary" if args.vary else "--sample" if args.sample else "--overrides"
        what = f"overrides[{i}]" if args.overrides else f"run {i}"
        fields = ", ".join(f"{k}={v!r}" for k, v in points[i][0].items())
        raise InputError(f"{option} {what} ({fields}): {message[m.end() :]}") from None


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
    a :meth:`hold`, so a finished run is recorded whole); later ones, and any once ``writing``
    is set, are ignored, so the runs so far are written whole. Only the main thread can take
    signals: elsewhere nothing changes.
    """

    def __init__(self) -> None:
        self.interrupted = False
        self._held = 0
        self._pending = False
        self._previous: Any = None
        self.writing = False

    def _handler(self, signum: int, frame: object) -> None:
        if self.interrupted or self.writing:
            return  # the sweep's results are being written: not lost to a Ctrl-C
        self.interrupted = True
        if self._held:
            self._pending = True
        else:
            raise KeyboardInterrupt

    def install(self) -> None:
        """Take SIGINT with this handler (in the main thread; elsewhere nothing changes)."""
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
            return  # started with Ctrl-C ignored (a background job, nohup): left so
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
    from stewart.outputs import OutputError, check_folder, json_text, replace_folder, write_text
    from stewart.scenario import load_scenario
    from stewart.sweep.runs import RunSummary, run_many
    from stewart.sweep.table import LogWriter, table, write_parquet, write_table

    base = load_scenario(args.scenario)
    if args.overrides:
        inputs = [*inputs, Path(args.overrides)]
    check_folder(args.out, SWEEP_MARKER, inputs, force=args.force)
    if args.threads < 0:
        raise InputError(f"--threads must be >= 0, got {args.threads}")
    _check_backend(args)
    kind, design, points = _design(args, base)
    # Every point's own files too (a `platform` an override names): none may be in --out.
    inputs, seen = list(inputs), set(inputs)
    for _, sc in points:
        for f in sc.files():
            if f not in seen:
                seen.add(f)
                inputs.append(f)
    check_folder(args.out, SWEEP_MARKER, inputs, force=args.force)
    if args.logs:
        require("pyarrow.parquet", "parquet")
    try:
        require("pyarrow.parquet", "parquet")
        parquet = True
    except StewartError as exc:
        parquet, no_parquet = False, str(exc)
    backend = "threads" if args.scheduler is None and args.workers is None else "dask"
    print(f"scenario  {base.source}: {len(points)} runs ({kind}, {backend})")
    logs_tmp: Path | None = None
    writer: LogWriter | None = None
    out_parent = Path(os.path.abspath(args.out)).parent
    if args.logs:
        try:  # the folder --out goes into, as writing the sweep's folder creates it
            out_parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"--out {args.out}: cannot create {out_parent}: {exc}") from None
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
            with _backend(args) as client, _points_named(args, points):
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
        interrupt.writing = True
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
            write_text(written[1], json_text(record, indent=1))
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
