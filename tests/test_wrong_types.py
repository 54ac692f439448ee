"""Any call of the public Python API with wrong types raises a StewartError, never a bare one.

Wrong argument types raise ``ArgumentTypeError``, both an ``InputError`` (so a
``StewartError``) and a ``TypeError``, naming the argument (docs/safety.md, "Guarantees").
The functions and methods are found by introspection, so a new one is covered when it is added.
"""

from __future__ import annotations

import inspect
import json
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stewart
import stewart.recording
import stewart.replay
import stewart.scenario
import stewart.simulate
from stewart import _core
from stewart.controller import load_controller
from stewart.scenario import load_scenario

WRONG = [None, "x", "1.5", ["1.5"], b"x", object(), {}, {"a": 1}, 1j, [1j], [["a"]], ("a",)]
WRONG += [[None, 1.0], float("nan"), -1, True]
"""Values of the wrong type for some argument or other (None where an argument is required)."""


@pytest.fixture(scope="module")
def instances(platform):
    scenario = load_scenario("paper").set("duration", 0.1)
    sim = _core.Simulation(platform, scenario.to_json())
    batch = _core.Batch([platform], [scenario.to_json()], 1)
    batch.wait(30.0)
    result = stewart.simulate.run(scenario)
    return {
        _core.Platform: platform,
        _core.Controller: load_controller("paper"),
        _core.Simulation: sim,
        _core.Batch: batch,
        stewart.Scenario: scenario,
        stewart.SimulationResult: result,
    }


def _valid(platform, instances):
    """A valid value for each argument name, so that one wrong argument is reached."""
    result = instances[stewart.SimulationResult]
    recording = stewart.simulate.recording_from_result(result)
    home, rot = platform.home_position, platform.home_rotation
    legs = platform.inverse_kinematics(home, rot)["lengths"]
    n = 300
    return {
        "position": home,
        "rotation": rot,
        "guess_position": home,
        "guess_rotation": rot,
        "euler": np.array([0.1, 0.2, 0.3]),
        "rates": np.zeros(3),
        "angular_velocity": np.zeros(3),
        "quaternion": np.array([1.0, 0.0, 0.0, 0.0]),
        "twist": np.zeros(6),
        "twist_rate": np.zeros(6),
        "leg_twist": np.zeros(6),
        "wrench": np.zeros(6),
        "wrench_ext": np.zeros(6),
        "leg_forces": np.zeros(6),
        "leg_force": 0.0,
        "torque": 0.0,
        "current": 0.0,
        "length": 1.7,
        "angle": 0.0,
        "leg_rate": 0.0,
        "leg_acceleration": 0.0,
        "lengths": legs,
        "leg_lengths": legs,
        "leg_rates": np.zeros(6),
        "motor_currents": np.zeros(6),
        "reflected_inertia": np.ones(6),
        "platform": platform,
        "platforms": [platform],
        "text": stewart.preset_path("reference").read_text(),
        "time": 0.0,
        "until": 0.01,
        "timeout": 0.01,
        "dt": 1e-3,
        "mass": 20.0,
        "damping": 300.0,
        "stiffness": 500.0,
        "force": 10.0,
        "t": 0.5,
        "natural_frequency": 5.0,
        "damping_ratio": 0.7,
        "compliance": 0.002,
        "source": "reference",
        "name": "reference",
        "dotted": "duration",
        "recording": recording,
        "result": result,
        "est": stewart.recording.estimate(platform, recording),
        "scenario": instances[stewart.Scenario],
        "path": "file.csv",
        "out_dir": "run",
        "_estimation_arrays": (np.arange(n) * 1e-3, np.tile(legs, (n, 1)), np.zeros((n, 6))),
    }


def _callables(instances):
    """(label, callable) for every public function of stewart and stewart._core and every public
    method of their classes, and the file functions of the modules that read and write."""
    seen = []
    modules = [
        (stewart, stewart.__all__),
        (_core, [n for n in dir(_core) if not n.startswith("_")]),
        (stewart.recording, ["read_recording", "write_recording", "write_estimate", "estimate"]),
        (stewart.recording, ["plot_estimate"]),
        (stewart.scenario, ["read_reference_csv", "scenario_path"]),
        (stewart.simulate, ["write_outputs", "recording_from_result"]),
        (stewart.replay, ["write_replay"]),
    ]
    for module, names in modules:
        for name in names:
            obj = getattr(module, name)
            if inspect.isclass(obj):
                if issubclass(obj, BaseException):
                    continue
                inst = instances.get(obj)
                for attr, member in inspect.getmembers(obj):
                    if attr.startswith("_") or isinstance(member, property):
                        continue
                    if inst is not None and callable(getattr(inst, attr, None)):
                        seen.append((f"{obj.__name__}.{attr}", getattr(inst, attr)))
                    elif isinstance(inspect.getattr_static(obj, attr), staticmethod):
                        seen.append((f"{obj.__name__}.{attr}", member))
                seen.append((obj.__name__, obj))
            elif callable(obj):
                seen.append((f"{module.__name__}.{name}", obj))
    return seen


def _parameters(fn):
    try:
        return list(inspect.signature(fn).parameters.values())
    except (TypeError, ValueError):
        return None


@pytest.fixture(scope="module")
def calls(instances, platform):
    valid = _valid(platform, instances)
    out = []
    for label, fn in _callables(instances):
        params = _parameters(fn)
        if params is None or not params:
            continue
        params = [p for p in params if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
        if params:
            out.append((label, fn, params))
    return out, valid


def test_every_public_callable_is_found(calls):
    labels = {label for label, _, _ in calls[0]}
    for must in (
        "stewart.load_platform",
        "Controller.update",
        "Platform.forward_kinematics",
        "Platform.from_toml",
        "stewart._core.estimate_wrench",
        "stewart._core.identify",
        "Batch",
        "Simulation.advance",
        "stewart.run",
        "Scenario.set",
        "stewart.recording.read_recording",
    ):
        assert must in labels, sorted(labels)


def _arguments(label, params, wrong_at, bad, valid):
    args = {}
    arrays = valid["_estimation_arrays"]
    for i, p in enumerate(params):
        if i == wrong_at:
            args[p.name] = bad
        elif label.endswith(("estimate_wrench", "identify")) and p.name in (
            "time",
            "leg_lengths",
            "currents",
        ):
            args[p.name] = arrays[("time", "leg_lengths", "currents").index(p.name)]
        elif label == "stewart.replay.write_replay" and p.name == "result":
            args[p.name] = bad
        elif p.name in valid:
            args[p.name] = valid[p.name]
        elif p.default is not p.empty:
            args[p.name] = p.default
        else:
            args[p.name] = bad
    return args


@settings(max_examples=400, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_any_wrong_type_raises_a_stewart_error(calls, data, tmp_path_factory, monkeypatch):
    # Property: one argument (any) of any public callable given a value of any wrong type, the
    # others valid: the call raises a StewartError or (a wrong value that happens to be
    # acceptable, None for an optional argument) returns. Never another exception.
    found, valid = calls
    label, fn, params = data.draw(st.sampled_from(found), label="callable")
    wrong_at = data.draw(st.integers(0, len(params) - 1), label="argument")
    bad = data.draw(st.sampled_from(WRONG), label="value")
    args = _arguments(label, params, wrong_at, bad, valid)
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))  # a path-like wrong value writes here
    positional = [args[p.name] for p in params if p.kind == p.POSITIONAL_ONLY]
    keywords = {p.name: args[p.name] for p in params if p.kind != p.POSITIONAL_ONLY}
    try:
        fn(*positional, **keywords)
    except stewart.StewartError:
        pass


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda p, c: stewart.load_platform(5), "source"),
        (lambda p, c: stewart.load_platform(None), "source"),
        (lambda p, c: stewart.load_scenario(3.5), "source"),
        (
            lambda p, c: c.update(time=None, leg_lengths=np.ones(6), motor_currents=np.zeros(6)),
            "time",
        ),
        (lambda p, c: c.update("now", np.ones(6), np.zeros(6)), "time"),
        (lambda p, c: c.update(0.0, np.ones(6), np.zeros(6), drive_fault="no"), "drive_fault"),
        (lambda p, c: c.update(0.0, "legs", np.zeros(6)), "leg_lengths"),
        (lambda p, c: c.reset(None), "time"),
        (lambda p, c: p.forward_kinematics(np.ones(6) * 1.7, max_iterations=2.5), "max_iterations"),
        (lambda p, c: p.forward_kinematics(np.ones(6) * 1.7, tolerance="small"), "tolerance"),
        (lambda p, c: p.inverse_kinematics(object(), np.eye(3)), "position"),
        (lambda p, c: stewart.Platform.from_toml(5), "text"),
        (lambda p, c: _core.Controller(None, "{}"), "platform"),
        (lambda p, c: _core.Simulation(p, 5), "scenario_json"),
        (lambda p, c: _core.estimate_wrench(p, [0.0, 1.0], np.ones((2, 6)), 0, method=1), "method"),
        (lambda p, c: _core.Batch([p, "p"], ["{}", "{}"]), "platforms[1]"),
        (lambda p, c: stewart.admittance_step_response("m", 1, 1, 1, 1), "mass"),
        (
            lambda p, c: stewart.angular_velocity_to_euler_zxz_rates([0, 1, 0], [0, 0, 0], "x"),
            "min_sin_theta",
        ),
        (lambda p, c: stewart.run("paper"), "scenario"),
        (lambda p, c: p.leg_length_to_motor_angle("1.7"), "length"),
        (lambda p, c: p.leg_length_to_motor_angle(["1.7", "1.8"]), "length"),
        (lambda p, c: p.friction_force(None), "leg_rate"),
        (lambda p, c: p.friction_force([1j]), "leg_rate"),
        (lambda p, c: c.update(0.0, [1.7, None, 1.7, 1.7, 1.7, 1.7], np.zeros(6)), "leg_lengths"),
    ],
)
def test_regression_wrong_argument_types_raise_argument_type_error_naming_it(platform, call, name):
    controller = load_controller("paper")
    with pytest.raises(stewart.ArgumentTypeError, match=re.escape(f"`{name}`")) as info:
        call(platform, controller)
    assert isinstance(info.value, TypeError) and isinstance(info.value, stewart.InputError)
    assert len(str(info.value).splitlines()) == 1


def test_argument_type_error_is_in_the_tree():
    assert issubclass(stewart.ArgumentTypeError, stewart.InputError)
    assert issubclass(stewart.ArgumentTypeError, stewart.StewartError)
    assert issubclass(stewart.ArgumentTypeError, TypeError)
    assert stewart.ArgumentTypeError is _core.ArgumentTypeError


def test_a_negative_count_is_an_input_error_not_an_overflow(platform):
    with pytest.raises(stewart.InputError, match="max_iterations"):
        platform.forward_kinematics(np.ones(6) * 1.7, max_iterations=-1)
    scenario = json.dumps({})
    with pytest.raises(stewart.StewartError):
        _core.Batch([], [], -3)
    del scenario
