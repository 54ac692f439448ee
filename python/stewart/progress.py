"""One progress bar for every long job (a run, a sweep), on standard error, with rate and ETA.

It is tqdm's (a small pure-Python base dependency, no dependencies of its own on Linux):
``Progress`` only fixes how the command line draws it, so a run and a sweep look the same.
"""

from __future__ import annotations

import sys
from types import TracebackType
from typing import Any

from stewart.extras import require


class Progress:
    """A progress bar over ``total`` units, or nothing when ``enabled`` is false.

    Parameters
    ----------
    total : float
        The units of the whole job (runs, simulated seconds).
    unit : str
        The unit's name, shown with the rate (``runs/s``).
    enabled : bool
        Draw it; when false every method does nothing.
    description : str
        Text before the bar.

    Examples
    --------
    >>> with Progress(3, "runs", enabled=False) as bar:
    ...     bar.update(1)
    """

    def __init__(
        self, total: float, unit: str, enabled: bool = True, description: str = ""
    ) -> None:
        self._bar: Any = None
        if enabled:
            tqdm = require("tqdm").tqdm
            # Whole units as counted; a fraction (simulated seconds) to two decimals.
            counts = "{n_fmt}/{total_fmt}" if isinstance(total, int) else "{n:.2f}/{total:.2f}"
            self._bar = tqdm(
                total=total,
                unit=unit,
                desc=description or None,
                file=sys.stderr,
                dynamic_ncols=True,
                smoothing=0.1,
                bar_format="{desc}{percentage:3.0f}%|{bar}| " + counts + " {unit} "
                "[{elapsed}<{remaining}, {rate_fmt}{postfix}]",
            )

    def update(self, n: float = 1) -> None:
        """Advance by ``n`` units."""
        if self._bar is not None:
            self._bar.update(n)

    def advance_to(self, done: float) -> None:
        """Advance to ``done`` units of the total (never backwards)."""
        if self._bar is not None and done > self._bar.n:
            self._bar.update(done - self._bar.n)

    def note(self, text: str) -> None:
        """Show ``text`` after the bar (failed runs so far, say)."""
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def close(self) -> None:
        """Finish the bar (its last state stays on the terminal)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
