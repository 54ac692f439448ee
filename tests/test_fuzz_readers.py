"""Property-based fuzzing of the file readers: any text, or any mutation of a valid file, is
either accepted or refused with a StewartError; never another exception, never a crash.

Runs in the test suite with a bounded budget; docs/safety.md records longer runs.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stewart
from stewart._core import Simulation
from stewart.recording import read_recording
from stewart.scenario import load_scenario

EXAMPLES = int(os.environ.get("STEWART_FUZZ_EXAMPLES", "150"))
REFERENCE = stewart.preset_path("reference").read_text()
PLATFORM = stewart.load_platform("reference")
SCENARIO = json.loads(load_scenario("paper-1khz").set("duration", 0.01).to_json())


def mutate(text: str, data: st.DataObject) -> str:
    """Deletes, duplicates or replaces a few slices of the text."""
    for _ in range(data.draw(st.integers(1, 4))):
        if not text:
            break
        i = data.draw(st.integers(0, len(text) - 1))
        j = data.draw(st.integers(i, min(len(text), i + 40)))
        op = data.draw(st.sampled_from(["delete", "dup", "replace"]))
        if op == "delete":
            text = text[:i] + text[j:]
        elif op == "dup":
            text = text[:j] + text[i:j] + text[j:]
        else:
            text = text[:i] + data.draw(st.text(max_size=12)) + text[j:]
    return text


fuzz = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@fuzz
@given(st.data())
def test_platform_reader_refuses_or_accepts_mutated_files(data):
    text = mutate(REFERENCE, data)
    try:
        p = stewart.Platform.from_toml(text)
    except stewart.StewartError:
        return
    assert p.min_length < p.max_length


@fuzz
@given(st.text(max_size=400))
def test_platform_reader_on_arbitrary_text(text):
    with pytest.raises(stewart.StewartError):
        stewart.Platform.from_toml(text)


def _perturb(value, data: st.DataObject):
    choice = data.draw(st.integers(0, 5))
    if choice == 0:
        return data.draw(st.floats(allow_nan=True, allow_infinity=True))
    if choice == 1:
        return data.draw(st.text(max_size=5))
    if choice == 2:
        return None
    if choice == 3:
        return [value, value]
    if choice == 4:
        return {"x": value}
    return -value if isinstance(value, (int, float)) and not isinstance(value, bool) else value


@fuzz
@given(st.data())
def test_scenario_reader_refuses_or_accepts_perturbed_fields(data):
    fields = json.loads(json.dumps(SCENARIO))
    paths = []

    def walk(node, prefix):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, (*prefix, k))
        paths.append(prefix)

    walk(fields, ())
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from([p for p in paths if p]))
        node = fields
        for k in path[:-1]:
            node = node[k] if isinstance(node, dict) and k in node else {}
        if isinstance(node, dict) and path[-1] in node:
            node[path[-1]] = _perturb(node[path[-1]], data)
    try:
        text = json.dumps(fields, allow_nan=True)
        sim = Simulation(PLATFORM, text)
        sim.advance(0.01)
    except stewart.StewartError:
        return


@fuzz
@given(st.data())
def test_recording_reader_refuses_or_accepts_mutated_csv(tmp_path_factory, data):
    header = "time," + ",".join(f"leg_length_{i}" for i in range(1, 7)) + ","
    header += ",".join(f"motor_current_{i}" for i in range(1, 7))
    rows = [f"{k * 0.001}," + ",".join(["1.7"] * 6) + "," + ",".join(["0.5"] * 6) for k in range(6)]
    text = mutate(header + "\n" + "\n".join(rows) + "\n", data)
    path = tmp_path_factory.mktemp("fuzz") / "r.csv"
    path.write_text(text, encoding="utf-8")
    try:
        rec = read_recording(path)
    except stewart.StewartError:
        return
    assert np.all(np.diff(rec.time) > 0) and np.isfinite(rec.leg_lengths).all()


COMMANDED: list[int] = []
HOME_LEGS = PLATFORM.inverse_kinematics(PLATFORM.home_position, PLATFORM.home_rotation)["lengths"]
_ANY = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e300, 1e300),
    st.sampled_from([1.7, 1.75, 0.5, 0.0, -1.0]),
)


@fuzz
@given(st.data())
def test_the_controller_entry_point_refuses_or_survives_anything(data):
    # Any sequence of measurements (numbers of any size, NaN, infinity, wrong shapes, strings)
    # and references gives either a StewartError or outputs; when commanding, the commands
    # are finite and inside the stroke less the margin.
    from stewart.controller import load_controller

    ctl = load_controller("paper-1khz", PLATFORM)
    lo, hi = PLATFORM.min_length + 0.01 - 1e-12, PLATFORM.max_length - 0.01 + 1e-12
    t = 0.0
    commanded = 0
    for _ in range(data.draw(st.integers(1, 30))):
        t += data.draw(st.sampled_from([1e-3, 1e-3, 1e-3, 2e-3, -1e-3, float("nan")]))
        if data.draw(st.booleans()):
            # Near a real pose: the home legs, perturbed (often enough to enable and run).
            noise = data.draw(st.lists(st.floats(-1e-3, 1e-3), min_size=6, max_size=6))
            lengths = HOME_LEGS + np.array(noise)
        else:
            shape = data.draw(st.sampled_from([(6,), (6,), (5,), (2, 6), ()]))
            raw = np.array(data.draw(st.lists(_ANY, min_size=12, max_size=12)))
            lengths = raw[: int(np.prod(shape))].reshape(shape)
        # Any numbers, or a drive's (a current beyond 1e6 A is no measurement and keeps the
        # controller from enabling: without these few examples would command).
        currents = data.draw(
            st.one_of(
                st.lists(_ANY, min_size=6, max_size=6),
                st.lists(st.floats(-20.0, 20.0), min_size=6, max_size=6),
                st.lists(st.sampled_from([0.5, -0.5, 1.0, 2.0]), min_size=6, max_size=6),
                st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6),
                st.just("x"),
            )
        )
        position = data.draw(st.one_of(st.none(), st.lists(_ANY, min_size=3, max_size=3)))
        try:
            out = ctl.update(t, lengths, currents, position=position)
        except stewart.StewartError:
            continue
        if out["commanding"]:
            commanded += 1
            cmd = out["leg_position_cmd"]
            assert np.isfinite(cmd).all() and (cmd >= lo).all() and (cmd <= hi).all(), cmd
    COMMANDED.append(commanded)


def test_the_controller_fuzzing_reached_running_controllers():
    # The fuzzing above must not only ever see refusals: a good share of examples commanded.
    if COMMANDED:
        assert sum(c > 0 for c in COMMANDED) > len(COMMANDED) / 4, COMMANDED
