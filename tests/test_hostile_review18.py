"""Regressions of the eighteenth hostile review (the Python API embedded in a user's program)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from stewart import ArgumentTypeError, InputError, Scenario, ScenarioError, load_scenario, run
from stewart.sweep import run_many


def test_regression_a_missing_section_was_named_as_an_empty_field():
    # Before: "<scenario>: ``: missing field `controller`" (empty backquotes for the top level).
    with pytest.raises(ScenarioError) as info:
        run(Scenario({"duration": 0.1}, Path(".")))
    assert str(info.value) == "<scenario>: missing field `controller`"


@pytest.mark.parametrize(
    ("start", "end", "why"),
    [(-1.0, -0.5, "not in the run"), (-0.5, 0.1, "starts before the run")],
)
def test_regression_a_push_before_the_run_was_compared(start, end, why):
    # Before: a push over before 0 s reported the last sample's deviation (5e-17 m) against an
    # expected 0.176 m; one under way at 0 s a step response timed from its start at -0.5 s.
    sc = load_scenario("paper-1khz").set("duration", 0.3)
    sc.set("wrench", [{"start": start, "end": end, "value": [50.0, 0, 0, 0, 0, 0]}])
    assert run(sc).summary["pushes"] == [{"start_s": start, "end_s": end, "not_compared": why}]


def test_regression_a_tiny_chunk_never_ended_the_run(monkeypatch):
    # Before: t += 1e-20 left t at 0.0 (then below the next sample) for ever: run() hung.
    import stewart.simulate as simulate

    calls = []
    core = simulate.Simulation

    class Counted:
        def __init__(self, *args):
            self.sim = core(*args)

        def advance(self, until):
            calls.append(until)
            assert len(calls) < 1000, "the run does not advance"
            self.sim.advance(until)

        def __getattr__(self, name):
            return getattr(self.sim, name)

    monkeypatch.setattr(simulate, "Simulation", Counted)
    sc = load_scenario("paper-1khz").set("duration", 0.01)
    result = run(sc, chunk_s=1e-20)
    assert result.data.shape[0] == 11
    np.testing.assert_array_equal(result.data, run(sc).data)


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"threads": "2"}, ArgumentTypeError, "`threads` must be a whole number, got str"),
        ({"threads": None}, ArgumentTypeError, "`threads` must be a whole number, got NoneType"),
        ({"poll_s": -1.0}, InputError, "`poll_s` must be finite and > 0 s, got -1.0"),
        ({"poll_s": math.nan}, InputError, "`poll_s` must be finite and > 0 s, got nan"),
        ({"poll_s": "1"}, ArgumentTypeError, "`poll_s` must be a number, got str"),
    ],
)
def test_regression_run_many_arguments_raised_bare_errors(kwargs, error, words):
    # Before: a bare TypeError from `threads < 0`, and poll_s named as the core's `timeout`.
    sc = load_scenario("paper-1khz").set("duration", 0.01)
    with pytest.raises(error) as info:
        run_many([sc], **kwargs)
    assert str(info.value) == words


def test_regression_a_long_poll_s_raised_a_panic_exception():
    # Before: PanicException "cannot convert float seconds to Duration" (not an Exception).
    runs = run_many([load_scenario("paper-1khz").set("duration", 0.01)], threads=1, poll_s=1e30)
    assert runs[0].ok and runs[0].summary["samples"] == 11


@pytest.mark.parametrize(("scenarios", "words"), [("sc", "got Scenario"), ([1], "[0]` must")])
def test_regression_run_many_scenarios_of_the_wrong_type_raised_bare_errors(scenarios, words):
    # Before: "'Scenario' object is not iterable" (TypeError), "'int' object has no attribute
    # 'platform_path'" (AttributeError).
    sc = load_scenario("paper-1khz")
    with pytest.raises(ArgumentTypeError, match=re.escape(words)):
        run_many(sc if scenarios == "sc" else scenarios)
