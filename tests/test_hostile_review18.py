"""Regressions of the eighteenth hostile review (the Python API embedded in a user's program)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stewart import Scenario, ScenarioError, load_scenario, run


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
