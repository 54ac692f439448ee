"""The online adaptation learns only from motion the reference commands
(``adaptation::Adaptation::update_with_split``): a platform held at one pose and pushed yields
as the admittance says, on the shipped ``push.toml`` and on a machine unlike the reference."""

from __future__ import annotations

from pathlib import Path

import pytest

from stewart.scenario import load_scenario
from stewart.simulate import run

HALF = Path(__file__).resolve().parents[1] / "benches" / "machines" / "half.toml"


def _held_and_pushed(platform: str | None, force: float, method: str, adapt: bool):
    sc = load_scenario("push").set("estimator.method", method).set("duration", 9.0)
    if platform is not None:
        sc = sc.set("platform", platform)
    sc = sc.set("wrench", [{"start": 2.0, "end": 4.5, "value": [force, 0, 0, 0, 0, 0]}])
    sc = sc.set("estimator.adaptation.enabled", adapt)
    res = run(sc)
    return res.summary["pushes"][0], res.summary["return"], res.events


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
@pytest.mark.parametrize("force", [40.0, 60.0])
def test_regression_a_push_on_a_platform_held_still_was_learnt_as_friction(method, force):
    # push.toml: the platform held at home; its legs moved only by the push's yield, and the
    # adaptation (nothing in its window yet) fitted the push as friction and offsets within a
    # fraction of a second: the first push (60 N, ramped) yielded 0.035 m against 0.10 m
    # without adaptation, 40 N about a third of its travel, and after the release the platform
    # settled 20-30 mm the wrong way (found twice: the lead's trace and the fourth hostile
    # review, on its own MuJoCo plant too).
    push, back, events = _held_and_pushed(None, force, method, True)
    off, _, _ = _held_and_pushed(None, force, method, False)
    assert [e[1] for e in events] == ["reset"]
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], rel=0.04)
    assert push["x_deviation_m"] == pytest.approx(off["x_deviation_m"], rel=0.01)
    assert abs(back["x_final_deviation_m"]) < 1e-3


def test_a_push_on_another_machine_held_still_yields_as_the_admittance_says():
    # The reference layout at half size (30 kg, its own friction and drives): the same.
    push, back, _ = _held_and_pushed(str(HALF), 20.0, "paper", True)
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], rel=0.05)
    assert abs(back["x_final_deviation_m"]) < 1e-3
