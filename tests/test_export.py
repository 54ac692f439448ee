"""MCAP export of a run and of a recording, read back with the ``mcap`` package's reader.

Channels, schemas (Foxglove's names, JSON schemas), message counts and values against
``log.csv``; every message valid against its channel's schema.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from test_view import read_log, short_run

import stewart
from stewart.cli import main


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    return short_run(tmp_path_factory.mktemp("export"))


@pytest.fixture(scope="module")
def log(run) -> dict[str, np.ndarray]:
    return read_log(run)


def _read(path: Path):
    """The file's summary and its messages by topic (JSON decoded), by the mcap reader."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        by_topic: dict[str, list] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            by_topic.setdefault(channel.topic, []).append((message.log_time, message.data))
    return summary, by_topic


def _schemas(summary) -> dict[str, str]:
    return {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}


def test_mcap_of_a_run_has_foxglove_and_ros_channels_matching_the_log(run, log, tmp_path):
    path = tmp_path / "run.mcap"
    assert main(["export", str(run), "--mcap", str(path)]) == 0
    summary, messages = _read(path)
    assert _schemas(summary) == {
        "/tf": "foxglove.FrameTransforms",
        "/platform/geometry": "foxglove.SceneUpdate",
        "/platform/markers": "foxglove.SceneUpdate",
        "/platform/wrench_estimated": "geometry_msgs/msg/WrenchStamped",
        "/platform/wrench_applied": "geometry_msgs/msg/WrenchStamped",
        "/legs/joint_states": "sensor_msgs/msg/JointState",
        "/supervisor/state": "stewart/msg/SupervisorState",
        "/supervisor/events": "foxglove.Log",
    }
    n = log["time_s"].size
    counts = {
        summary.channels[c].topic: k for c, k in summary.statistics.channel_message_counts.items()
    }
    changes = 1 + int((np.diff(log["supervisor_state"]) != 0).sum())
    assert counts == {
        "/tf": n,
        "/platform/geometry": 1,
        "/platform/markers": n,
        "/platform/wrench_estimated": n,
        "/platform/wrench_applied": n,
        "/legs/joint_states": n,
        "/supervisor/state": changes,
        "/supervisor/events": len(
            json.loads((run / "run.json").read_text())["summary"]["supervisor_events"]
        ),
    }
    decoded = {t: [json.loads(d) for _, d in m] for t, m in messages.items()}
    times = np.array([t for t, _ in messages["/legs/joint_states"]]) / 1e9
    np.testing.assert_allclose(times, log["time_s"], atol=1e-9)
    # Legs: position the encoders, velocity the drives', effort the motor force from the
    # filtered current (the core's current -> torque -> leg force).
    joints = decoded["/legs/joint_states"]
    assert joints[0]["name"] == [f"leg_{i}" for i in range(1, 7)]
    position = np.array([m["position"] for m in joints])
    velocity = np.array([m["velocity"] for m in joints])
    effort = np.array([m["effort"] for m in joints])
    np.testing.assert_allclose(position[:, 2], log["leg_length_3_m"], atol=1e-9)
    np.testing.assert_allclose(velocity[:, 5], log["leg_rate_6_m_s"], atol=1e-9)
    platform = stewart.load_platform("reference")
    currents = np.column_stack([log[f"current_filtered_{i}_a"] for i in range(1, 7)])
    force = platform.motor_torque_to_leg_force(platform.current_to_motor_torque(currents))
    np.testing.assert_allclose(effort, force, rtol=1e-9, atol=1e-9)
    # Wrenches as logged, base frame.
    est = decoded["/platform/wrench_estimated"]
    assert est[0]["header"]["frame_id"] == "base"
    np.testing.assert_allclose([m["wrench"]["force"]["x"] for m in est], log["est_fx_n"], atol=1e-9)
    applied = decoded["/platform/wrench_applied"]
    np.testing.assert_allclose(
        [m["wrench"]["force"]["z"] for m in applied], log["applied_fz_n"], atol=1e-9
    )
    # Frames: base -> platform is the measured pose; the legs' frames sit on the base joints.
    tf = decoded["/tf"]
    children = [t["child_frame_id"] for t in tf[0]["transforms"]]
    assert children == ["platform", "platform_reference", *[f"leg_{i}" for i in range(1, 7)]]
    z = [m["transforms"][0]["translation"]["z"] for m in tf]
    np.testing.assert_allclose(z, log["meas_z_m"], atol=1e-9)
    zr = [m["transforms"][1]["translation"]["z"] for m in tf]
    np.testing.assert_allclose(zr, log["ref_z_m"], atol=1e-9)
    leg1 = tf[0]["transforms"][2]["translation"]
    np.testing.assert_allclose([leg1["x"], leg1["y"], leg1["z"]], platform.base_joints[0])
    # Markers: the legs as six segments from the base joints, the forces as arrows.
    markers = decoded["/platform/markers"]
    ids = [e["id"] for e in markers[0]["entities"]]
    assert ids == ["legs", "wrench_estimated", "wrench_applied"]
    k = int(np.argmax(np.abs(log["applied_fx_n"])))
    legs = markers[k]["entities"][0]["lines"][0]
    assert legs["type"] == 2 and len(legs["points"]) == 12 and len(legs["colors"]) == 12
    a = np.array([[p["x"], p["y"], p["z"]] for p in legs["points"]])
    lengths = np.linalg.norm(a[1::2] - a[0::2], axis=1)
    np.testing.assert_allclose(
        lengths, [log[f"leg_length_{i}_m"][k] for i in range(1, 7)], atol=1e-6
    )
    from stewart.view.geometry import ARROW_SCALE

    arrow = markers[k]["entities"][2]["arrows"][0]
    magnitude = np.linalg.norm([log[f"applied_f{c}_n"][k] for c in "xyz"])
    assert magnitude > 100
    assert arrow["shaft_length"] + arrow["head_length"] == pytest.approx(magnitude * ARROW_SCALE)
    assert decoded["/supervisor/state"][0]["state"] == "running"
    assert decoded["/supervisor/events"][0]["message"].startswith("reset")
    geometry = decoded["/platform/geometry"][0]["entities"]
    assert [e["frame_id"] for e in geometry] == ["base", "platform", "platform_reference"]


def test_every_message_is_valid_against_its_schema(run, tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    path = tmp_path / "run.mcap"
    stewart.view.write_mcap(run, path)
    from mcap.reader import make_reader

    checked: dict[str, int] = {}
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if checked.get(channel.topic, 0) >= 5:
                continue
            jsonschema.validate(json.loads(message.data), json.loads(schema.data))
            checked[channel.topic] = checked.get(channel.topic, 0) + 1
    assert len(checked) == 8


def _foxglove_readable(schema: dict, where: str) -> None:
    """Foxglove's JSON schema reader: one type per field, objects with their properties."""
    assert schema["type"] == "object" and isinstance(schema.get("properties"), dict), where
    for name, field in schema["properties"].items():
        kind = field["type"]
        assert kind in ("boolean", "string", "number", "integer", "object", "array"), where + name
        if kind == "object":
            _foxglove_readable(field, f"{where}.{name}")
        if kind == "array":
            item = field["items"]
            assert item["type"] in ("boolean", "string", "number", "integer", "object")
            if item["type"] == "object":
                _foxglove_readable(item, f"{where}.{name}[]")


def test_every_schema_is_one_foxglove_can_read():
    from stewart.view.schemas import SCHEMAS

    for name, schema in SCHEMAS.items():
        _foxglove_readable(schema, name)


def test_mcap_of_a_recording_leaves_out_what_a_machine_does_not_know(run, log, tmp_path):
    path = tmp_path / "rec.mcap"
    assert main(["export", str(run / "recording.csv"), "--mcap", str(path)]) == 0
    summary, messages = _read(path)
    assert set(_schemas(summary)) == {
        "/tf",
        "/platform/geometry",
        "/platform/markers",
        "/platform/wrench_estimated",
        "/legs/joint_states",
    }
    tf = [json.loads(d) for _, d in messages["/tf"]]
    assert len(tf) == log["time_s"].size
    # The pose is the core's forward kinematics of the recorded lengths: the log's measured pose.
    x = [m["transforms"][0]["translation"]["x"] for m in tf]
    np.testing.assert_allclose(x, log["meas_x_m"], atol=1e-6)
    joints = [json.loads(d) for _, d in messages["/legs/joint_states"]]
    np.testing.assert_allclose([m["position"][0] for m in joints], log["leg_length_1_m"], atol=1e-9)


def test_write_mcap_takes_a_run_in_memory(run, tmp_path):
    # What another writer (a machine's run) calls: a result, not a folder.
    from stewart.scenario import load_scenario
    from stewart.simulate import run as simulate

    result = simulate(load_scenario(run.parent / "short.toml").set("duration", 0.2))
    path = stewart.view.write_mcap(result, tmp_path / "mem.mcap")
    summary, _ = _read(path)
    counts = summary.statistics.channel_message_counts
    tf = next(c for c, ch in summary.channels.items() if ch.topic == "/tf")
    assert counts[tf] == result.data.shape[0] == 11
    # A machine's recording in memory, on its platform: the same channels as from its file.
    from stewart.recording import read_recording

    rec = read_recording(run / "recording.csv")
    path = stewart.view.write_mcap(rec, tmp_path / "rec.mcap", platform="reference")
    _, messages = _read(path)
    assert len(messages["/legs/joint_states"]) == rec.time.size
    assert "/supervisor/state" not in messages


def test_without_mcap_the_export_says_what_to_install(run, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mcap", None)
    monkeypatch.setitem(sys.modules, "mcap.writer", None)
    out = tmp_path / "x.mcap"
    assert main(["export", str(run), "--mcap", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "pip install 'stewart[mcap]'" in err, err
    assert not out.exists()


def test_export_refuses_bad_outputs_and_sources(run, tmp_path, capsys):
    assert main(["export", str(run), "--mcap", str(tmp_path / "x.json")]) == 2
    assert ".mcap" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "none"), "--mcap", str(tmp_path / "x.mcap")]) == 2
    assert "no such run folder" in capsys.readouterr().err
    assert not (tmp_path / "x.mcap").exists()


def _effort(path: Path) -> np.ndarray:
    _, messages = _read(path)
    rows = [json.loads(d)["effort"] for _, d in messages["/legs/joint_states"]]
    return np.array([[np.nan if v is None else v for v in r] for r in rows], dtype=float)


@pytest.mark.parametrize("method", ["momentum", "kalman"])
def test_momentum_and_kalman_runs_export_the_raw_currents_as_effort(run, tmp_path, method):
    # Their current_filtered_* is NaN by design (docs/formats.md): the export used to refuse
    # the run ("`current` must be finite"); the drives' force comes from current_raw_* then.
    pytest.importorskip("mcap")
    from stewart.scenario import load_scenario
    from stewart.simulate import run as simulate

    scenario = load_scenario(run.parent / "short.toml").set("duration", 0.2)
    result = simulate(scenario.set("estimator.method", method))
    assert np.isnan(result.column("current_filtered_1_a")).all()
    effort = _effort(stewart.view.write_mcap(result, tmp_path / f"{method}.mcap"))
    raw = np.column_stack([result.column(f"current_raw_{i}_a") for i in range(1, 7)])
    p = result.scenario.platform()
    expected = p.motor_torque_to_leg_force(p.current_to_motor_torque(raw))
    np.testing.assert_allclose(effort, expected, rtol=1e-12)


def test_a_sample_without_a_current_exports_a_null_effort_not_a_refused_run(run, tmp_path):
    # A machine's log (current_raw_* only) with a current missing in one sample: that leg's
    # effort there is null, every other value as it was.
    pytest.importorskip("mcap")
    from stewart.view import Log

    columns = read_log(run)
    names = [c for c in columns if not c.startswith("current_filtered")]
    data = np.column_stack([columns[c] for c in names])
    data[5, names.index("current_raw_2_a")] = np.nan
    log = Log("machine", names, data, stewart.load_platform("reference"))
    effort = _effort(stewart.view.write_mcap(log, tmp_path / "nan.mcap"))
    assert np.isnan(effort[5, 1]) and np.isfinite(np.delete(effort.ravel(), 5 * 6 + 1)).all()
    p = log.platform
    expected = p.motor_torque_to_leg_force(p.current_to_motor_torque(columns["current_raw_1_a"]))
    np.testing.assert_allclose(effort[:, 0], expected, rtol=1e-12)


def machine_like_run(run: Path, folder: Path, stop_at: float = 1.0) -> Path:
    """A machine's run folder made of the short run's: no applied_* nor current_filtered_*,
    no measured pose from ``stop_at`` (stopping, then stopped 0.2 s later), its events at the
    top level of run.json and an older record's machine file, relative (beside the log)."""
    columns = read_log(run)
    names = [c for c in columns if not c.startswith(("applied_", "current_filtered_"))]
    data = np.column_stack([columns[c] for c in names])
    t = data[:, 0]
    for c in names:
        if c.startswith("meas_"):
            data[t >= stop_at, names.index(c)] = np.nan
    state = names.index("supervisor_state")
    data[:, state] = np.where(t < stop_at, 1, np.where(t < stop_at + 0.2, 3, 4))
    folder.mkdir()
    header = ",".join(names)
    np.savetxt(folder / "log.csv", data, delimiter=",", header=header, comments="", fmt="%.10g")
    root = Path(__file__).resolve().parents[1]
    (folder / "sim.toml").write_text((root / "machines" / "sim.toml").read_text())
    events = [(0.0, "reset", "running"), (stop_at, "stop_request", "stopping")]
    events.append((stop_at + 0.2, "stop_complete", "stopped"))
    record = {
        "machine_file": "sim.toml",
        "supervisor_events": [{"time_s": a, "cause": b, "state": c} for a, b, c in events],
    }
    (folder / "run.json").write_text(json.dumps(record))
    return folder


def test_a_machines_run_exports_its_events_its_stop_and_no_applied_wrench(
    run, tmp_path, monkeypatch
):
    # machine run: its events (top-level supervisor_events) were lost, the states after the
    # stop (no measured pose) skipped, a wrench_applied channel of nulls written, and its
    # machine file (kept relative) not found from another folder.
    pytest.importorskip("mcap")
    folder = machine_like_run(run, tmp_path / "machine")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert stewart.view.load_log(folder).events[-1] == (1.2, "stop_complete", "stopped")
    assert main(["export", str(folder), "--mcap", str(tmp_path / "m.mcap")]) == 0
    summary, messages = _read(tmp_path / "m.mcap")
    assert "/platform/wrench_applied" not in _schemas(summary)
    events = [(t / 1e9, json.loads(d)["message"]) for t, d in messages["/supervisor/events"]]
    assert events == [
        (0.0, "reset -> running"),
        (1.0, "stop_request -> stopping"),
        (pytest.approx(1.2), "stop_complete -> stopped"),
    ]
    states = [(t / 1e9, json.loads(d)["state"]) for t, d in messages["/supervisor/state"]]
    assert states == [(0.0, "running"), (1.0, "stopping"), (pytest.approx(1.2), "stopped")]
    assert len(messages["/tf"]) == int((read_log(run)["time_s"] < 1.0).sum())


def test_supervisor_events_after_the_last_sample_with_a_pose_reach_the_mcap(run, tmp_path):
    # messages() emitted events only inside its per-sample loop: those after the last sample
    # drawn (the stop itself, once the controller no longer measures) never reached the file.
    pytest.importorskip("mcap")
    from stewart.view.geometry import load_motion
    from stewart.view.mcap_export import messages

    folder = machine_like_run(run, tmp_path / "machine", stop_at=1.0)
    motion, _ = load_motion(folder)
    motion.events.append((1.55, "fault", "fault"))  # after every row of the log too
    out = [(topic, ns, m) for topic, ns, m in messages(motion) if topic == "/supervisor/events"]
    assert [m["message"] for _, _, m in out][-2:] == ["stop_complete -> stopped", "fault -> fault"]
    assert out[-1][1] == 1_550_000_000
    stamps = [ns for _, ns, _ in messages(motion)]
    assert stamps[1:] == sorted(stamps[1:])  # in time order (after the geometry)
