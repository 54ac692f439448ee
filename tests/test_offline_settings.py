"""`stewart estimate` (``estimate_wrench``) set up as the loop is: the contact rule and every
``estimator.adaptation`` setting through the same front (``EstimatorSpec::observer_params``,
the section's reader), issue 11's offline part."""

from __future__ import annotations

import numpy as np
import pytest

import stewart
from stewart.cli import main
from stewart.recording import Recording, estimate, write_recording
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run

METHODS = ["paper", "momentum", "kalman"]


def _run(sc):
    res = run(sc)
    applied = np.column_stack([res.column(f"applied_{c}") for c in ("fx_n", "fy_n", "fz_n")])
    return recording_from_result(res), np.linalg.norm(applied, axis=1) > 1e-9, sc.platform()


@pytest.fixture(scope="module")
def paper_50hz():
    """The paper's 50 Hz scenario in position mode: its noise, its push at 6-8 s."""
    return _run(load_scenario("paper").set("controller.compliance", False))


@pytest.mark.parametrize("method", METHODS)
def test_regression_offline_contact_levels_ignored_the_estimate_noise_at_50_hz(paper_50hz, method):
    # Before: offline the contact levels were the fixed 10 / 5 N (the binding set
    # `contact_noise_sigmas = 0`), while the loop raises them to 3 sigma of the estimate. At
    # 50 Hz the force estimate's own noise is 15-30 N rms, and the flag was set in 52-93 % of
    # the free samples (707 of 751 samples in all for the momentum method).
    # The half second after the push is its tail: the momentum observer at the loop's 7.5 rad/s
    # (0.15 / period, the offline default too since the hostile review) takes three of its
    # time constants, 0.4 s, to let go.
    rec, push, platform = paper_50hz
    est = estimate(platform, rec, method=method)
    tail = (rec.time > 8.0) & (rec.time < 8.5)
    free = ~push & ~tail & est.valid & (rec.time > 1.0)
    assert est.contact[free].mean() < 0.02, est.contact[free].mean()
    # The push (112 N) is still seen, after the contact filter's delay.
    held = (rec.time > 6.2) & (rec.time < 8.0)
    assert est.contact[held].mean() > 0.95
    # 0 gives the fixed levels only: the noise crosses them.
    fixed = estimate(platform, rec, method=method, noise_sigmas=0.0)
    assert fixed.contact[free].mean() > 0.25


def test_the_contact_levels_follow_noise_sigmas(paper_50hz):
    # The rule itself: fewer sigmas, more samples flagged; the same estimate either way.
    rec, push, platform = paper_50hz
    flagged = []
    for sigmas in (0.0, 1.0, 2.0, 3.0, 5.0):
        est = estimate(platform, rec, method="momentum", noise_sigmas=sigmas)
        flagged.append(int(est.contact.sum()))
    assert flagged == sorted(flagged, reverse=True) and flagged[0] > 2 * flagged[-1]
    default = estimate(platform, rec, method="momentum")
    three = estimate(platform, rec, method="momentum", noise_sigmas=3.0)
    np.testing.assert_array_equal(default.contact, three.contact)
    np.testing.assert_array_equal(default.wrench, three.wrench)
    with pytest.raises(stewart.ParameterError, match="noise_sigmas"):
        estimate(platform, rec, noise_sigmas=-1.0)


# Every key of the `estimator.adaptation` section, with a value its reader or its validation
# refuses: each must reach the same checks offline as in the loop.
REFUSED = {
    "enabled": "yes",
    "time_constant": -1.0,
    "prior": -1.0,
    "reference_speed": -1.0,
    "min_speed": -1.0,
    "freeze_force": -1.0,
    "freeze_moment": -1.0,
    "settle": -1.0,
    "lookback": 6.0,
    "warmup": -1.0,
    "max_coulomb": -1.0,
    "max_viscous": -1.0,
    "max_offset": -1.0,
    "push_level": float("inf"),
    "static_split": 1.5,
    "speed_range": 0.5,
    "slow_motion": -1.0,
    "stribeck": 1.5,
    "freeze_lift": 0.5,
}


def test_the_refused_values_cover_every_key_of_the_section():
    # The section's reader lists its keys when it refuses an unknown one.
    sc = load_scenario("paper-1khz").set("duration", 0.05)
    rec, _, platform = _run(sc.set("controller.compliance", False))
    with pytest.raises(stewart.ParameterError, match="unknown field `lookbak`") as err:
        estimate(platform, rec, adaptation={"lookbak": 0.2})
    listed = {k.strip(" `") for k in str(err.value).split("expected one of")[1].split(",")}
    listed = {k.split("`")[0] for k in listed}
    assert listed == set(REFUSED)


@pytest.mark.parametrize(("key", "value"), REFUSED.items())
def test_every_adaptation_setting_is_read_and_checked_offline(key, value):
    sc = load_scenario("paper-1khz").set("duration", 0.05).set("controller.compliance", False)
    rec, _, platform = _run(sc)
    with pytest.raises(stewart.ParameterError, match=f"`estimator.adaptation.{key}`") as err:
        estimate(platform, rec, adaptation={key: value})
    # No position in the JSON text the binding made from the dict (it was "at line 1 column
    # 16" of nothing the user wrote).
    assert " at line " not in str(err.value)


def test_adapt_and_warmup_are_the_section_s_enabled_and_warmup():
    sc = load_scenario("paper-1khz").set("duration", 1.0).set("controller.compliance", False)
    rec, _, platform = _run(sc)
    short = estimate(platform, rec, adapt=False, warmup=0.5)
    long = estimate(platform, rec, adaptation={"enabled": False, "warmup": 0.5})
    np.testing.assert_array_equal(short.wrench, long.wrench)
    for kw in ({"adapt": True}, {"warmup": 0.5}):
        with pytest.raises(stewart.InputError, match="give one"):
            estimate(platform, rec, adaptation={"enabled": True, "warmup": 0.5}, **kw)
    with pytest.raises(stewart.ArgumentTypeError, match="`adaptation` must be a dict"):
        estimate(platform, rec, adaptation=[("lookback", 0.2)])


def _cut(rec: Recording, until_s: float) -> Recording:
    k = int(np.searchsorted(rec.time, until_s))
    rates = None if rec.leg_rates is None else rec.leg_rates[:k]
    return Recording(rec.time[:k], rec.leg_lengths[:k], rec.currents[:k], None, rates)


@pytest.mark.parametrize("method", METHODS)
def test_lookback_is_settable_offline_and_keeps_a_ramped_push_out_of_the_fit(method):
    # A push ramped in over 1 s on the moving paper-1khz machine (position mode): its first
    # samples are below the freeze level, and without the look-back they are learnt as
    # friction and offset (measured 2.5-3.0 N per leg over seeds 1-3; with the default 0.1 s
    # about 1 N). The look-back on its own, without the push test (the ramp begins at the
    # sine's reversal, where the push test does not hold: adaptation::freeze).
    sc = load_scenario("paper-1khz").set("controller.compliance", False).set("duration", 7.9)
    sc.set("plant.seed", 2)
    sc.set("wrench", [{"start": 6.0, "end": 8.0, "value": [100.0, 0, -50.0, 0, 0, 0], "ramp": 1.0}])
    rec, _, platform = _run(sc)
    free = _cut(rec, 6.0)

    def learnt_in_push(lookback: float) -> float:
        settings = {"lookback": lookback, "push_level": 0.0}
        a = estimate(platform, free, method=method, adaptation=settings)
        b = estimate(platform, rec, method=method, adaptation=settings)
        return max(
            float(np.abs(b.adaptation[k] - a.adaptation[k]).max()) for k in ("offset", "coulomb")
        )

    without, default = learnt_in_push(0.0), learnt_in_push(0.1)
    assert without > 2.0, without
    assert default < 0.6 * without, (default, without)


def test_static_split_is_settable_offline_and_tells_the_offsets_from_the_tare():
    # The harder machine's current offsets alone (0.05 A per leg), on the paper's z sine with
    # an x sine: a tare at 0.3 s takes them as one wrench; the split tells the leg-space part
    # from it. Learnt in leg space (the adaptation's offset, plus the split's share when on)
    # against the machine's 0.05 A through each leg's force per ampere.
    x_sine = {"kind": "sine", "offset": 0.0, "amplitude": 0.1, "frequency_hz": 0.07}
    sc = load_scenario("paper-mismatch").set("reference.x", x_sine)
    sc.set("controller.compliance", False).set("supervisor.contact_force_limit", 1e4)
    sc.set("mismatch.friction_scale", 1.0).set("mismatch.payload_mass", 0.0)
    sc.set("mismatch.torque_constant_scale", 1.0).set("wrench", [])
    rec, _, platform = _run(sc)
    machine = 0.05 * platform.force_per_amp
    kw = {"method": "paper", "tare_at": 0.3, "tare_window": 0.15, "warmup": 11.5}
    plain = estimate(platform, rec, adaptation={"static_split": False}, **kw).adaptation
    split = estimate(platform, rec, adaptation={"static_split": True}, **kw).adaptation
    assert not plain["static_split"].any()
    assert split["static_split"].min() > 2.0, split["static_split"]
    legs = split["offset"] + split["static_split"]
    assert abs(legs.mean() - np.mean(machine)) < 0.1 * np.mean(machine), legs
    assert np.mean(plain["offset"]) < 0.8 * np.mean(machine), plain["offset"]


def test_cli_estimate_takes_the_adaptation_section_and_noise_sigmas(tmp_path, capsys):
    sc = load_scenario("paper-1khz").set("duration", 1.0).set("controller.compliance", False)
    rec, _, _ = _run(sc)
    path = tmp_path / "rec.csv"
    write_recording(rec, path)
    out = tmp_path / "est.csv"
    args = ["estimate", str(path), "--out", str(out), "--noise-sigmas", "2"]
    args += ["--adaptation", "lookback=0.2", "--adaptation", "static_split=true"]
    assert main(args) == 0
    assert out.exists()
    capsys.readouterr()
    assert main(["estimate", str(path), "--out", str(out), "--adaptation", "lookbak=0.2"]) == 2
    err = capsys.readouterr().err
    assert "estimator.adaptation.lookbak" in err and "--adaptation" in err
    assert main(["estimate", str(path), "--out", str(out), "--adaptation", "lookback"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
