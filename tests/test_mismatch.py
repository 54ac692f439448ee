"""Compliance on a machine the model does not match (issue 11): the online adaptation removes
the friction mismatch's bias, every method runs the loop at every rate, and a configuration the
period cannot carry is refused. The shipped scenarios have 5 % more friction in the machine than
in the platform file; every run starts from the nominal file."""

from __future__ import annotations

import numpy as np
import pytest

import stewart
from stewart.scenario import load_scenario
from stewart.simulate import run

PERIODS = {"50 Hz": (0.02, 1e-4), "1 kHz": (1e-3, 1e-4), "8 kHz": (1.25e-4, 1.25e-4)}


def _free_z_deviation(res) -> float:
    t = res.column("time_s")
    free = (t > 1.0) & ((t < 6.0) | (t > 12.0))
    dz = res.column("true_z_m") - res.column("ref_z_m")
    return float(np.abs(dz[free]).max())


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
@pytest.mark.parametrize("rate", list(PERIODS))
def test_every_method_runs_the_loop_at_every_rate(method, rate):
    # Before: at 50 Hz the momentum and kalman methods read 100-170 N of current noise in free
    # motion and the contact limit stopped the platform at 1.5 s.
    period, step = PERIODS[rate]
    sc = load_scenario("paper").set("controller.period", period).set("plant.step", step)
    sc.set("estimator.method", method).set("duration", 9.0)
    res = run(sc)
    assert [e["cause"] for e in res.summary["supervisor_events"]] == ["reset"]
    push = res.summary["pushes"][0]
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], rel=0.12)
    assert push["z_deviation_m"] == pytest.approx(push["z_expected_m"], rel=0.15)


def test_regression_the_friction_mismatch_moved_the_platform_28_mm_outside_contact():
    # Before (d67a63d): 46 mm in z outside contact, push z +21 %, false contact 53 %.
    res = run(load_scenario("paper-1khz"))
    assert _free_z_deviation(res) < 6e-3
    push = res.summary["pushes"][0]
    assert push["z_deviation_m"] == pytest.approx(push["z_expected_m"], rel=0.05)
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], rel=0.05)
    assert res.summary["outside_contact"]["false_contact_fraction"] < 0.08
    # The platform file's friction plus what was learnt is the machine's (21 N, 210 N s/m):
    # within 5 % per leg (the split between Coulomb, viscous and offset is the looser part).
    coulomb = 20.0 + np.array([res.column(f"adapt_coulomb_{i}_n")[-1] for i in range(1, 7)])
    viscous = 200.0 + np.array([res.column(f"adapt_viscous_{i}_n_s_m")[-1] for i in range(1, 7)])
    np.testing.assert_allclose(viscous, 210.0, rtol=0.05)
    np.testing.assert_allclose(coulomb, 21.0, rtol=0.05)


def _free_fz_against_motion(res) -> float:
    """The estimate's fz outside contact, signed along the z motion: the friction error."""
    t = res.column("time_s")
    free = (t > 3.0) & ((t < 6.0) | (t > 12.0))
    v = np.gradient(res.column("true_z_m"), t)
    return float(np.mean(res.column("est_fz_n")[free] * np.sign(v[free])))


def test_without_adaptation_the_bias_comes_back():
    # The same run with the adaptation off: the test above can fail. The estimate then carries
    # the friction error against the motion (~10 N; with adaptation under 1 N), and with the
    # noise gate off as well it moves the platform.
    sc = load_scenario("paper-1khz")
    assert abs(_free_fz_against_motion(run(sc))) < 1.0
    sc.set("estimator.adaptation.enabled", False)
    assert _free_fz_against_motion(run(sc)) < -8.0
    sc.set("estimator.noise_sigmas", 0.0)
    assert _free_z_deviation(run(sc)) > 15e-3


def test_a_bandwidth_the_period_cannot_carry_is_refused():
    sc = load_scenario("paper").set("estimator.method", "momentum").set("estimator.bandwidth", 100)
    with pytest.raises(stewart.ParameterError, match="estimator.bandwidth"):
        run(sc.set("duration", 0.1))


def test_the_controller_reports_what_it_learnt():
    from stewart.controller import load_controller

    ctl = load_controller("paper-1khz")
    learnt = ctl.adaptation
    assert set(learnt) == {"coulomb", "viscous", "offset", "stribeck", "static_split", "load_mass"}
    assert all(v.shape == (6,) and not v.any() for k, v in learnt.items() if k != "load_mass")
    assert learnt["load_mass"].shape == (3,) and not learnt["load_mass"].any()


def test_the_warmup_holds_compliance_off_while_it_learns():
    sc = load_scenario("paper-1khz").set("duration", 8.0).set("estimator.adaptation.warmup", 5.5)
    res = run(sc)
    t = res.column("time_s")
    comp = {a: res.column(f"comp_{a}_m") - res.column(f"ref_{a}_m") for a in "xz"}
    # Pure position mode while warming up: the compliant pose is the reference.
    assert max(np.abs(comp[a][t < 5.4]).max() for a in "xz") == 0.0
    # After it, the push at 6 s yields as the admittance says.
    push = res.summary["pushes"][0]
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], rel=0.05)


def test_regression_the_harder_machine_stopped_at_its_first_reversal_in_the_warmup():
    # scenarios/paper-mismatch.toml (friction x1.5, 20 kg payload, K_t -3 %, 0.05 A offsets):
    # the supervisor stopped the platform at 2.02 s on a 140 N "contact" at the sine's first
    # reversal, in the warm-up, where the Coulomb error the adaptation could not yet know flips.
    # The estimate's limits now wait for the warm-up's end; the adaptation learns the machine's
    # friction (30 N, 300 N s/m) at the default limits.
    sc = load_scenario("paper-mismatch").set("duration", 10.0).set("wrench", [])
    res = run(sc)
    events = [(e["cause"], e["time_s"]) for e in res.summary["supervisor_events"]]
    assert [c for c, _ in events] == ["reset", "warmup_over"]
    # 5 s of adaptation, which begins after the start tare: 0.3 s, and until the paper
    # method's residual filter has risen to the static load (controller::tare_rise), 0.36 s.
    assert events[1][1] == pytest.approx(5.36, abs=0.02)
    coulomb = 20.0 + np.array([res.column(f"adapt_coulomb_{i}_n")[-1] for i in range(1, 7)])
    viscous = 200.0 + np.array([res.column(f"adapt_viscous_{i}_n_s_m")[-1] for i in range(1, 7)])
    np.testing.assert_allclose(coulomb, 30.0, rtol=0.1)
    np.testing.assert_allclose(viscous, 300.0, rtol=0.12)


def _push(start: float, end: float, fx: float) -> list[dict]:
    return [{"start": start, "end": end, "value": [fx, 0.0, 0.0, 0.0, 0.0, 0.0]}]


def test_the_contact_force_limit_acts_once_the_warmup_is_over():
    sc = load_scenario("paper-1khz").set("duration", 4.0)
    sc.set("estimator.adaptation.warmup", 2.0).set("wrench", _push(3.0, 3.5, 200.0))
    causes = [(e["cause"], e["time_s"]) for e in run(sc).summary["supervisor_events"]]
    assert [c for c, _ in causes[:2]] == ["reset", "warmup_over"]
    assert causes[2][0] == "contact_force_limit" and 3.0 < causes[2][1] < 3.2


def test_during_the_warmup_a_push_is_neither_followed_nor_stopped_on():
    # The warm-up's contract (docs/safety.md): the machine is free of contact meanwhile; the
    # platform holds its reference in position mode and the estimate is not acted on: a 200 N
    # push (a misuse) trips no estimate limit. What it teaches the adaptation is another
    # matter: with the Stribeck term (the default) the legs' slowing towards the reversal at
    # 2 s, after the push, drives that term to its bound, a runaway, which stops the platform
    # throughout (1.89 s); without it the push is learnt as garbage that stays within bounds.
    sc = load_scenario("paper-1khz").set("duration", 3.0)
    sc.set("estimator.adaptation.warmup", 2.5).set("wrench", _push(0.5, 1.5, 200.0))
    for stribeck, causes in ((False, ["reset", "warmup_over"]), (True, None)):
        res = run(sc.set("estimator.adaptation.stribeck", stribeck))
        got = [e["cause"] for e in res.summary["supervisor_events"]]
        if causes is not None:
            assert got == causes
        else:
            assert got[:2] == ["reset", "adaptation_runaway"], got
        t = res.column("time_s")
        comp = res.column("comp_x_m") - res.column("ref_x_m")
        assert np.abs(comp[t < 1.85]).max() == 0.0


def test_regression_a_tare_taken_moving_mapped_its_friction_share_as_a_fixed_wrench():
    # friction x1.5 alone, start tare at 0.14 m/s: the tare holds 24 N per leg of friction
    # error, which was kept as a wrench fixed in the base frame; 0.18 m away, at the push, its
    # leg forces were wrong by tens of newtons: push x -12 %. Now the friction share moves with
    # the legs (WrenchObserver::offset_at): within 6 %.
    sc = load_scenario("paper-mismatch").set("duration", 16.0)
    sc.set("supervisor.contact_force_limit", 1e4).set("supervisor.wrench_limit", [1e4] * 6)
    sc.set("mismatch.payload_mass", 0.0).set("mismatch.torque_constant_scale", 1.0)
    sc.set("mismatch.current_offset", [0.0] * 6)
    push = run(sc).summary["pushes"][0]
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], rel=0.06)


def test_regression_at_50_hz_the_current_noise_moved_the_platform_25_mm_outside_contact():
    # Before: the gate's fixed 3 N deadband and the 10 N contact threshold sat inside the
    # estimate's noise at 50 Hz (fz about 10 N rms: 0.03 A per sample, 50 samples a second),
    # open 88 % of the time: 25 mm in z outside contact, false contact 34 %. Now both are at
    # least three of the estimate's own standard deviations (logged as sigma_*).
    res = run(load_scenario("paper"))
    assert _free_z_deviation(res) < 2e-3
    assert res.summary["outside_contact"]["false_contact_fraction"] < 0.02
    sigma = res.column("sigma_fz_n")[res.column("time_s") > 1.0]
    assert np.all(np.isfinite(sigma)) and 5.0 < float(np.median(sigma)) < 30.0
    push = res.summary["pushes"][0]
    # The push's end at 50 Hz is the current noise through the admittance: over seeds 1-12 the
    # z push is -2.3 .. -0.7 % +- 9-10 % (std) by method, x -1.3 .. -2.3 % +- 2 %
    # (docs/estimation.md, "Look-back"). One seed is a regression guard here, not the target.
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], rel=0.08)
    assert push["z_deviation_m"] == pytest.approx(push["z_expected_m"], rel=0.08)


def test_offline_a_tare_and_a_warmup_let_the_adaptation_learn_a_machine_far_from_its_file():
    # The recording of a machine with 20 % more payload, friction x1.5, 0.05 A offsets and K_t
    # -3 %, free motion both ways, then a 100 N step; the nominal platform file. Without the
    # declarations the model error (240 N) keeps the adaptation frozen from the first sample.
    from stewart.recording import estimate
    from stewart.simulate import recording_from_result

    sc = load_scenario("paper-1khz").set("controller.compliance", False)
    sc.set("duration", 12.5).set("plant.seed", 7).set("supervisor.contact_force_limit", 1e4)
    sc.set(
        "mismatch",
        {
            "payload_mass": 24.0,
            "friction_scale": 1.5,
            "torque_constant_scale": 0.97,
            "current_offset": [0.05, -0.05, 0.05, -0.05, 0.05, -0.05],
        },
    )
    sc.set("wrench", [{"start": 8.5, "end": 11.0, "value": [100.0, 0.0, -50.0, 0, 0, 30.0]}])
    res = run(sc)
    rec = recording_from_result(res)
    applied = np.column_stack(
        [res.column(f"applied_{c}") for c in ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")]
    )
    contact = np.linalg.norm(applied[:, :3], axis=1) > 0

    def errors(**kw):
        est = estimate(sc.platform(), rec, method="kalman", force_noise=3e3, **kw)
        err = (est.wrench - applied)[contact & est.valid, :3]
        return float(np.sqrt(np.mean(np.sum(err**2, axis=1) / 3))), float(
            np.abs(err.mean(axis=0)).max()
        )

    rms, bias = errors(tare_at=0.3, tare_window=0.15, warmup=8.0)
    assert rms < 8.0 and bias < 4.0
    rms_frozen, bias_frozen = errors()
    assert bias_frozen > 100.0


@pytest.mark.parametrize("method", ["paper", "momentum"])
def test_regression_at_friction_x1_5_the_adaptation_swung_the_estimate_at_each_reversal(method):
    # friction x1.5 alone, compliance on after the 5 s warm-up, limits lifted, no push. The
    # adaptation added its correction at the sample's own leg rates to an estimate that reaches
    # the friction error through its filter (the paper method's residual filter, the momentum
    # observer's first order): at each reversal the Coulomb correction flipped at once and the
    # estimate tens of ms later, a swing of -70 to +110 N in fz; the prior (0.2 s at a fixed
    # 0.05 m/s) split the friction into too little Coulomb and too much viscous (negative
    # damping). The platform oscillated through the reversals: 38 mm in z (paper). Now the
    # correction and the fit go through the estimate's own filter (controller::adaptation,
    # Response) and the prior pulls each parameter by the same share of its own excitation.
    sc = load_scenario("paper-mismatch").set("estimator.method", method).set("duration", 12.0)
    sc.set("wrench", []).set("supervisor.contact_force_limit", 1e4)
    sc.set("supervisor.wrench_limit", [1e4] * 6)
    sc.set("mismatch.payload_mass", 0.0).set("mismatch.torque_constant_scale", 1.0)
    sc.set("mismatch.current_offset", [0.0] * 6)
    res = run(sc)
    t = res.column("time_s")
    after = t > 5.3
    dz = res.column("true_z_m") - res.column("ref_z_m")
    assert float(np.abs(dz[after]).max()) < 2e-3
    # The reversals at 6 s and 10 s: the estimate stays within the gate's reach of zero.
    assert float(np.abs(res.column("est_fz_n")[after]).max()) < 40.0
    # At the warm-up's end the friction is split right already (machine: 30 N, 300 N s/m;
    # before, Coulomb 26-28 N and viscous 320-337 N s/m).
    k = int(np.searchsorted(t, 5.3))
    coulomb = 20.0 + np.array([res.column(f"adapt_coulomb_{i}_n")[k] for i in range(1, 7)])
    viscous = 200.0 + np.array([res.column(f"adapt_viscous_{i}_n_s_m")[k] for i in range(1, 7)])
    np.testing.assert_allclose(coulomb, 30.0, rtol=0.05)
    np.testing.assert_allclose(viscous, 300.0, rtol=0.05)
