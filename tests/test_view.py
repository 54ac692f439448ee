"""The run in Rerun (.rrd read back by Rerun's own reader) and as an animation (GIF frames).

A short run of the paper's scenario (1.6 s at 50 Hz, a push from 0.4 s to 1.2 s) is written
once; each format is read back with its own reader and checked against ``log.csv``.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import stewart
from stewart.cli import main
from stewart.scenario import scenario_path

DURATION = 1.6


def short_run(root: Path) -> Path:
    """Write a 1.6 s run of the paper's scenario with a push into ``root/run``; return it."""
    text = scenario_path("paper").read_text()
    text = text.replace('platform = "../presets/reference.toml"', 'platform = "reference"')
    text = text.replace("duration = 15.0", f"duration = {DURATION}")
    text = text.replace("start = 6.0\nend = 8.0", "start = 0.4\nend = 1.2")
    (root / "short.toml").write_text(text)
    run = root / "run"
    argv = ["simulate", str(root / "short.toml"), "--out", str(run), "--quiet", "--no-plots"]
    assert main(argv) == 0
    return run


def read_log(run: Path) -> dict[str, np.ndarray]:
    """``log.csv`` by column name (units stripped), read without stewart's code."""
    header = (run / "log.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(run / "log.csv", delimiter=",", skiprows=1)
    return {h.split(" [")[0]: data[:, j] for j, h in enumerate(header)}


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    return short_run(tmp_path_factory.mktemp("view"))


@pytest.fixture(scope="module")
def log(run) -> dict[str, np.ndarray]:
    return read_log(run)


def _chunks(path: Path) -> dict[str, list]:
    """Rerun's own reader: every chunk of the file's recording by entity path."""
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        out.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return out


def _column(batches: list, name: str) -> list:
    values: list = []
    for b in batches:
        if name in b.schema.names:
            values += b.column(name).to_pylist()
    return values


def _first(batches: list, name: str) -> np.ndarray:
    """The one value per row of a component (a batch of one), as an array."""
    rows = _column(batches, name)
    assert all(len(r) == 1 for r in rows), name
    return np.array([r[0] for r in rows], dtype=float)


def _times(batches: list) -> np.ndarray:
    return np.concatenate([b.column("time").cast("int64").to_numpy() for b in batches]) / 1e9


def test_rrd_holds_the_platform_legs_wrenches_and_series_of_the_log(run, log, tmp_path):
    rrd = tmp_path / "run.rrd"
    assert main(["view", str(run), "--save", str(rrd)]) == 0
    chunks = _chunks(rrd)
    n = log["time_s"].size
    for entity in (
        "/world/platform",
        "/world/reference",
        "/world/legs",
        "/world/wrench/estimated",
        "/world/wrench/applied",
        "/supervisor/state",
        "/series/est/est_fx_n",
        "/series/leg_length/leg_length_3_m",
    ):
        assert sum(b.num_rows for b in chunks[entity]) == n, entity
    for entity in ("/world/base/outline", "/world/platform/outline", "/world/reference/outline"):
        assert entity in chunks
    # The platform's pose is the log's measured pose, on the log's time line.
    platform = chunks["/world/platform"]
    np.testing.assert_allclose(_times(platform), log["time_s"], atol=1e-9)
    translation = _first(platform, "Transform3D:translation")
    np.testing.assert_allclose(translation[:, 2], log["meas_z_m"], atol=1e-6)
    assert np.ptp(translation[:, 2]) > 0.1  # the platform moves
    # Each leg's segment runs between its joints: as long as the encoders say.
    ends = np.array(_column(chunks["/world/legs"], "LineStrips3D:strips"), dtype=float)
    assert ends.shape == (n, 6, 2, 3)
    lengths = np.linalg.norm(ends[:, :, 1] - ends[:, :, 0], axis=-1)
    expected = np.column_stack([log[f"leg_length_{i}_m"] for i in range(1, 7)])
    np.testing.assert_allclose(lengths, expected, atol=1e-5)
    # The arrows are the forces, at the platform origin.
    arrows = chunks["/world/wrench/applied"]
    vectors = _first(arrows, "Arrows3D:vectors")
    origins = _first(arrows, "Arrows3D:origins")
    from stewart.view.geometry import ARROW_SCALE

    np.testing.assert_allclose(vectors[:, 0], log["applied_fx_n"] * ARROW_SCALE, atol=1e-5)
    np.testing.assert_allclose(origins[:, 0], log["meas_x_m"], atol=1e-6)
    assert np.abs(vectors[:, 0]).max() > 0.3  # the 100 N push
    est = _first(chunks["/series/est/est_fx_n"], "Scalars:scalars")
    np.testing.assert_allclose(est, log["est_fx_n"], rtol=1e-6, atol=1e-6)
    state = _first(chunks["/supervisor/state"], "Scalars:scalars")
    np.testing.assert_array_equal(state, log["supervisor_state"])
    events = _column(chunks["/supervisor/events"], "TextLog:text")
    assert events and events[0][0].startswith("reset")
    from rerun.chunk import RrdReader

    assert RrdReader(rrd).blueprints(), "the default layout is in the file"


def test_rrd_of_a_recording_has_the_pose_from_forward_kinematics(run, log, tmp_path):
    rrd = tmp_path / "rec.rrd"
    assert main(["view", str(run / "recording.csv"), "--save", str(rrd)]) == 0
    chunks = _chunks(rrd)
    translation = _first(chunks["/world/platform"], "Transform3D:translation")
    np.testing.assert_allclose(translation[:, 0], log["meas_x_m"], atol=1e-6)
    np.testing.assert_allclose(translation[:, 2], log["meas_z_m"], atol=1e-6)
    assert "/world/wrench/estimated" in chunks
    assert "/world/wrench/applied" not in chunks  # a machine does not know it
    assert "/supervisor/state" not in chunks


def test_the_geometry_is_the_cores(run):
    # The platform joints drawn are the core's inverse kinematics at the measured pose: the
    # platform frame's joints carried by the pose land on them.
    from stewart.view import load_motion

    motion, files = load_motion(run)
    assert {Path(f).name for f in files} == {"log.csv", "run.json"}
    world = np.einsum("nij,kj->nki", motion.rotation, motion.platform_joints_local)
    np.testing.assert_allclose(world + motion.position[:, None], motion.platform_joints, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(motion.platform_joints - motion.base_joints, axis=-1),
        motion.lengths,
        atol=1e-6,
    )


def _gif_frames(path: Path) -> tuple[list[np.ndarray], list[int]]:
    from PIL import Image

    frames, durations = [], []
    with Image.open(path) as im:
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")).astype(int))
            durations.append(int(im.info["duration"]))
    return frames, durations


def test_animation_frames_show_the_platform_moving_in_real_time(run, tmp_path):
    gif = tmp_path / "run.gif"
    assert main(["animate", str(run), "--out", str(gif), "--max-frames", "12"]) == 0
    frames, durations = _gif_frames(gif)
    assert 2 <= len(frames) <= 12
    for f in frames:
        # Not blank: dark lines (legs, outlines, text) on the light background.
        assert (f.sum(axis=-1) < 300).mean() > 0.003
        assert f.std() > 10
    # The platform moves: frames differ beyond the time stamp (the top strip).
    first, last = frames[0][40:], frames[-1][40:]
    assert (np.abs(first - last).sum(axis=-1) > 60).sum() > 500

    # Coloured legs (force) and arrows appear during the push, never at the start.
    def coloured(f: np.ndarray) -> int:
        return int(((f.max(axis=-1) - f.min(axis=-1)) > 80).sum())

    assert max(coloured(f) for f in frames) > coloured(frames[0]) + 100
    # Played back in real time (to a GIF's 10 ms ticks).
    assert abs(sum(durations[:-1]) / 1000 - DURATION) < 0.1 * DURATION


def test_simulate_animate_writes_the_animation_into_the_run(run, tmp_path):
    out = tmp_path / "again"
    scenario = run.parent / "short.toml"
    argv = ["simulate", str(scenario), "--out", str(out), "--quiet", "--no-plots", "--animate"]
    assert main(argv) == 0
    assert (out / "animation.gif").stat().st_size > 10_000
    frames, _ = _gif_frames(out / "animation.gif")
    assert len(frames) >= 20  # 15 fps over 1.6 s


def _fails(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith("stewart: error: "), err
    for needle in needles:
        assert needle in err, err


def test_without_rerun_the_view_says_what_to_install(run, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rerun", None)
    rrd = tmp_path / "x.rrd"
    _fails(capsys, ["view", str(run), "--save", str(rrd)], "pip install 'stewart[view]'")
    assert not rrd.exists()
    from stewart.extras import MissingDependencyError
    from stewart.view import save_rrd

    with pytest.raises(MissingDependencyError, match=r"stewart\[view\]"):
        save_rrd(run, rrd)


def test_without_a_display_the_view_says_to_save(run, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    _fails(capsys, ["view", str(run)], "no display", "--save FILE.rrd")


def test_bad_sources_are_named(run, tmp_path, capsys):
    _fails(capsys, ["view", str(tmp_path / "nope"), "--save", "x.rrd"], "nope", "no such run")
    empty = tmp_path / "empty"
    empty.mkdir()
    _fails(capsys, ["animate", str(empty)], "no log.csv")
    # A log of an older version: a column the view needs is missing, and named.
    old = tmp_path / "old"
    old.mkdir()
    (old / "run.json").write_text((run / "run.json").read_text())
    lines = (run / "log.csv").read_text().splitlines()
    cols = lines[0].split(",")
    keep = [j for j, c in enumerate(cols) if not c.startswith("leg_rate_")]
    (old / "log.csv").write_text(
        "\n".join(",".join(line.split(",")[j] for j in keep) for line in lines) + "\n"
    )
    _fails(capsys, ["animate", str(old)], "missing log column(s) leg_rate_1_m_s", "older")
    # A run whose platform file has gone: named, with the way out.
    gone = tmp_path / "gone"
    gone.mkdir()
    (gone / "log.csv").write_text((run / "log.csv").read_text())
    record = json.loads((run / "run.json").read_text())
    record["scenario"]["platform"] = str(tmp_path / "nowhere.toml")
    (gone / "run.json").write_text(json.dumps(record))
    _fails(capsys, ["animate", str(gone)], "run.json", "nowhere", "--platform")
    # Outputs: never onto an input, only the formats there are.
    _fails(capsys, ["view", str(run), "--save", str(run / "log.csv")], ".rrd")
    _fails(capsys, ["animate", str(run), "--out", str(tmp_path / "a.png")], ".gif or .mp4")


def test_mp4_without_ffmpeg_is_refused_before_any_work(run, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    _fails(capsys, ["animate", str(run), "--out", str(tmp_path / "a.mp4")], "ffmpeg")
    out = tmp_path / "sim"
    argv = ["simulate", str(run.parent / "short.toml"), "--out", str(out), "--animate", "mp4"]
    _fails(capsys, argv, "ffmpeg")
    assert not out.exists()


@pytest.mark.skipif(
    shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None, reason="needs ffmpeg"
)
def test_mp4_where_ffmpeg_is(run, tmp_path):
    mp4 = tmp_path / "run.mp4"
    assert main(["animate", str(run), "--out", str(mp4), "--max-frames", "8"]) == 0
    probe = ["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0"]
    probe += ["-show_entries", "stream=nb_read_frames,duration", "-of", "default=nw=1", str(mp4)]
    out = subprocess.run(probe, capture_output=True, text=True, check=True).stdout
    assert "nb_read_frames=8" in out, out
    duration = float(out.split("duration=")[1].split()[0])
    assert abs(duration - DURATION) < 0.3 * DURATION  # real time, to a frame


def test_the_python_api_takes_a_run_in_memory(run, tmp_path):
    from stewart.scenario import load_scenario
    from stewart.simulate import run as simulate
    from stewart.view import write_animation

    result = simulate(load_scenario(run.parent / "short.toml").set("duration", 0.4))
    gif = write_animation(result, tmp_path / "mem.gif", max_frames=3)
    assert len(_gif_frames(gif)[0]) == 3


def test_legs_coloured_by_stroke_follow_the_distance_to_its_ends(run, log, tmp_path):
    # --legs stroke: green at mid-stroke, red at an end; from the log's lengths and the
    # platform's stroke, independently of the view's code.
    rrd = tmp_path / "stroke.rrd"
    assert main(["view", str(run), "--save", str(rrd), "--legs", "stroke"]) == 0
    packed = np.array(_column(_chunks(rrd)["/world/legs"], "LineStrips3D:colors"), dtype=np.uint64)
    rgb = np.stack([(packed >> s) & 0xFF for s in (24, 16, 8)], axis=-1).astype(float)
    p = stewart.load_platform("reference")
    lengths = np.column_stack([log[f"leg_length_{i}_m"] for i in range(1, 7)])
    margin = np.minimum(lengths - p.min_length, p.max_length - lengths)
    half = (p.max_length - p.min_length) / 2
    greenness = rgb[..., 1] - rgb[..., 0]
    # The nearer a leg to an end, the redder: colour ranks follow the margin's.
    order = np.argsort(margin.ravel())
    assert np.corrcoef(margin.ravel()[order], greenness.ravel()[order])[0, 1] > 0.95
    assert margin.min() > 0.1 * half  # this run stays well inside: never full red
    assert (rgb[..., 0] < 230).all()


@pytest.mark.parametrize("bad", [None, 5, object(), 1j, b"x", ["a"]])
def test_wrong_types_raise_a_stewart_error_naming_the_argument(run, tmp_path, bad):
    from stewart.view import load_motion, save_rrd, write_animation, write_mcap

    for fn, suffix in ((save_rrd, "rrd"), (write_animation, "gif"), (write_mcap, "mcap")):
        with pytest.raises(stewart.StewartError, match="source"):
            fn(bad, tmp_path / f"x.{suffix}")
        with pytest.raises(stewart.StewartError, match="path"):
            fn(run, bad)
        wrong = {"platform": bad} if bad is not None else {"legs_by": bad}  # None: the default
        with pytest.raises(stewart.StewartError):
            fn(run, tmp_path / f"x.{suffix}", **wrong)
    with pytest.raises(stewart.StewartError, match="source"):
        load_motion(bad)


def test_the_force_arrows_start_at_the_compliance_centre(tmp_path):
    # scenarios/tool-push.toml: the impedance acts at a tool tip 0.3 m above the platform;
    # the views draw the wrench there (issue 14: "or the compliance centre, once it exists").
    from stewart.scenario import load_scenario
    from stewart.simulate import run
    from stewart.view.geometry import from_result

    res = run(load_scenario("tool-push").set("duration", 0.5))
    motion = from_result(res)
    lift = motion.arrows_from - motion.position
    assert np.allclose(lift[:, 2], 0.3, atol=1e-3) and np.allclose(lift[:, :2], 0.0, atol=1e-3)


def test_simulate_animate_failing_keeps_the_run(run, tmp_path, monkeypatch, capsys):
    # The animation failing after the whole simulation used to lose the run's folder: it is
    # written without the animation, the failure said on one line, exit status 2.
    import stewart.view.animate

    def broken(*args, **kwargs):
        raise stewart.InputError("no frames today")

    monkeypatch.setattr(stewart.view.animate, "write_animation", broken)
    out = tmp_path / "kept"
    scenario = run.parent / "short.toml"
    argv = ["simulate", str(scenario), "--out", str(out), "--quiet", "--no-plots", "--animate"]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "--animate: no frames today" in captured.err
    assert captured.err.count("\n") == 1, captured.err
    assert sorted(p.name for p in out.iterdir()) == ["log.csv", "recording.csv", "run.json"]
    assert f"wrote     {out / 'log.csv'}" in captured.out
    assert read_log(out)["time_s"][-1] == pytest.approx(DURATION)


def test_two_runs_saved_as_rrd_are_two_recordings(run, tmp_path):
    # The recording ID was "stewart:<source>": every run in memory ("simulation"), or a folder
    # saved again after a new run, shared one, and Rerun merged them when opened together.
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader

    from stewart.scenario import load_scenario
    from stewart.simulate import run as simulate
    from stewart.view import save_rrd

    scenario = load_scenario(run.parent / "short.toml")
    paths = [
        save_rrd(simulate(scenario.copy().set("duration", 0.2)), tmp_path / "a.rrd"),
        save_rrd(simulate(scenario.copy().set("duration", 0.3)), tmp_path / "b.rrd"),
        save_rrd(run, tmp_path / "c.rrd"),
        save_rrd(run, tmp_path / "d.rrd"),
    ]
    ids = [RrdReader(p).recordings()[0].recording_id for p in paths]
    assert len(set(ids)) == 4, ids
