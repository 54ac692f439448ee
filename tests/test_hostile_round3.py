"""Regressions of the third hostile review (2026-12-24): a user with a platform unlike the
reference, offline estimates, and values that were accepted or named wrongly."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import stewart
from stewart.cli import main
from stewart.recording import estimate
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run

REFERENCE = Path(stewart.preset_path("reference"))
MICRO = Path(__file__).resolve().parents[1] / "benches" / "machines" / "micro.toml"


@pytest.fixture(scope="module")
def paper_50hz():
    """The paper's 50 Hz scenario in position mode, 3 s: a recording and its platform."""
    sc = load_scenario("paper").set("controller.compliance", False).set("duration", 3.0)
    return recording_from_result(run(sc)), sc.platform()


def test_regression_estimate_ran_on_another_machines_recording(paper_50hz):
    # `stewart estimate` without --platform used the reference on a recording whose legs were
    # 0.60-0.71 m (the reference's stroke is 1.2-2.2 m) and wrote forces of hundreds of kN,
    # exit 0.
    rec, _ = paper_50hz
    micro = stewart.load_platform(MICRO)
    with pytest.raises(stewart.InputError, match=r"leave this platform's stroke .*--platform"):
        estimate(micro, rec)


def test_regression_offline_momentum_bandwidth_ignored_the_rate(paper_50hz):
    # Offline the momentum observer ran at 50 rad/s at every rate; the loop caps it at
    # 0.15 / period (7.5 rad/s at 50 Hz), where its noise at 50 rad/s flagged contact in 99.8 %
    # of a light machine's free motion. Offline now follows the loop's rule.
    rec, platform = paper_50hz
    default = estimate(platform, rec, method="momentum")
    loop = estimate(platform, rec, method="momentum", bandwidth=0.15 / 0.02)
    np.testing.assert_allclose(default.wrench, loop.wrench, rtol=1e-9, atol=1e-9)
    fast = estimate(platform, rec, method="momentum", bandwidth=50.0)
    free = rec.time > 1.0
    assert fast.wrench[free, 2].std() > 1.5 * default.wrench[free, 2].std()


@pytest.mark.parametrize(
    "kw, says",
    [
        ({"tare_at": float("nan")}, "`tare_at` must be finite"),
        ({"tare_at": -1.0}, "`tare_at` must be finite and > 0"),
        ({"current_noise_std": -0.05}, "`current_noise_std` must be finite and > 0"),
        ({"contact_on": float("nan")}, "`contact_on` must be finite"),
        ({"adaptation": {"lookback": float("nan")}}, "`estimator.adaptation.lookback` = NaN"),
        ({"adaptation": {"lookback": float("inf")}}, "estimator.adaptation.lookback"),
    ],
)
def test_regression_offline_values_accepted_or_named_by_the_json_parser(paper_50hz, kw, says):
    # NaN and -1 for tare_at applied no tare, a negative noise std was used as positive, a NaN
    # contact_on was reported as `estimator.contact_off`, and NaN or inf in the adaptation dict
    # gave the JSON parser's "expected value at line 1 column 14".
    rec, platform = paper_50hz
    with pytest.raises(stewart.ParameterError, match=re.escape(says)):
        estimate(platform, rec, **kw)


def test_regression_numpy_scalars_and_bools_in_the_adaptation_dict(paper_50hz):
    # numpy float32 and bool_ values were refused as "must be a dict of numbers and booleans";
    # `noise_sigmas=True` was read as 1.
    rec, platform = paper_50hz
    a = estimate(platform, rec, adaptation={"lookback": np.float32(0.25), "enabled": np.bool_(1)})
    b = estimate(platform, rec, adaptation={"lookback": 0.25, "enabled": True})
    np.testing.assert_array_equal(a.wrench, b.wrench)
    with pytest.raises(stewart.ArgumentTypeError, match="noise_sigmas"):
        estimate(platform, rec, noise_sigmas=True)


@pytest.mark.parametrize("call", ["reset", "request_stop"])
@pytest.mark.parametrize("time", [float("nan"), float("inf"), -5.0])
def test_regression_controller_times_recorded_as_given(call, time):
    from stewart.controller import load_controller

    ctl = load_controller(load_scenario("paper-1khz"))
    with pytest.raises(stewart.InputError, match="`time` must be finite and >= 0"):
        getattr(ctl, call)(time)


def test_regression_a_negative_payload_was_named_as_the_platform_mass():
    sc = load_scenario("paper").set("mismatch.payload_mass", -500.0).set("duration", 0.1)
    with pytest.raises(stewart.ParameterError, match=r"mismatch\.payload_mass"):
        run(sc)


def test_regression_a_platform_without_friction_or_gravity_had_a_zero_force_scale(tmp_path):
    # F = 0 made every force default 0, refused naming fields the user never set
    # (`estimator.current_process_noise`, `estimator.adaptation.max_coulomb`, ...).
    text = REFERENCE.read_text()
    text, n = re.subn(r"(?m)^coulomb_friction = .*$", "coulomb_friction = 0.0", text)
    text, m = re.subn(r"(?m)^gravity = .*$", "gravity = [0.0, 0.0, 0.0]", text)
    assert n == m == 1
    (tmp_path / "p.toml").write_text(text)
    for method in ("paper", "momentum", "kalman"):
        sc = load_scenario("paper-1khz").set("platform", str(tmp_path / "p.toml"))
        res = run(sc.set("estimator.method", method).set("duration", 0.5))
        assert res.summary["samples"] > 400


def test_regression_an_adaptation_error_named_the_warmup_flag(tmp_path, capsys):
    # `--adaptation warmup=-3` was reported "(given: --warmup None)".
    sc = load_scenario("paper").set("controller.compliance", False).set("duration", 1.0)
    folder = tmp_path / "run"
    res = run(sc)
    from stewart.recording import write_recording

    write_recording(recording_from_result(res), folder.with_suffix(".csv"))
    out = tmp_path / "e.csv"
    code = main(
        [
            "estimate",
            str(folder.with_suffix(".csv")),
            "--out",
            str(out),
            "--adaptation",
            "warmup=-3",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "--warmup None" not in err and "--adaptation" in err, err


def _short_push_with_stop(ramp: float):
    sc = (
        load_scenario("push")
        .set("duration", 2.5)
        .set("wrench", [{"start": 0.5, "end": 1.2, "value": [60.0, 0, 0, 0, 0, 0], "ramp": ramp}])
        .set("faults", [{"kind": "stop_request", "at": 1.5}])
    )
    return run(sc)


def test_regression_a_ramped_push_printed_an_empty_summary_line():
    # The summary printed "push 2-4 s, deviation at 3.999 s:" and nothing under it for a ramped
    # push (the second-order comparison is for steps only): the deviation is now printed and the
    # reason there is no comparison named.
    from stewart.simulate import format_summary

    res = _short_push_with_stop(ramp=0.3)
    push = res.summary["pushes"][0]
    assert push["not_compared"] == "ramped" and "x_expected_m" not in push
    text = format_summary(res.summary)
    head = text.splitlines()[0]
    assert head.startswith("push 0.5-1.2 s")
    assert re.search(r"^  x: [+-]\d\.\d{4} m$", text, re.M)
    assert "no second-order comparison: the push is ramped" in text
    assert push["x_deviation_m"] > 0.01  # it yielded along +x


def test_regression_controller_failures_counted_the_samples_after_a_stop():
    # "controller failures" counted every sample after a stop request (the supervisor brakes and
    # then holds without running the controller): 2001 failures on a clean run. They are counted
    # apart now.
    res = _short_push_with_stop(ramp=0.0)
    legs = res.summary["legs"]
    state = res.column("supervisor_state")
    assert (state >= 3).sum() > 900
    assert legs["controller_failures"] == 0
    assert legs["samples_after_stop"] == int((state >= 3).sum())
    assert "x_expected_m" in res.summary["pushes"][0]


def test_lost_frames_while_running_are_still_controller_failures():
    sc = load_scenario("push").set("duration", 1.0).set("wrench", [])
    sc = sc.set("faults", [{"kind": "dropout", "start": 0.5, "end": 0.502}])
    res = run(sc)
    legs = res.summary["legs"]
    # Samples 0.500, 0.501 and 0.502 s are lost while running; then the supervisor stops on the
    # stale measurement, and what follows is not a failure.
    assert [e[1] for e in res.events][1] == "stale_measurement"
    assert legs["controller_failures"] == 3
    assert legs["samples_after_stop"] == int((res.column("supervisor_state") >= 3).sum()) > 400


def test_regression_stewart_info_took_the_platform_only_as_an_option(capsys):
    # `stewart info FILE` answered with the usage ("unrecognized arguments"); the file is the
    # command's one argument, so it is taken as a positional too.
    assert main(["info", str(MICRO)]) == 0
    positional = capsys.readouterr().out
    assert main(["info", "--platform", str(MICRO)]) == 0
    assert capsys.readouterr().out == positional and "micro.toml" in positional
    assert main(["info", str(MICRO), "--platform", str(REFERENCE)]) == 2
    assert "two platforms given" in capsys.readouterr().err


def test_regression_a_closed_pipe_printed_an_output_error():
    # `stewart info | head -1` printed "stewart: error: OutputError: Broken pipe". The reader
    # here closes its end before the command has even imported (a second), so it always writes
    # into a closed pipe.
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "stewart", "info"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 141
    assert err == ""


def test_regression_the_summary_counted_the_held_estimate_after_a_stop_as_free_motion():
    # Fifth hostile review: a 50 N push over a stop request. After the stop the supervisor
    # holds the last estimate (48.7 N, contact set) while nothing is applied, and the summary
    # read "false contact 32.0 %" and an estimate rms of 27 N outside contact; the push across
    # the stop was compared with the second-order response. Samples from Stopping on are left
    # out of the free-motion and contact figures, and such a push is not compared.
    sc = (
        load_scenario("push")
        .set("duration", 9.0)
        .set("wrench", [{"start": 5.8, "end": 7.0, "value": [50.0, 0, 0, 0, 0, 0], "ramp": 0.0}])
        .set("faults", [{"kind": "stop_request", "at": 6.0}])
    )
    summary = run(sc).summary
    free = summary["outside_contact"]
    assert free["false_contact_fraction"] < 0.05, free
    assert free["estimate_rms_n"]["fx"] < 5.0, free
    push = summary["pushes"][0]
    assert push["not_compared"] == "interrupted by a stop" and "x_expected_m" not in push
