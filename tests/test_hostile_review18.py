"""Regressions of the eighteenth hostile review (the Python API embedded in a user's program)."""

from __future__ import annotations

from pathlib import Path

import pytest

from stewart import Scenario, ScenarioError, run


def test_regression_a_missing_section_was_named_as_an_empty_field():
    # Before: "<scenario>: ``: missing field `controller`" (empty backquotes for the top level).
    with pytest.raises(ScenarioError) as info:
        run(Scenario({"duration": 0.1}, Path(".")))
    assert str(info.value) == "<scenario>: missing field `controller`"
