"""See a run move: Rerun (``stewart view``), an animation (``stewart animate``), MCAP export.

Each takes a run's folder, its ``log.csv``, a recording CSV (a machine's log) or a run in
memory (:class:`~stewart.simulate.SimulationResult`), and gets every position from the core
(:mod:`stewart.view.geometry`). Rerun needs ``pip install 'stewart[view]'``, MCAP
``pip install 'stewart[mcap]'``; the animation needs only the base install (MP4: ``ffmpeg``).

>>> from stewart.view import write_mcap  # doctest: +SKIP
>>> write_mcap("runs/paper", "paper.mcap")  # doctest: +SKIP
"""

from __future__ import annotations

from stewart.view.animate import write_animation
from stewart.view.geometry import Motion, load_motion
from stewart.view.mcap_export import write_mcap
from stewart.view.rerun_view import save_rrd, show
from stewart.view.source import Log, LogError, load_log

__all__ = [
    "Log",
    "LogError",
    "Motion",
    "load_log",
    "load_motion",
    "save_rrd",
    "show",
    "write_animation",
    "write_mcap",
]
