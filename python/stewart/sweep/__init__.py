"""Many closed-loop runs in parallel: batches, parameter grids, samples and tuning studies.

The runs go to :class:`stewart._core.Batch`, which runs them on Rust worker threads (one per
core by default) while Python waits with its lock released, or to a Dask cluster in tasks of a
few runs each (:mod:`stewart.sweep.cluster`). Each finished log is summarized
(:func:`stewart.simulate.summarize`) and dropped unless asked to keep it, so a thousand runs
need the memory of the runs in flight, not of a thousand logs.

- :mod:`~stewart.sweep.design`: which runs (``grid``, ``latin_hypercube``, ``overrides``);
- :mod:`~stewart.sweep.runs`: running them (``run_many``);
- :mod:`~stewart.sweep.cluster`: the Dask backend (``connect``);
- :mod:`~stewart.sweep.table`: one row per run (``table``, CSV, Parquet, logs as Parquet);
- :mod:`~stewart.sweep.figures`: heat maps and distributions.

>>> from stewart.scenario import load_scenario
>>> from stewart.sweep import grid, run_many
>>> base = load_scenario("paper-1khz").set("duration", 0.5)
>>> axes = {"impedance.natural_frequency": [3.0, 5.0], "impedance.damping_ratio": [0.7]}
>>> points = grid(base, axes)
>>> runs = run_many([sc for _, sc in points], threads=2)
>>> [r.ok for r in runs]
[True, True]
"""

from stewart.sweep.design import (
    SECOND_ORDER_KEYS,
    apply_point,
    grid,
    latin_hypercube,
    latin_hypercube_unit,
    overrides,
)
from stewart.sweep.figures import plot_distributions, plot_grid, plot_scatter
from stewart.sweep.runs import RunSummary, run_many
from stewart.sweep.table import FIGURES, LogWriter, table, write_parquet, write_table

__all__ = [
    "FIGURES",
    "SECOND_ORDER_KEYS",
    "LogWriter",
    "RunSummary",
    "apply_point",
    "grid",
    "latin_hypercube",
    "latin_hypercube_unit",
    "overrides",
    "plot_distributions",
    "plot_grid",
    "plot_scatter",
    "run_many",
    "table",
    "write_parquet",
    "write_table",
]
