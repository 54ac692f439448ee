"""Which runs a sweep makes: grids, Latin hypercube samples and lists of overrides.

Each design returns ``(point, scenario)`` pairs: the values the point sets (dotted field names
to values, the columns of the sweep's table) and the base scenario with them set.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from stewart._core import InputError, impedance_from_second_order
from stewart.scenario import Scenario

#: Grid keys that set the impedance through its second-order form (equation 41), per axis,
#: keeping each axis's stiffness (its static compliance).
SECOND_ORDER_KEYS = ("impedance.natural_frequency", "impedance.damping_ratio")

Point = dict[str, Any]


def apply_point(base: Scenario, point: Point) -> Scenario:
    """Return a copy of ``base`` with the point's fields set.

    Parameters
    ----------
    base : Scenario
        Not changed.
    point : dict
        Dotted field name to value; ``impedance.natural_frequency`` (rad/s) and
        ``impedance.damping_ratio`` set mass and damping of every axis from equation (41),
        keeping its stiffness: ``M = K / w^2``, ``C = 2 xi sqrt(K M)``.

    Returns
    -------
    Scenario
        The new scenario.

    Raises
    ------
    InputError
        If a second-order key meets an axis without stiffness.
    ScenarioError
        If a field's path goes through a value that is not a table.
    """
    sc = base.copy()
    for name, value in point.items():
        if name not in SECOND_ORDER_KEYS:
            sc.set(name, value)
    if any(k in point for k in SECOND_ORDER_KEYS):
        _set_second_order(sc, point)
    return sc


def grid(base: Scenario, axes: dict[str, list[Any]]) -> list[tuple[Point, Scenario]]:
    """Return the Cartesian product of field values, as ``(point, scenario)`` pairs.

    Parameters
    ----------
    base : Scenario
        The scenario every point starts from (not changed).
    axes : dict
        Dotted field name to the list of its values (see :func:`apply_point` for the two
        second-order keys).

    Returns
    -------
    list of (dict, Scenario)
        Each point's values and its scenario.

    Raises
    ------
    InputError
        If an axis has no values, or a second-order key meets an axis without stiffness.
    """
    for name, values in axes.items():
        if not isinstance(values, (list, tuple)) or not values:
            raise InputError(f"grid axis {name!r} needs a non-empty list of values")
    names = list(axes)
    points = [
        dict(zip(names, combo, strict=True))
        for combo in itertools.product(*(axes[n] for n in names))
    ]
    return [(p, apply_point(base, p)) for p in points]


def latin_hypercube_unit(n: int, dimensions: int, seed: int) -> np.ndarray:
    """Return ``n`` points of a Latin hypercube in ``[0, 1)^dimensions``.

    Each dimension is cut into ``n`` equal strata and holds exactly one point in each, at a
    uniform random place within it; the strata are paired across dimensions by independent
    random permutations (McKay, Beckman and Conover, 1979). The same seed gives the same
    points (numpy's PCG64), whatever else is installed.

    Parameters
    ----------
    n : int
        Points (> 0).
    dimensions : int
        Dimensions (> 0).
    seed : int
        Seed of the random generator.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, dimensions)``.

    Raises
    ------
    InputError
        If ``n`` or ``dimensions`` is not positive.
    """
    if n <= 0 or dimensions <= 0:
        raise InputError(
            f"a Latin hypercube needs samples > 0 and fields > 0, got {n} and {dimensions}"
        )
    rng = np.random.default_rng(seed)
    strata = np.column_stack([rng.permutation(n) for _ in range(dimensions)])
    return (strata + rng.random((n, dimensions))) / n


def latin_hypercube(
    base: Scenario, ranges: dict[str, tuple[float, float]], n: int, seed: int = 0
) -> list[tuple[Point, Scenario]]:
    """Return ``n`` random points spread over the ranges by a Latin hypercube.

    Parameters
    ----------
    base : Scenario
        The scenario every point starts from (not changed).
    ranges : dict
        Dotted field name to ``(low, high)``; each value is drawn in ``[low, high)``.
    n : int
        Points.
    seed : int
        Seed of the sample (not of the runs' noise: that is ``plant.seed``).

    Returns
    -------
    list of (dict, Scenario)
        Each point's values and its scenario.

    Raises
    ------
    InputError
        If a range is not two finite numbers ``low <= high``, or ``n <= 0``.
    """
    for name, bounds in ranges.items():
        ok = isinstance(bounds, (list, tuple)) and len(bounds) == 2
        if not ok or not all(_finite_number(b) for b in bounds) or bounds[0] > bounds[1]:
            raise InputError(
                f"sample range {name!r}: expected (low, high) finite, low <= high, got {bounds!r}"
            )
    names = list(ranges)
    unit = latin_hypercube_unit(n, len(names), seed)
    lows = np.array([float(ranges[k][0]) for k in names])
    highs = np.array([float(ranges[k][1]) for k in names])
    values = lows + unit * (highs - lows)
    points = [{k: float(v) for k, v in zip(names, row, strict=True)} for row in values]
    return [(p, apply_point(base, p)) for p in points]


def overrides(base: Scenario, items: list[Point]) -> list[tuple[Point, Scenario]]:
    """Return one scenario per table of overrides, as ``(point, scenario)`` pairs.

    Parameters
    ----------
    base : Scenario
        The scenario every point starts from (not changed).
    items : list of dict
        Each a table of dotted field names to values (the fields may differ between items).

    Returns
    -------
    list of (dict, Scenario)
        Each item and its scenario.

    Raises
    ------
    InputError
        If the list is empty or an item is not a table of dotted names.
    """
    if not isinstance(items, list) or not items:
        raise InputError("overrides: expected a non-empty list of tables")
    for i, item in enumerate(items):
        if not isinstance(item, dict) or not all(isinstance(k, str) and k for k in item):
            raise InputError(
                f"overrides[{i}]: expected a table of dotted field names, got {type(item).__name__}"
            )
    return [(dict(item), apply_point(base, item)) for item in items]


def _finite_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _set_second_order(sc: Scenario, point: Point) -> None:
    stiffness = [float(k) for k in sc.get("impedance.stiffness")]
    mass = [float(m) for m in sc.get("impedance.mass")]
    damping = [float(c) for c in sc.get("impedance.damping")]
    new_mass, new_damping = [], []
    for axis, (k, m, c) in enumerate(zip(stiffness, mass, damping, strict=True)):
        if k <= 0.0:
            raise InputError(
                f"impedance axis {axis}: a natural frequency needs stiffness > 0 (got {k})"
            )
        w = float(point.get("impedance.natural_frequency", math.sqrt(k / m)))
        xi = float(point.get("impedance.damping_ratio", c / (2.0 * math.sqrt(k * m))))
        m_new, c_new, _ = impedance_from_second_order(w, xi, 1.0 / k)
        new_mass.append(m_new)
        new_damping.append(c_new)
    sc.set("impedance.mass", new_mass).set("impedance.damping", new_damping)
