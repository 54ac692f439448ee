"""Regressions of the eighteenth hostile review (the Python API embedded in a user's program)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import stewart
from stewart import ArgumentTypeError, InputError, Scenario, ScenarioError, load_scenario, run
from stewart.controller import load_controller
from stewart.recording import Recording
from stewart.replay import replay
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


def _recording(n: int = 50):
    platform = stewart.load_platform("reference")
    p, r = platform.home_position, platform.home_rotation
    lengths = platform.inverse_kinematics(p, r)["lengths"]
    forces = platform.inverse_dynamics(p, r, np.zeros(6), np.zeros(6))
    currents = platform.motor_current(forces, np.zeros(6), np.zeros(6))
    t = np.arange(n) * 1e-3
    ref = np.tile(np.r_[p, 0.0, 0.0, 0.0], (n, 1))
    return platform, Recording(
        t, np.tile(lengths, (n, 1)), np.tile(currents, (n, 1)), ref, np.zeros((n, 6))
    )


def test_regression_a_second_replay_through_the_same_controller_said_stopped():
    # Before: the controller went on from the first replay's last sample, read the second's
    # start as time gone back (stale_measurement) and every sample said "stopped", no error.
    platform, rec = _recording()
    ctl = load_controller("paper-1khz", platform)
    assert set(replay(ctl, rec).state) == {"running"}
    with pytest.raises(InputError, match=r"the controller has run \(it is running\)"):
        replay(ctl, rec)
    ctl.request_stop(0.05)
    for k in range(50, 100):
        ctl.update(k * 1e-3, rec.leg_lengths[0], rec.currents[0], np.zeros(6))
    ctl.reset(0.1)  # stopped and reset: ready again
    assert set(replay(ctl, rec).state) == {"running"}


def test_regression_replay_of_a_recording_built_in_code_raised_bare_errors():
    # Before: AttributeError "'list' object has no attribute 'size'", IndexError for a short
    # column, AttributeError "'str' object has no attribute 'period'".
    platform, rec = _recording()
    ctl = load_controller("paper-1khz", platform)
    as_lists = Recording(list(rec.time), rec.leg_lengths.tolist(), rec.currents.tolist())
    assert set(replay(ctl, as_lists).state) == {"running"}
    short = Recording(rec.time, rec.leg_lengths[:10], rec.currents)
    with pytest.raises(InputError, match=r"`recording.leg_lengths` must have shape \(50, 6\)"):
        replay(load_controller("paper-1khz", platform), short)
    with pytest.raises(ArgumentTypeError, match="`controller` must be a Controller, got str"):
        replay("paper-1khz", rec)
    with pytest.raises(ArgumentTypeError, match="`recording` must be a Recording, got tuple"):
        replay(ctl, (rec.time, rec.leg_lengths, rec.currents))


def _batch(n: int = 1, duration: float = 0.1):
    from stewart._core import Batch

    sc = load_scenario("paper-1khz").set("duration", duration)
    return Batch([sc.platform()] * n, [sc.to_json()] * n)


@pytest.mark.parametrize("method", ["wait", "take_next"])
def test_regression_batch_wait_of_1e30_s_raised_a_panic_exception(method):
    # Before: PanicException "cannot convert float seconds to Duration" from from_secs_f64.
    b = _batch()
    got = getattr(b, method)(1e30)
    assert got == 1 if method == "wait" else got[0] == 0 and got[2] is None
    b.close()


def test_regression_batch_take_out_of_range_after_close_returned_none():
    # Before: take(99) raised "run 99 out of range" on an open batch but returned None once
    # closed; an index out of range is an error either way, a valid one of a closed batch None.
    b = _batch()
    with pytest.raises(InputError, match="run 99 out of range: the batch has 1"):
        b.take(99)
    b.close()
    with pytest.raises(InputError, match="run 99 out of range: the batch has 1"):
        b.take(99)
    assert b.take(0) is None


def _in_thread(target):
    import threading

    errors: list[BaseException] = []

    def run():
        try:
            target()
        except BaseException as e:  # noqa: BLE001 - the test reports whatever escaped
            errors.append(e)

    t = threading.Thread(target=run)
    t.start()
    return t, errors


def test_regression_reading_progress_while_another_thread_advances_raised_runtime_error():
    # Before: RuntimeError "Already mutably borrowed" from `progress` (advance held &mut self
    # with the Python lock released). Now the readers see the last chunk's values, and log()
    # waits for the chunk under way.
    from stewart._core import Simulation

    sc = load_scenario("paper-1khz").set("duration", 2.0)
    sim = Simulation(sc.platform(), sc.to_json())
    seen, logs, stop = [], [], []

    def read():
        while not stop:
            seen.append((sim.progress, sim.time, sim.done))
            logs.append(sim.log().shape[0])

    t, errors = _in_thread(read)
    for k in range(1, 5):
        sim.advance(0.5 * k)
    stop.append(True)
    t.join()
    assert errors == []
    assert sim.progress == (2001, 2001) and sim.done
    runs = [p[0] for p, _, _ in seen]
    assert runs == sorted(runs) and seen[0][0][1] == 2001
    assert logs == sorted(logs) and all(n in {0, 501, 1001, 1501, 2001} for n in logs)
    assert sim.log().shape[0] == 2001


def test_regression_closing_a_batch_while_another_thread_waits_raised_runtime_error():
    # Before: RuntimeError "Already borrowed" from close() (wait held &self, close &mut self).
    b = _batch(n=2, duration=10.0)
    got = []
    t, errors = _in_thread(lambda: got.append(b.wait(60.0)))
    import time

    time.sleep(0.05)
    b.close()
    t.join()
    assert errors == [] and len(got) == 1
    assert b.total == 0 and b.take_next(0.0) is None


def test_regression_simulated_drives_read_while_another_thread_steps_raised_runtime_error():
    # Before: RuntimeError "Already mutably borrowed" from `drive_states` during `step`.
    from stewart._core import SimulatedCia402Drives

    drives = SimulatedCia402Drives(stewart.load_platform("reference"), 0.001)
    states, stop = [], []

    def read():
        while not stop:
            assert drives.time >= 0.0
            states.append(drives.drive_states)
            assert drives.position.shape == (3,)

    t, errors = _in_thread(read)
    for _ in range(300):
        drives.step([None] * 6)
    stop.append(True)
    t.join()
    assert errors == []
    assert drives.time == pytest.approx(0.3)
    assert states and all(len(s) == 6 for s in states)


@pytest.mark.parametrize("exc", [KeyboardInterrupt, MemoryError, ZeroDivisionError])
def test_regression_float_array_turned_every_exception_into_a_wrong_type(exc):
    # Before: any exception from np.asarray / __array__ (even KeyboardInterrupt) became
    # ArgumentTypeError "`lengths` must be an array of numbers"; now only TypeError/ValueError.
    class Raises:
        def __array__(self, *args, **kwargs):
            raise exc

    platform = stewart.load_platform("reference")
    with pytest.raises(exc):
        platform.forward_kinematics(Raises())
    with pytest.raises(ArgumentTypeError, match="`lengths` must be an array of numbers"):
        platform.forward_kinematics(object())


def test_regression_misleading_messages_of_guess_rotation_and_a_huge_max_iterations():
    # Before: "invalid input `rotation`" for guess_rotation, and "`max_iterations` must be a
    # whole number, got int" for 2**70 (a whole number, out of range).
    platform = stewart.load_platform("reference")
    lengths = platform.inverse_kinematics(platform.home_position, platform.home_rotation)["lengths"]
    with pytest.raises(InputError, match="invalid input `guess_rotation`: must be orthonormal"):
        platform.forward_kinematics(lengths, guess_rotation=2 * np.eye(3))
    with pytest.raises(
        InputError,
        match=r"`max_iterations` is out of range \(0 to 9223372036854775807\), got 11805916207174",
    ):
        platform.forward_kinematics(lengths, max_iterations=2**70)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            '{"duration": 1.0, "controller": {"period": "x"}}',
            'scenario: `controller.period`: invalid type: string "x", expected f64',
        ),
        ('{"controller": {}}', "scenario: `controller`: missing field `period`"),
        ("{}", "scenario: missing field `duration`"),
    ],
)
def test_regression_the_raw_simulation_named_a_scenario_field_as_a_platform_files(text, message):
    # Before: PlatformFileError("scenario: platform file: `controller.period`: ...") from
    # stewart._core.Simulation, a scenario's field reported as a platform file's, and for a
    # section missing "scenario: platform file: ``: missing field `duration`".
    platform = stewart.load_platform("reference")
    with pytest.raises(stewart.ParameterError) as info:
        stewart._core.Simulation(platform, text)
    assert not isinstance(info.value, stewart.PlatformFileError)
    assert str(info.value) == message
