"""Optional dependencies: imported where needed, with a message saying what to install."""

from __future__ import annotations

import importlib
from types import ModuleType

from stewart._core import StewartError


class MissingDependencyError(StewartError):
    """An optional dependency is not installed; the message says what to install."""


def require(module: str, extra: str | None = None) -> ModuleType:
    """Import ``module``, or raise MissingDependencyError naming the package to install.

    Parameters
    ----------
    module : str
        The module, e.g. ``"pandas"``.
    extra : str, optional
        The extra of ``stewart`` that installs it (``pip install 'stewart[extra]'``); None for
        a base dependency (a broken install).

    Returns
    -------
    types.ModuleType
        The module.

    Raises
    ------
    MissingDependencyError
        If it cannot be imported.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        top = module.split(".")[0]
        how = (
            f"pip install 'stewart[{extra}]'"
            if extra
            else f"pip install {top} (or reinstall stewart)"
        )
        raise MissingDependencyError(f"{top} is not installed ({exc}); {how}") from None
