"""Where the command line writes: never onto an input, whole or not at all, errors not tracebacks.

Every file the ``stewart`` command writes goes through this module:

- :func:`refuse_inputs` refuses an output path that is one of the command's inputs (the same
  path, or the same file by :func:`os.path.samefile`: links included), or a folder to be
  replaced that holds one: the input's file, or any entry its path goes through as given (a
  symbolic link to it, a linked folder on the way; :func:`path_entries`), even with ``force``;
- :func:`write_file` writes a file next to its target and moves it into place when complete
  (:func:`os.replace`), so a failure leaves the old file as it was;
- :func:`replace_folder` does the same for a run's folder: it is written as a temporary folder
  beside the target and swapped in when complete. A non-empty folder that is not a previous
  run (no marker file, e.g. ``run.json``) is refused unless ``force``.

An output that cannot be written (a folder where a file is expected or the reverse, a parent
that is a file, a full disk, no permission) raises :class:`OutputError` naming the path.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import math
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from stewart._core import ArgumentTypeError, StewartError

PathLike = str | os.PathLike[str]


class OutputError(StewartError):
    """An output path cannot be written, or writing there would replace an input."""


def as_path(value: object, name: str) -> Path:
    """Return ``value`` as a path, or raise ArgumentTypeError naming the argument ``name``."""
    if isinstance(value, str | os.PathLike):
        try:
            return Path(value)
        except TypeError:
            pass
    raise ArgumentTypeError(
        f"`{name}` must be a path (str or os.PathLike), got {type(value).__name__}"
    )


def read_text(
    path: Path, error: type[Exception], label: str | None = None, encoding: str = "utf-8"
) -> str:
    """Return a file's text, or raise ``error`` saying ``LABEL: cannot read: WHY``.

    ``label`` defaults to the path; a file that is not text in ``encoding`` cannot be read
    either.
    """
    try:
        return path.read_text(encoding=encoding)
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path if label is None else label}: cannot read: {exc}") from exc


def as_paths(values: object, name: str) -> list[Path]:
    """Return an iterable of paths as a list, or raise ArgumentTypeError naming ``name``."""
    if isinstance(values, str | bytes | os.PathLike):
        raise ArgumentTypeError(f"`{name}` must be a list of paths, got {type(values).__name__}")
    if not isinstance(values, Iterable):
        raise ArgumentTypeError(f"`{name}` must be a list of paths, got {type(values).__name__}")
    return [as_path(v, f"{name}[{i}]") for i, v in enumerate(values)]


def same_file(a: PathLike, b: PathLike) -> bool:
    """Return whether two paths name the same file: equal resolved, or the same inode."""
    pa, pb = Path(a), Path(b)
    if pa.resolve() == pb.resolve():
        return True
    try:
        return os.path.samefile(pa, pb)
    except OSError:
        return False


def _inside(path: Path, folder: Path) -> bool:
    """Return whether ``path`` is in ``folder`` (at any depth) or is it."""
    p, f = path.resolve(), folder.resolve()
    return p == f or f in p.parents


_MAX_LINKS = 40
"""Links followed in one path, as the kernel does (ELOOP beyond)."""


def path_entries(path: PathLike) -> set[Path]:
    """Return every folder entry that opening ``path`` goes through, by its real location.

    Each component of the path as given (made absolute) is an entry: the component in its real
    parent folder. A component that is a symbolic link is one entry, and the path it points to
    is followed the same way, each of its components (links included) an entry too. The path
    as given (``..`` taken as written) and the file it names at the end (resolved) are in the
    set as well. Replacing a folder removes an input if it holds any of these.

    Parameters
    ----------
    path : str or os.PathLike
        A path as the user gave it.

    Returns
    -------
    set of pathlib.Path
        Absolute paths, their parent folders resolved.
    """
    given = as_path(path, "path")
    found = {Path(os.path.abspath(given)), given.resolve()}
    links = [0]

    def walk(cur: Path, parts: tuple[str, ...]) -> Path:
        for part in parts:
            if part in ("", "."):
                continue
            if part == "..":
                cur = cur.parent
                continue
            entry = cur / part
            found.add(entry)
            if links[0] < _MAX_LINKS and entry.is_symlink():
                links[0] += 1
                try:
                    target = Path(os.readlink(entry))
                except OSError:
                    cur = entry
                    continue
                if target.is_absolute():
                    cur = walk(Path(target.anchor), target.parts[1:])
                else:
                    cur = walk(cur, target.parts)
            else:
                cur = entry
        return cur

    if given.is_absolute():
        found.add(walk(Path(given.anchor), given.parts[1:]))
    else:
        found.add(walk(Path(os.getcwd()), given.parts))
    return found


def _holds(folder: Path, path: Path) -> bool:
    """Return whether replacing ``folder`` would remove ``path`` or an entry opening it needs.

    ``folder`` counts by every location it has (as given, its link, its target); ``path`` by
    :func:`path_entries`: the path as given, each component and link, and its target.
    """
    absolute = Path(os.path.abspath(folder))
    places = {folder.resolve(), absolute, absolute.parent.resolve() / absolute.name}
    entries = path_entries(path)
    return _inside(path, folder) or any(f in e.parents for e in entries for f in places)


def refuse_inputs(
    output: PathLike, inputs: Iterable[PathLike], what: str = "--out", folder: bool = False
) -> None:
    """Refuse an output that would replace an input.

    Parameters
    ----------
    output : str or os.PathLike
        The path the command is about to write.
    inputs : iterable of str or os.PathLike
        The files the command reads.
    what : str
        The option that named ``output``, for the message.
    folder : bool
        ``output`` is a folder that will be replaced: an input inside it is refused too, by
        the input's path as given as well as by the file it names: a link in the folder, or a
        folder link on the way to the input, is the input's too (:func:`path_entries`).

    Raises
    ------
    OutputError
        If ``output`` is an input, or (``folder``) holds one.
    """
    out = as_path(output, what)
    for s in as_paths(inputs, "inputs"):
        if same_file(out, s) or (folder and _holds(out, s)):
            verb = "holds the input" if folder and not same_file(out, s) else "is the input"
            raise OutputError(f"{what} {out}: {verb} {s}; refusing to overwrite an input")


def _parent(path: Path, what: str) -> Path:
    """Create the folder ``path`` goes into; OutputError if it cannot be."""
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{what} {path}: {parent} is not a folder") from None
    except OSError as exc:
        raise OutputError(f"{what} {path}: cannot create {parent}: {exc.strerror}") from None
    if not parent.is_dir():
        raise OutputError(f"{what} {path}: {parent} is not a folder")
    return parent


def _os_error(what: str, path: Path, exc: OSError) -> OutputError:
    reason = exc.strerror or str(exc)
    return OutputError(f"{what} {path}: cannot write: {reason}")


def check_file(path: PathLike, inputs: Iterable[PathLike] = (), what: str = "--out") -> Path:
    """Check, before any work, that a file can be written at ``path``; return it as a Path.

    Raises
    ------
    OutputError
        If ``path`` is an input, a folder, or goes into something that is not a folder.
    """
    p = as_path(path, what)
    refuse_inputs(p, inputs, what)
    if p.is_dir():
        raise OutputError(f"{what} {p}: is a folder; give a file name")
    _check_parents(p, what)
    return p


def _check_parents(p: Path, what: str) -> None:
    """Refuse a path whose nearest existing parent is not a folder."""
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"{what} {p}: {parent} is not a folder")
            return


TIME_FORMAT = "%.16g"
"""How the CSV writers write a time column: to the double's precision (an epoch time in s to
0.1 us; at ``%.10g`` 751 samples of 1.7e9 s wrote 16 distinct times: a hostile review)."""


def write_csv(
    path: PathLike,
    data: Any,
    header: Iterable[str],
    digits: int = 10,
    exact_time: bool = True,
) -> Path:
    """Write a table as CSV, whole or not at all (:func:`write_file`).

    One header line of ``header`` (names with units), then ``data``'s rows to ``digits``
    significant digits, the first column (time, s) to :data:`TIME_FORMAT` unless
    ``exact_time`` is false.
    """
    import numpy as np

    data = np.asarray(data, dtype=float)
    fmt = f"%.{digits}g"
    fmts = [TIME_FORMAT if exact_time else fmt] + [fmt] * (data.shape[1] - 1)
    line = ",".join(header)
    return write_file(
        path,
        lambda p: np.savetxt(p, data, delimiter=",", header=line, comments="", fmt=fmts),
    )


def write_file(
    path: PathLike,
    write: Callable[[Path], object],
    inputs: Iterable[PathLike] = (),
    what: str = "--out",
) -> Path:
    """Write a file whole or not at all: ``write(tmp)`` next to it, then moved into place.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder is created.
    write : callable
        Writes the contents to the path it is given.
    inputs : iterable of str or os.PathLike
        Files the command read: ``path`` must not be one of them.
    what : str
        The option that named ``path``, for messages.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputError
        If ``path`` is an input or a folder, its folder cannot be created, or writing fails
        (the old file, if any, is left as it was).
    """
    p = check_file(path, inputs, what)
    _check_callable(write)
    parent = _parent(p, what)
    try:
        mode = p.stat().st_mode if p.exists() else None
    except OSError:
        mode = None
    if mode is not None and not stat.S_ISREG(mode):
        # A device or a pipe (/dev/stdout): written in place, never replaced.
        try:
            write(p)
        except OSError as exc:
            raise _os_error(what, p, exc) from None
        return p
    fd, tmp_name = _mkstemp(parent, p, what)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        if mode is not None:
            os.chmod(tmp, stat.S_IMODE(mode))
        else:
            _default_mode(tmp)
        os.replace(tmp, p)
    except OSError as exc:
        raise _os_error(what, p, exc) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
    return p


def _check_callable(write: object) -> None:
    if not callable(write):
        raise ArgumentTypeError(f"`write` must be callable, got {type(write).__name__}")


def _mkstemp(parent: Path, p: Path, what: str) -> tuple[int, str]:
    try:
        return tempfile.mkstemp(dir=parent, prefix=f".{p.name}.", suffix=".part")
    except OSError as exc:
        raise _os_error(what, p, exc) from None


def _default_mode(path: Path) -> None:
    """Give a new file the mode ``open`` would (mkstemp makes it private)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def json_text(value: object, indent: int | None = 2) -> str:
    """Return ``value`` as strict JSON text (RFC 8259), ending in a newline.

    Python's :func:`json.dumps` writes a non-finite float as a bare ``NaN`` or ``Infinity``,
    which is not JSON: ``jq``, JavaScript's ``JSON.parse`` and most other readers refuse the
    whole file. Here a figure a run does not have (NaN: no sample outside contact, say) and a
    non-finite one are ``null``, the JSON for "no value". NumPy scalars and arrays are written
    as the numbers they hold, a path as its text; anything else JSON has no type for raises
    TypeError naming it.
    """
    return json.dumps(_plain(value), indent=indent, allow_nan=False) + "\n"


def _plain(value: object) -> object:
    """``value`` with every float finite or None, NumPy values as Python's, paths as text."""
    if isinstance(value, bool) or value is None or isinstance(value, str | int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {_key(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, datetime.date | datetime.time):  # TOML has them
        return value.isoformat()
    tolist = getattr(value, "tolist", None)  # a NumPy scalar or array
    if callable(tolist):
        return _plain(tolist())
    raise TypeError(f"json_text: {type(value).__name__} has no JSON form")


def _key(key: object) -> object:
    """Return a dict key as :func:`json.dumps` takes it.

    A path as its text, a NumPy scalar as Python's number (``json`` refuses ``numpy.int64``
    keys), a non-finite float as its text (``allow_nan=False`` refuses a NaN key, which is a
    string in the file all the same).
    """
    if isinstance(key, os.PathLike):
        return os.fspath(key)
    if not isinstance(key, str | int | float | bool) and key is not None:
        tolist = getattr(key, "tolist", None)
        if callable(tolist):
            key = tolist()
    if isinstance(key, float) and not math.isfinite(key):
        return str(key)
    return key


def write_text(
    path: PathLike, text: str, inputs: Iterable[PathLike] = (), what: str = "--out"
) -> Path:
    """Write text (UTF-8) whole or not at all; see :func:`write_file`."""
    if not isinstance(text, str):
        raise ArgumentTypeError(f"`text` must be a str, got {type(text).__name__}")
    return write_file(path, lambda p: p.write_text(text, encoding="utf-8"), inputs, what)


def check_folder(
    path: PathLike,
    marker: str,
    inputs: Iterable[PathLike] = (),
    force: bool = False,
    what: str = "--out",
) -> Path:
    """Check, before any work, that a run's folder may be (re)placed at ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        The folder.
    marker : str
        The file every run's folder holds (``run.json``): a folder with it is a previous run,
        replaced whole.
    inputs : iterable of str or os.PathLike
        Files the command reads: none may be in the folder.
    force : bool
        Replace a non-empty folder that is not a previous run.
    what : str
        The option that named ``path``, for messages.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputError
        If ``path`` is a file, holds an input, or is a non-empty folder without ``marker``
        (and not ``force``).
    """
    p = as_path(path, what)
    if not isinstance(marker, str) or not marker:
        raise ArgumentTypeError(f"`marker` must be a file name (str), got {type(marker).__name__}")
    refuse_inputs(p, inputs, what, folder=True)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{what} {p}: is a file, not a folder")
    _check_parents(p, what)
    if p.is_dir() and not force and not (p / marker).is_file():
        try:
            empty = not any(p.iterdir())
        except OSError as exc:
            raise OutputError(f"{what} {p}: cannot read the folder: {exc.strerror}") from None
        if not empty:
            raise OutputError(
                f"{what} {p}: the folder is not empty and is not a previous run (no {marker}); "
                "choose another folder or pass --force to replace it"
            )
    return p


def replace_folder(
    path: PathLike,
    write: Callable[[Path], list[Path]],
    marker: str,
    inputs: Iterable[PathLike] = (),
    force: bool = False,
    what: str = "--out",
) -> list[Path]:
    """Write a run's folder whole: ``write(tmp)`` into a folder beside it, then swapped in.

    A previous run in ``path`` is replaced only once the new one is complete; if writing fails,
    the previous run is left as it was and the temporary folder is removed.

    Parameters
    ----------
    path : str or os.PathLike
        The folder.
    write : callable
        Writes the files into the folder it is given; returns their paths.
    marker : str
        The file that marks a run's folder (see :func:`check_folder`); ``write`` must write it.
    inputs : iterable of str or os.PathLike
        Files the command read: none may be in the folder.
    force : bool
        Replace a non-empty folder that is not a previous run.
    what : str
        The option that named ``path``, for messages.

    Returns
    -------
    list of pathlib.Path
        The files written, in their final place.

    Raises
    ------
    OutputError
        See :func:`check_folder`; or writing failed (nothing replaced).
    """
    p = check_folder(path, marker, inputs, force, what)
    _check_callable(write)
    parent = _parent(p, what)
    try:
        tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{p.name}.", suffix=".part"))
    except OSError as exc:
        raise _os_error(what, p, exc) from None
    try:
        written = write(tmp)
        _default_dir_mode(tmp)
        old = None
        if p.exists():
            old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{p.name}.", suffix=".old"))
            os.rmdir(old)
            os.replace(p, old)
        try:
            os.replace(tmp, p)
        except OSError:
            if old is not None:
                os.replace(old, p)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        raise _os_error(what, p, exc) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return [p / f.relative_to(tmp) for f in written]


def _default_dir_mode(path: Path) -> None:
    """Give a new folder the mode ``mkdir`` would (mkdtemp makes it private)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o777 & ~umask)


IMAGE_SUFFIXES = (".png", ".pdf", ".svg")


def check_image(path: PathLike, inputs: Iterable[PathLike] = (), what: str = "--plot") -> Path:
    """Check an image path: a writable file whose suffix is a format the plots are written in.

    Raises
    ------
    OutputError
        As :func:`check_file`, or for a suffix other than ``.png``, ``.pdf`` or ``.svg``.
    """
    p = check_file(path, inputs, what)
    if p.suffix.lower() not in IMAGE_SUFFIXES:
        raise OutputError(
            f"{what} {p}: unknown image format {p.suffix or '(no suffix)'!r}; "
            f"use {', '.join(IMAGE_SUFFIXES)}"
        )
    return p
