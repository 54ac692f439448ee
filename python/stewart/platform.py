"""Platform files: find the shipped presets and load a platform from a TOML file."""

from __future__ import annotations

import os
from pathlib import Path

from stewart._core import Platform, PlatformFileError, StewartError
from stewart.outputs import as_path, read_text

_PRESETS = Path(__file__).resolve().parent / "presets"


def preset_path(name: str) -> Path:
    """Return the path of a shipped platform preset.

    Parameters
    ----------
    name : str
        Preset name without extension, e.g. ``"reference"``.

    Returns
    -------
    pathlib.Path
        The preset's TOML file.

    Raises
    ------
    PlatformFileError
        If no preset has that name.
    """
    return shipped_file(_PRESETS, name, "preset")


def shipped_file(folder: Path, name: str, kind: str) -> Path:
    """Return ``folder/name.toml``, or raise PlatformFileError listing what ``kind`` exists."""
    path = folder / f"{name}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in folder.glob("*.toml"))
        raise PlatformFileError(f"no {kind} named {name!r}; {kind}s: {', '.join(known)}")
    return path


def named_file(source: str | os.PathLike[str], folder: Path, kind: str) -> Path:
    """Return the file a source names: the path itself, or a shipped file of that name.

    Parameters
    ----------
    source : str or os.PathLike
        A path, or the name (no suffix) of a file shipped in ``folder``.
    folder : pathlib.Path
        Where the shipped files are.
    kind : str
        What they are (``"preset"``), for messages.

    Returns
    -------
    pathlib.Path
        The file to read.

    Raises
    ------
    ArgumentTypeError
        If ``source`` is not a str or path.
    PlatformFileError
        If it is a name without a suffix that is neither a file nor shipped.
    """
    path = as_path(source, "source")
    if not path.suffix and not path.exists():
        return shipped_file(folder, str(source), kind)
    return path


def platform_file(source: str | os.PathLike[str]) -> Path:
    """Return the file a platform source names (see :func:`named_file`): a path or a preset."""
    return named_file(source, _PRESETS, "preset")


def load_platform(source: str | os.PathLike[str]) -> Platform:
    """Load and validate a platform file.

    Parameters
    ----------
    source : str or os.PathLike
        Path of a TOML platform file, or the name of a shipped preset (``"reference"``).

    Returns
    -------
    Platform
        The validated model.

    Raises
    ------
    PlatformFileError
        If the file cannot be read or parsed, or a field is missing, unknown or of the wrong
        type; the message starts with the path and names the field.
    ParameterError
        If a value breaks a rule (names the field, the value and the rule).
    ArgumentTypeError
        If ``source`` is not a str or path.

    Examples
    --------
    >>> import stewart
    >>> p = stewart.load_platform("reference")
    >>> round(float(p.min_length), 2), round(float(p.max_length), 2)
    (1.2, 2.2)
    """
    path = platform_file(source)
    text = read_text(path, PlatformFileError)
    try:
        return Platform.from_toml(text)
    except StewartError as exc:
        raise type(exc)(f"{path}: {exc}") from None
