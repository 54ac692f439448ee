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


@pytest.fixture(scope="module")
def held_recording():
    """push.toml's run (the platform held at home, two pushes) as a recording, with the
    applied force and the platform."""
    import numpy as np

    from stewart.simulate import recording_from_result

    sc = load_scenario("push")
    res = run(sc)
    applied = np.column_stack([res.column(f"applied_{a}_n") for a in ("fx", "fy", "fz")])
    return recording_from_result(res), applied, sc.platform()


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_regression_offline_a_push_on_a_platform_held_still_was_learnt_as_friction(
    held_recording, method
):
    # `stewart estimate` on push.toml's recording: the adaptation (on by default offline too)
    # learnt the pushes' yield as friction and offsets, a bias of -38 to -40 N in fx during the
    # pushes against -1.4 N with it off. With the recording's reference (its ref_* columns) it
    # learns, as in the loop, only what the reference moves; without, as before, unless the
    # push test (controller::freeze) holds the pushes out, which it now does here too.
    import dataclasses

    import numpy as np

    from stewart.recording import estimate

    rec, applied, platform = held_recording
    contact = np.linalg.norm(applied, axis=1) > 1e-9
    bias = {}
    noref = dataclasses.replace(rec, reference=None)
    for label, r, adapt, settings in (
        ("ref", rec, True, {"push_level": 0.0}),
        ("noref", noref, True, {"push_level": 0.0}),
        ("noref_push_test", noref, True, {}),
        ("off", rec, False, {}),
    ):
        kw = {"adaptation": settings} if adapt and settings else {"adapt": adapt}
        w = estimate(platform, r, method=method, **kw).wrench
        bias[label] = float((w[contact, 0] - applied[contact, 0]).mean())
    assert abs(bias["ref"]) < 3.0 and abs(bias["ref"] - bias["off"]) < 0.5, bias
    assert bias["noref"] < -20.0, bias  # the reference is what tells a yield from free motion
    if method == "kalman":
        # Its reported deviation, and so the push test's floor, is above this push
        # (docs/estimation.md, "A push below the freeze level"): learnt as before.
        assert bias["noref_push_test"] < -20.0, bias
    else:
        assert abs(bias["noref_push_test"] - bias["off"]) < 1.0, bias


def test_a_bad_reference_offline_is_refused_naming_it(held_recording):
    import numpy as np

    import stewart
    from stewart.recording import estimate_wrench

    rec, _, platform = held_recording
    args = (platform, rec.time, rec.leg_lengths, rec.currents)
    with pytest.raises(stewart.InputError, match=r"`reference` must be \(n, 6\)"):
        estimate_wrench(*args, reference=rec.reference[:-1])
    bad = rec.reference.copy()
    bad[5, 2] = np.nan
    with pytest.raises(stewart.InputError, match="`reference` must be finite"):
        estimate_wrench(*args, reference=bad)
