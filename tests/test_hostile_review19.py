"""Regressions of the nineteenth hostile review (drives that filter their reported current,
strict JSON, the sweep's table)."""

from __future__ import annotations

from stewart.sweep.table import POINT_UNITS


def test_regression_a_sweep_over_the_current_filter_or_lag_had_no_unit():
    # Before: plant.drive.current_filter and estimator.current_lag (both s, docs/formats.md)
    # were not in POINT_UNITS: a sweep over them wrote a unitless column in sweep.parquet.
    assert POINT_UNITS["plant.drive.current_filter"] == "s"
    assert POINT_UNITS["estimator.current_lag"] == "s"
