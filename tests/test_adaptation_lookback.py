"""The adaptation's look-back (`estimator.adaptation.lookback`, issue 11).

On a machine at rest nothing excites the friction terms, so when a push came, its first samples
(the estimate still rising through its filter towards the freeze level while the legs began to
yield) were the most excited the adaptation had seen and it learnt them: on the paper's 50 Hz
scenario held at one pose with a quiet current sensor, 3.0-4.6 N per leg by the push's end, and
the z push read 6-12 % shorter than with the adaptation off (with the reference platform's
0.03 A it depends on the noise: the kalman method learnt 4.5 N, the others nothing). A free
sample is now learnt from only once the look-back has passed (at 50 Hz at least 20 periods,
0.4 s), and a freeze that long discards what waits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import reference_with_current_sensor

from stewart.scenario import load_scenario
from stewart.simulate import SimulationResult, run

AT_REST = {"kind": "constant", "value": 1.6}


def _learnt_n(res: SimulationResult) -> float:
    """The largest Coulomb or offset correction learnt by the push's end, N (after it, the
    platform's return is free motion the adaptation may learn from)."""
    end = res.summary["pushes"][0]["end_s"]
    i = int(np.searchsorted(res.column("time_s"), end - 0.05))
    names = [n for n in res.columns if n.startswith(("adapt_coulomb_", "adapt_offset_"))]
    return float(max(abs(res.column(n)[i]) for n in names))


def _push_z(res: SimulationResult) -> float:
    push = res.summary["pushes"][0]
    return push["z_deviation_m"] / push["z_expected_m"] - 1.0


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_regression_a_push_on_a_machine_at_rest_was_learnt_as_friction_and_offset(
    tmp_path: Path, method: str
) -> None:
    sc = (
        load_scenario("paper")
        .set("platform", str(reference_with_current_sensor(tmp_path, 0.0)))
        .set("reference.z", AT_REST)
        .set("estimator.method", method)
    )
    with_lookback = run(sc)
    without = run(sc.set("estimator.adaptation.lookback", 0.0))
    off = run(sc.set("estimator.adaptation.enabled", False))
    # Without the look-back the push's onset was learnt (1-4.6 N per leg); with it, nothing
    # the machine at rest could not reveal. Since the loop learns only legs the reference
    # moves (tests/test_adaptation_commanded.py), a platform held at one pose learns nothing
    # with or without it: the look-back is left for a push on a moving reference.
    assert _learnt_n(without) < 0.1
    assert _learnt_n(with_lookback) < 0.1
    # So the push reads as it does with no adaptation at all.
    assert abs(_push_z(with_lookback) - _push_z(off)) < 0.01
    assert abs(_push_z(without) - _push_z(off)) < 0.01


@pytest.mark.parametrize(
    ("key", "value", "says"),
    [
        ("reference_speed", float("inf"), "= inf: must be <= 10 m/s"),
        ("warmup", float("inf"), "= inf: must be < 1e9 s"),
        ("settle", float("inf"), "= inf: must be < 1e9 s"),
        ("lookback", 6.0, "must be <= time_constant / 10"),
    ],
)
def test_regression_settings_that_are_no_value_here_ran_silently(
    key: str, value: float, says: str
) -> None:
    # Hostile review: `reference_speed = inf` gave NaN corrections and a supervisor that reset
    # every sample, exit 0; `warmup = inf` kept compliance off for the whole run; a 6 s
    # look-back (at the 10 s window) stopped paper-mismatch at its push.
    import stewart

    sc = load_scenario("paper").set(f"estimator.adaptation.{key}", value)
    with pytest.raises(stewart.StewartError, match=f"estimator.adaptation.{key}") as err:
        run(sc)
    assert says in str(err.value)


def test_regression_a_tap_on_a_machine_at_rest_was_learnt_from_its_tail() -> None:
    # A 0.2 s tap at 50 Hz was shorter than the 0.4 s look-back there and counted as a noise
    # peak: no settle time after it, and the estimate's tail after it was learnt (hostile
    # review: 33-93 N s/m and 5-8 N per leg). Now a freeze shorter than the look-back is
    # followed by a pause as long as itself and the look-back (0.7 s here): nothing is learnt
    # until the tail has decayed. (What the tap's onset taught stays: at 50 Hz the noise alone
    # freezes the adaptation for up to 260 ms, so a tap this short is not told from it: here
    # up to 3.1 N of offset.)
    sc = load_scenario("paper").set("reference.z", AT_REST)
    sc.set("wrench", [{"start": 6.0, "end": 6.2, "value": [100.0, 0.0, -50.0, 0.0, 0.0, 0.0]}])
    res = run(sc.set("duration", 7.0))
    names = [n for n in res.columns if n.startswith("adapt_")]
    t = res.column("time_s")
    paused = (t > 6.0) & (t < 6.75)
    assert paused.any()

    def most(kind: str) -> float:
        return max(float(np.abs(res.column(n)[paused]).max()) for n in names if kind in n)

    # Before: 54 N s/m and 5.5 N on this seed and method.
    assert most("viscous") < 10.0 and most("offset") < 4.0


def test_regression_at_50_hz_the_noise_froze_the_adaptation_offline() -> None:
    # The freeze level was a fixed 30 N. Offline at 50 Hz the momentum and Kalman estimates'
    # own noise (fz about 25 N rms) crossed it every few samples, and each freeze paused the
    # learning for its length and the look-back (0.4 s there): on paper.toml in position mode
    # the push read as with the adaptation off (momentum 11.2 N of bias against 11.2 N, Kalman
    # 10.1 against 10.2). The freeze levels are now, like the contact level, at least three of
    # the estimate's own deviations.
    from stewart.recording import estimate
    from stewart.simulate import recording_from_result

    sc = load_scenario("paper").set("controller.compliance", False)
    res = run(sc)
    rec = recording_from_result(res)
    applied = np.column_stack([res.column(f"applied_{c}_n") for c in ("fx", "fy", "fz")])
    # The momentum observer at 50 rad/s, offline's default then (the loop's 0.15 / period,
    # 7.5 rad/s, is offline's default now: its estimate's noise stays below 30 N).
    for method, extra in (("momentum", {"bandwidth": 50.0}), ("kalman", {})):
        bias = {}
        for name, kw in (("adapted", {}), ("off", {"adapt": False})):
            est = estimate(sc.platform(), rec, method=method, **extra, **kw)
            push = (np.linalg.norm(applied, axis=1) > 1e-9) & est.valid
            bias[name] = float(np.abs((est.wrench[:, :3] - applied)[push].mean(axis=0)).max())
        # Measured after: 4.8 / 11.2 N (momentum), 5.8 / 10.2 N (Kalman).
        assert bias["adapted"] < 0.7 * bias["off"], (method, bias)
