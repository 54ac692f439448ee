"""Which runs a sweep makes: grids, Latin hypercube samples and lists of overrides.

Each design returns ``(point, scenario)`` pairs: the values the point sets (dotted field names
to values, the columns of the sweep's table) and the base scenario with them set.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, TypeGuard

import numpy as np

from stewart._core import (
    ArgumentTypeError,
    InputError,
    StewartError,
    impedance_from_second_order,
    impedance_to_second_order,
)
from stewart.scenario import Scenario

#: Grid keys that set the impedance through its second-order form (equation 41), per axis,
#: keeping each axis's stiffness (its static compliance).
SECOND_ORDER_KEYS = ("impedance.natural_frequency", "impedance.damping_ratio")

#: The fields each second-order key sets: a point may not set them directly as well.
SECOND_ORDER_SETS = {
    "impedance.natural_frequency": ("impedance.mass", "impedance.damping"),
    "impedance.damping_ratio": ("impedance.damping",),
}

MAX_SAMPLES = 100_000
"""The most points of a Latin hypercube (and runs of one sweep's design): more is refused."""

Point = dict[str, Any]


def check_second_order(names: list[str] | tuple[str, ...], where: str = "") -> None:
    """Refuse names that set an impedance field both directly and by a second-order key.

    ``impedance.natural_frequency`` sets ``impedance.mass`` and ``impedance.damping``,
    ``impedance.damping_ratio`` sets ``impedance.damping``: either next to the field it sets
    (or the whole ``impedance`` table) would report a value the run did not use.

    Raises
    ------
    InputError
        Naming both fields, after ``where`` (``"overrides[2]: "``).
    """
    for key, fields in SECOND_ORDER_SETS.items():
        if key not in names:
            continue
        for name in names:
            if name in fields or name == "impedance":
                sets = " and ".join(f"`{f}`" for f in fields)
                raise InputError(
                    f"{where}`{name}` and `{key}` both set in one point: `{key}` sets {sets} "
                    "from the stiffness; give one or the other"
                )


def _second_order_value(name: str, value: object) -> float:
    """Return a second-order key's value as a float, or raise InputError naming the key."""
    what = "rad/s, > 0" if name == "impedance.natural_frequency" else ">= 0"
    if not _finite_number(value):
        raise InputError(f"`{name}`: expected a finite number ({what}), got {value!r}")
    return float(value)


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
        If a second-order key meets an axis without stiffness, has a value that is not a
        number, or is set next to a field it sets (``impedance.mass``, ``impedance.damping``).
    ScenarioError
        If a field's path goes through a value that is not a table.
    """
    check_second_order(list(point))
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
    check_second_order(names, "grid: ")
    runs = math.prod(len(v) for v in axes.values())
    if runs > MAX_SAMPLES:
        raise InputError(f"grid: {runs} points, at most {MAX_SAMPLES} in one sweep")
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
    ArgumentTypeError
        If ``n``, ``dimensions`` or ``seed`` is not an integer.
    InputError
        If ``n`` or ``dimensions`` is not positive, ``n`` is over :data:`MAX_SAMPLES`, or
        ``seed`` is negative.
    """
    for arg, value in (("n", n), ("dimensions", dimensions), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ArgumentTypeError(f"`{arg}` must be an integer, got {type(value).__name__}")
    if n <= 0 or dimensions <= 0:
        raise InputError(
            f"a Latin hypercube needs samples > 0 and fields > 0, got {n} and {dimensions}"
        )
    if n > MAX_SAMPLES:
        raise InputError(f"a Latin hypercube of {n} samples: at most {MAX_SAMPLES}")
    if seed < 0:
        raise InputError(f"a Latin hypercube's seed must be >= 0, got {seed}")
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
    ArgumentTypeError
        If ``n`` or ``seed`` is not an integer.
    InputError
        If a range is not two finite numbers ``low <= high``, ``n <= 0`` or over
        :data:`MAX_SAMPLES`, ``seed < 0``, or a second-order key meets a field it sets.
    """
    for name, bounds in ranges.items():
        ok = isinstance(bounds, (list, tuple)) and len(bounds) == 2
        if not ok or not all(_finite_number(b) for b in bounds) or bounds[0] > bounds[1]:
            raise InputError(
                f"sample range {name!r}: expected (low, high) finite, low <= high, got {bounds!r}"
            )
    names = list(ranges)
    check_second_order(names, "sample: ")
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
        check_second_order(list(item), f"overrides[{i}]: ")
    if len(items) > MAX_SAMPLES:
        raise InputError(f"overrides: {len(items)} tables, at most {MAX_SAMPLES} in one sweep")
    out = []
    for i, item in enumerate(items):
        try:
            out.append((dict(item), apply_point(base, item)))
        except StewartError as exc:
            raise type(exc)(f"overrides[{i}]: {exc}") from None
    return out


def _finite_number(x: object) -> TypeGuard[int | float]:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _set_second_order(sc: Scenario, point: Point) -> None:
    w_key, xi_key = SECOND_ORDER_KEYS
    w_given = _second_order_value(w_key, point[w_key]) if w_key in point else None
    xi_given = _second_order_value(xi_key, point[xi_key]) if xi_key in point else None
    try:
        stiffness, mass, damping = (
            [float(v) for v in sc.get(f"impedance.{f}")] for f in ("stiffness", "mass", "damping")
        )
    except (TypeError, ValueError):
        raise InputError(
            f"`{w_key}` and `{xi_key}` need impedance.mass, damping and stiffness of six "
            "numbers each"
        ) from None
    new_mass, new_damping = [], []
    for axis, (k, m, c) in enumerate(zip(stiffness, mass, damping, strict=True)):
        if not k > 0.0 or not m > 0.0:
            raise InputError(
                f"impedance axis {axis}: the second-order form needs stiffness > 0 and "
                f"mass > 0 (got {k}, {m})"
            )
        try:
            w_axis, xi_axis, _ = impedance_to_second_order(m, c, k)
            w = w_axis if w_given is None else w_given
            xi = xi_axis if xi_given is None else xi_given
            m_new, c_new, _ = impedance_from_second_order(w, xi, 1.0 / k)
        except StewartError as exc:
            raise InputError(f"impedance axis {axis}: {exc}") from None
        if w_given is None:
            m_new = m  # the mass the point (or the base) gave, not its round trip through w
        new_mass.append(m_new)
        new_damping.append(c_new)
    sc.set("impedance.mass", new_mass).set("impedance.damping", new_damping)
