"""Workspace and move checks from Python and the CLI (issue 13): `stewart check-move`, `stewart
workspace`, `stewart.workspace`; the figures cross-checked against the platform's own
inverse kinematics and against each other."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

import stewart
from stewart import _core
from stewart._core import ArgumentTypeError, InputError, ParameterError, Platform, StewartError
from stewart.cli import main
from stewart.platform import load_platform
from stewart.workspace import check_pose, maps, max_travel, validate_move
from stewart.workspace.maps import orientation_range, section, volume

HOME = ([0.0, 0.0, 1.6], [0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def platform():
    return load_platform("reference")


def test_a_move_up_is_refused_where_the_longest_leg_reaches_its_stroke(platform):
    up = max_travel(platform, *HOME, [0, 0, 1, 0, 0, 0])
    ik = platform.inverse_kinematics(np.array([0.0, 0.0, 1.6 + up]), np.eye(3))
    assert float(np.max(ik["lengths"])) == pytest.approx(platform.max_length, abs=1e-9)
    result = validate_move(platform, HOME, ([0.0, 0.0, 1.6 + up + 0.05], [0, 0, 0]), 2.0)
    assert not result.ok
    assert [c.name for c in result.reasons()][0] == "stroke"
    inside = validate_move(platform, HOME, ([0.0, 0.0, 1.6 + 0.5 * up], [0, 0, 0]), 2.0)
    assert inside.ok and inside.samples == 2001


def test_a_fast_move_is_refused_for_its_leg_speed(platform):
    # The same 0.3 m move in 0.5 s needs 1.1 m/s of leg (> 0.5 m/s), in 2 s 0.28 m/s.
    end = ([0.3, 0.0, 1.6], [0.0, 0.0, 0.0])
    fast = validate_move(platform, HOME, end, 0.5)
    assert [c.name for c in fast.reasons()] == ["leg_speed"]
    assert validate_move(platform, HOME, end, 2.0).ok


def test_home_passes_and_the_pose_report_names_values(platform):
    r = check_pose(platform, *HOME)
    assert r["ok"] and r["failed"] == []
    assert r["value"]["base_joint_angle"] == pytest.approx(0.0, abs=1e-7)
    assert r["value"]["stroke"] < 0  # inside, by that margin


def test_the_volume_converges_and_the_section_matches_the_pose_checks(platform):
    coarse, fine = volume(platform, resolution=0.08), volume(platform, resolution=0.04)
    assert fine == pytest.approx(coarse, rel=0.02)
    s = section(platform, 1.6, resolution=0.05)
    assert s.area() > 1.0
    # A cell the map calls reachable passes the pose check, one it does not fails it.
    iy, ix = np.argwhere(s.ok)[0]
    assert check_pose(platform, [s.x[ix], s.y[iy], 1.6], [0, 0, 0])["ok"]
    iy, ix = np.argwhere(~s.ok)[0]
    assert not check_pose(platform, [s.x[ix], s.y[iy], 1.6], [0, 0, 0])["ok"]


def test_the_orientation_range_is_symmetric_where_the_platform_is(platform):
    r = orientation_range(platform, [0.0, 0.0, 1.6])
    # The reference layout is symmetric about the x-z plane: turning about y and about z reach
    # as far either way.
    assert r["ry+"] == pytest.approx(r["ry-"], rel=1e-6)
    assert r["rz+"] == pytest.approx(r["rz-"], rel=1e-6)
    assert all(0.1 < v < np.pi for v in r.values())


def test_check_move_and_workspace_from_the_command_line(tmp_path: Path, capsys):
    ok = ["check-move", "reference", "--from", "0", "0", "1.6", "0", "0", "0", "--duration", "4"]
    assert main([*ok, "--to", "0.1", "0", "1.6", "0", "0", "0"]) == 0
    assert "ok: every check passes" in capsys.readouterr().out
    assert main([*ok, "--to", "0", "0", "2.3", "0", "0", "0"]) == 1
    assert "stroke at" in capsys.readouterr().out.splitlines()[-1]
    out = tmp_path / "ws"
    argv = ["workspace", "reference", "--out", str(out), "--z", "1.5", "1.7"]
    assert main([*argv, "--resolution", "0.05", "--volume-resolution", "0.08"]) == 0
    summary = json.loads((out / "workspace.json").read_text())
    assert summary["volume_m3"] == pytest.approx(
        volume(load_platform("reference"), resolution=0.08)
    )
    assert [s["z_m"] for s in summary["sections"]] == [1.5, 1.7]
    rows = (out / "sections.csv").read_text().splitlines()
    assert rows[0] == "x_m,y_m,z_m,ok,first_failure"
    assert (out / "sections.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("call", "error", "words"),
    [
        (lambda p: validate_move(p, HOME, HOME, 0.0), ParameterError, "duration"),
        (lambda p: validate_move(p, HOME, HOME, 1.0, step=-1.0), ParameterError, "step"),
        (lambda p: validate_move(p, ([0, 0], [0, 0, 0]), HOME, 1.0), InputError, "position"),
        (lambda p: check_pose(p, [0, 0, 1.6], [0, 0]), InputError, "euler"),
        (lambda p: max_travel(p, *HOME, [0] * 6), InputError, "direction"),
        (lambda p: section(p, 1.6, resolution=0.0), InputError, "resolution"),
        (lambda p: validate_move(p, HOME, HOME, 1.0, frame="tool"), InputError, "frame"),
        (lambda p: check_pose(p, *HOME, tool="yes"), InputError, "tool"),
        (
            lambda p: max_travel(p, *HOME, [1, 0, 0, 0, 0, 0], machine_limits=[]),
            InputError,
            "machine",
        ),
    ],
)
def test_bad_input_is_refused_by_name(platform, call, error, words):
    with pytest.raises(error, match=words):
        call(platform)


def test_a_bad_limit_in_the_platform_file_is_refused_by_name(tmp_path: Path):
    text = (
        Path("presets/reference.toml")
        .read_text()
        .replace("max_leg_speed = 0.5", "max_leg_speed = -0.5")
    )
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(ParameterError, match="limits.max_leg_speed"):
        load_platform(bad)


def test_a_push_cannot_take_the_compliant_pose_past_a_joint_cone(tmp_path: Path):
    # The controller holds the compliant pose inside the platform file's limits as a move is
    # checked: with cones of 0.08 rad the paper's 100 N push (0.19 m of yield along x) stops
    # where a leg reaches its cone, and the platform returns when the push ends.
    from stewart.scenario import load_scenario
    from stewart.simulate import run

    text = Path("presets/reference.toml").read_text()
    text = text.replace("base_joint_max_angle = 0.6", "base_joint_max_angle = 0.08")
    tight = tmp_path / "tight.toml"
    tight.write_text(text)
    sc = load_scenario("paper-1khz").set("duration", 9.0).set("platform", str(tight))
    sc.set("reference.z", {"kind": "constant", "value": 1.6})
    res = run(sc)
    t = res.column("time_s")
    platform = load_platform(tight)
    angles = [
        check_pose(platform, [res.column(f"comp_{a}_m")[k] for a in "xyz"], [0, 0, 0])["value"][
            "base_joint_angle"
        ]
        for k in range(0, t.size, 50)
    ]
    assert max(angles) <= 0.08 + 1e-3
    push = (t > 6.5) & (t < 8.0)
    assert res.column("clamped")[push].mean() > 0.5
    dev = res.column("true_x_m") - res.column("ref_x_m")
    assert 0.02 < dev[push].max() < 0.19  # it yields, up to the cone


def _moves_scenario(moves):
    from stewart.scenario import load_scenario

    sc = load_scenario("paper-1khz").set("duration", 4.0).set("wrench", [])
    sc.fields["reference"] = {"moves": moves}
    return sc


def test_a_point_to_point_move_is_a_reference_and_is_checked_before_it_starts():
    from stewart.scenario import ScenarioError
    from stewart.simulate import run

    to = [0.1, -0.05, 1.7, 0.0, 0.05, 0.0]
    res = run(_moves_scenario([{"start": 0.5, "duration": 2.0, "to": to}]))
    t = res.column("time_s")
    end = t > 2.6
    for a, v in zip("xyz", to[:3], strict=False):
        assert np.allclose(res.column(f"ref_{a}_m")[end], v, atol=1e-12)
        assert np.abs(res.column(f"true_{a}_m")[end] - v).max() < 2e-3
    start = t < 0.5
    assert np.allclose(res.column("ref_z_m")[start], 1.6)
    # Out of the stroke, or too fast for the legs: refused before anything runs, naming why.
    too_high = [{"start": 0.5, "duration": 6.0, "to": [0.0, 0.0, 2.3, 0.0, 0.0, 0.0]}]
    with pytest.raises(ScenarioError, match=r"reference\.moves.*stroke"):
        run(_moves_scenario(too_high))
    too_fast = [{"start": 0.5, "duration": 0.2, "to": to}]
    with pytest.raises(ScenarioError, match=r"reference\.moves.*max_leg_speed"):
        run(_moves_scenario(too_fast))
    overlapping = [
        {"start": 0.5, "duration": 2.0, "to": to},
        {"start": 1.0, "duration": 1.0, "to": to},
    ]
    with pytest.raises(ScenarioError, match=r"reference\.moves\.start"):
        run(_moves_scenario(overlapping))


def test_limit_layers_combine_as_their_intersection_and_name_the_one_that_refused(platform):
    end = ([0.3, 0.0, 1.6], [0.0, 0.0, 0.0])
    # 0.13 m/s of leg: the platform file's 0.5 m/s passes it, a session's 0.1 m/s refuses it
    # and is named; a session's looser 2 m/s changes nothing (the tighter holds).
    assert validate_move(platform, HOME, end, 2.0).ok
    tight = validate_move(platform, HOME, end, 2.0, limits={"max_leg_speed": 0.1})
    (why,) = tight.reasons()
    assert (why.name, why.layer) == ("leg_speed", "session")
    loose = validate_move(platform, HOME, end, 0.5, limits={"max_leg_speed": 2.0})
    (why,) = loose.reasons()
    assert (why.name, why.layer) == ("leg_speed", "platform file")
    # The same from a scenario (controller.limits): its moves and its compliant pose.
    from stewart.scenario import ScenarioError

    sc = _moves_scenario([{"start": 0.5, "duration": 2.0, "to": [0.3, 0, 1.6, 0, 0, 0]}])
    sc.set("controller.limits", {"max_leg_speed": 0.1})
    with pytest.raises(ScenarioError, match=r"scenario's controller\.limits\.max_leg_speed"):
        run_scenario(sc)
    with pytest.raises(InputError, match="unknown limit"):
        validate_move(platform, HOME, end, 2.0, limits={"max_speed": 0.1})
    with pytest.raises(ParameterError, match="max_leg_speed"):
        validate_move(platform, HOME, end, 2.0, limits={"max_leg_speed": -1.0})


def run_scenario(sc):
    from stewart.simulate import run

    return run(sc)


def test_a_scenario_limit_holds_the_compliant_pose_as_the_platform_file_s_does():
    # controller.limits (the scenario's layer): cones of 0.08 rad stop the paper's push there too.
    from stewart.scenario import load_scenario
    from stewart.simulate import run

    sc = load_scenario("paper-1khz").set("duration", 8.0)
    sc.set("reference.z", {"kind": "constant", "value": 1.6})
    sc.set("controller.limits", {"base_joint_max_angle": 0.08})
    res = run(sc)
    t = res.column("time_s")
    dev = res.column("true_x_m") - res.column("ref_x_m")
    assert 0.02 < dev[(t > 6.5) & (t < 8.0)].max() < 0.19
    assert res.column("clamped")[(t > 6.5) & (t < 8.0)].mean() > 0.5


# W 0.1 m along x from B, turned 90 degrees about z and tilted 0.2 rad; the tool 0.3 m above P,
# turned 0.3 rad about z (docs/frames.md).
FRAMES = (
    "\n[frames]\n"
    "work = { position = [0.1, 0.0, 0.0], euler_zxz = [1.5707963267948966, 0.2, 0.0] }\n"
    "tool = { position = [0.02, 0.0, 0.3], euler_zxz = [0.3, 0.0, 0.0] }\n"
)


@pytest.fixture(scope="module")
def framed(tmp_path_factory):
    path = tmp_path_factory.mktemp("framed") / "framed.toml"
    path.write_text(Path("presets/reference.toml").read_text() + FRAMES)
    return path


def _rot(e):
    from stewart._core import euler_zxz_to_rotation

    return np.asarray(euler_zxz_to_rotation(np.asarray(e, dtype=float)))


def _platform_of_tool(position, euler):
    """The platform's pose in B for the tool's in W: P = W X T^-1, by hand (numpy)."""
    from stewart._core import rotation_to_euler_zxz

    rw, rt = _rot([np.pi / 2, 0.2, 0.0]), _rot([0.3, 0.0, 0.0])
    rx = _rot(euler)
    r = rw @ rx @ rt.T
    p = (
        np.array([0.1, 0, 0])
        + rw @ np.asarray(position, dtype=float)
        - r @ np.array([0.02, 0, 0.3])
    )
    return p, np.asarray(rotation_to_euler_zxz(r))


def _tool_of_platform(position, euler):
    """The tool's pose in W for the platform's in B: X = W^-1 P T, by hand (numpy)."""
    from stewart._core import rotation_to_euler_zxz

    rw, rt = _rot([np.pi / 2, 0.2, 0.0]), _rot([0.3, 0.0, 0.0])
    r = _rot(euler)
    p = rw.T @ (np.asarray(position, dtype=float) + r @ np.array([0.02, 0, 0.3]) - [0.1, 0, 0])
    return p, np.asarray(rotation_to_euler_zxz(rw.T @ r @ rt))


def test_a_move_of_the_tool_in_the_work_frame_is_the_platform_s_move_in_the_base_frame(
    framed, capsys
):
    # A translation of the tool in W (its point on a straight line, not turning) is a
    # translation of the platform in B: the same checks fail at the same times, the same
    # worst values. The tool's home in W: the platform at home, the tool where it puts it.
    platform = load_platform(framed)
    tool_home = _tool_of_platform(*HOME)
    p0 = _platform_of_tool(*tool_home)
    assert np.allclose(p0[0], HOME[0], atol=1e-12)
    assert np.allclose(_rot(p0[1]), np.eye(3), atol=1e-12)
    tool_end = (tool_home[0] + [0.35, -0.2, 0.4], tool_home[1])
    limits = {"max_leg_speed": 0.25}
    tool = validate_move(platform, tool_home, tool_end, 1.5, limits=limits, frame="work", tool=True)
    base = validate_move(platform, p0, _platform_of_tool(*tool_end), 1.5, limits=limits)
    assert not tool.ok and {c.name for c in tool.reasons()} >= {"stroke", "leg_speed"}
    for a, b in zip(tool.checks, base.checks, strict=True):
        assert a.first_failure_s == b.first_failure_s, a.name
        assert a.worst == pytest.approx(b.worst, rel=1e-9, abs=1e-12), a.name
    # The same numbers as a move of the platform origin in B are another move.
    naive = validate_move(platform, tool_home, tool_end, 1.5, limits=limits)
    assert [c.first_failure_s for c in naive.checks] != [c.first_failure_s for c in tool.checks]
    # How far the tool can go along W's x: the platform's along B's image of it.
    s_tool = max_travel(platform, *tool_home, [1, 0, 0, 0, 0, 0], frame="work", tool=True)
    d = np.concatenate([_rot([np.pi / 2, 0.2, 0.0])[:, 0], np.zeros(3)])
    assert 0.05 < s_tool < 2.0
    assert s_tool == pytest.approx(max_travel(platform, *p0, d), abs=1e-9)
    # The pose check of the tool in W at its home is the platform's at home.
    at_home = check_pose(platform, *tool_home, frame="work", tool=True)
    expected = check_pose(platform, *p0)["value"]
    assert at_home["value"] == pytest.approx(expected, rel=1e-9, nan_ok=True)
    # From the command line: the same refusal line.
    argv = ["check-move", str(framed), "--duration", "1.5", "--limit", "max_leg_speed=0.25"]
    flat = [f"{v:.15f}" for v in [*tool_home[0], *tool_home[1]]]
    end = [f"{v:.15f}" for v in [*tool_end[0], *tool_end[1]]]
    assert main([*argv, "--frame", "work", "--tool", "--from", *flat, "--to", *end]) == 1
    out = capsys.readouterr().out
    assert "the tool in the work frame" in out
    p1 = _platform_of_tool(*tool_end)
    b_from = [f"{v:.15f}" for v in [*p0[0], *p0[1]]]
    b_to = [f"{v:.15f}" for v in [*p1[0], *p1[1]]]
    assert main([*argv, "--from", *b_from, "--to", *b_to]) == 1
    assert out.splitlines()[-1] == capsys.readouterr().out.splitlines()[-1]


def test_a_point_to_point_move_of_the_tool_in_the_work_frame(framed):
    # reference.frame = "work", reference.tool = true: the moves are of the tool in W, from
    # the tool's home, checked as such before the run (the platform file's FRAMES above).
    from stewart.scenario import ScenarioError
    from stewart.simulate import run

    tool_home = _tool_of_platform(*HOME)
    to = tool_home[0] + [0.1, 0.05, 0.05]
    sc = _moves_scenario([{"start": 0.5, "duration": 2.0, "to": [*to, *tool_home[1]]}])
    sc.set("platform", str(framed))
    sc.fields["reference"].update({"frame": "work", "tool": True})
    res = run(sc)
    t = res.column("time_s")
    end, start = t > 2.6, t < 0.5
    platform_end = _platform_of_tool(to, tool_home[1])[0]
    tool_end = np.array([0.1, 0, 0]) + _rot([np.pi / 2, 0.2, 0.0]) @ to  # the tool point in B
    for k, a in enumerate("xyz"):
        assert np.allclose(res.column(f"ref_{a}_m")[end], platform_end[k], atol=1e-9), a
        assert np.allclose(res.column(f"ref_tool_{a}_m")[end], tool_end[k], atol=1e-9), a
        assert np.allclose(res.column(f"ref_{a}_m")[start], HOME[0][k], atol=1e-9), a
    far = tool_home[0] + [0.4, 0.1, 0.0]
    sc.fields["reference"]["moves"] = [{"start": 0.5, "duration": 0.2, "to": [*far, *tool_home[1]]}]
    with pytest.raises(ScenarioError, match=r"reference\.moves.*max_leg_speed"):
        run(sc)


def test_a_machine_file_limit_holds_the_compliant_pose():
    # The machine file's [limits] reach the controller built from its sections (the layer
    # between the platform file's and the scenario's): cones of 0.08 rad stop the paper's push.
    from stewart.machine.file import read_machine
    from stewart.scenario import load_scenario
    from stewart.simulate import run

    fields = {
        "platform": "reference",
        "period": 0.001,
        "bus": {"interface": "virtual", "channel": "x"},
        "drives": {"node_ids": [1, 2, 3, 4, 5, 6]},
        "limits": {"base_joint_max_angle": 0.08},
    }
    machine = read_machine(fields, Path("."), "m.toml")
    sc = load_scenario("paper-1khz").set("duration", 8.0)
    sc.set("reference.z", {"kind": "constant", "value": 1.6})
    sc.set("controller", machine.controller_scenario(sc).get("controller"))
    assert sc.get("controller.machine_limits") == {"base_joint_max_angle": 0.08}
    res = run(sc)
    t = res.column("time_s")
    push = (t > 6.5) & (t < 8.0)
    dev = res.column("true_x_m") - res.column("ref_x_m")
    assert 0.02 < dev[push].max() < 0.19
    assert res.column("clamped")[push].mean() > 0.5


def test_the_frames_figure_is_drawn(tmp_path: Path):
    from stewart.workspace.figure import main as figure

    out = tmp_path / "img" / "frames.png"
    assert figure([str(out)]) == 0
    head = out.read_bytes()[:8]
    assert head == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000


def _reference_text(**fields: str) -> str:
    """The reference platform file with ``key = value`` lines replaced (``section__key``)."""
    text = stewart.preset_path("reference").read_text(encoding="utf-8")
    for key, value in fields.items():
        section_name, _, name = key.rpartition("__")
        head = f"[{section_name.replace('_', '.')}]" if section_name else None
        lines, inside, done = text.splitlines(), head is None, False
        for i, line in enumerate(lines):
            if line.startswith("["):
                inside = head is not None and line.split("#")[0].strip() == head
            elif inside and line.split("=")[0].strip() == name and not done:
                lines[i], done = f"{name} = {value}", True
        assert done, key
        text = "\n".join(lines) + "\n"
    return text


def _desk_hexapod() -> Platform:
    """The reference layout at a tenth of its size: base radius 0.1 m, legs 0.11-0.15 m."""
    return Platform.from_toml(
        _reference_text(
            base_joints__radius="0.10",
            platform_joints__radius="0.07",
            home__position="[0.0, 0.0, 0.12]",
            legs__min_length="0.11",
            legs__max_length="0.15",
            legs_rod__com_from_joint="0.05",
            legs_cylinder__com_from_joint="0.04",
            limits__leg_min_distance="0.008",
        )
    )


def _brute_force_volume(platform: Platform, resolution: float, margin: float) -> float:
    """Count the cells of the volume's own lattice over its box widened by ``margin`` m."""
    r = resolution
    wx, wy, z_lo, z_hi = maps._bounds(platform, np.eye(3))
    pad = int(np.ceil(margin / r))

    def axis(lo: float, hi: float) -> np.ndarray:
        n = int(np.ceil((hi - lo) / r))
        return lo + r / 2 + r * np.arange(-pad, n + pad)

    gx, gy = np.meshgrid(axis(-wx, wx), axis(-wy, wy))
    count = 0
    for z in axis(z_lo, z_hi):
        pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
        count += int(np.asarray(_core.check_poses(platform, pts, np.eye(3))["ok"]).sum())
    return count * r**3


def test_regression_a_desk_hexapods_workspace_volume_was_zero():
    # The bounds search stepped 0.1 m whatever the machine: a hexapod a tenth of the
    # reference's size (a 40 mm stroke) got volume 0. It now steps a tenth of the stroke.
    desk = _desk_hexapod()
    assert max_travel(desk, desk.home_position, [0, 0, 0], [1, 0, 0, 0, 0, 0]) > 0.02
    v = volume(desk, resolution=0.004)
    assert v > 5e-5
    assert v == pytest.approx(_brute_force_volume(desk, 0.004, margin=0.1), rel=1e-12)
    assert section(desk, 0.12, resolution=0.004).area() > 1e-3


def test_regression_a_the_bounds_follow_joints_below_p_and_a_hanging_platform():
    # Origin heights were scanned from 0.05 m to legs.max_length only: platform joints 0.8 m
    # below P (home 2.4 m) lost the top of the workspace (1.116 instead of 1.716 m^3), and a
    # platform hanging below its base (home z = -1.6 m) got 0. Both are the reference's
    # workspace moved (by 8 coarse steps) or mirrored.
    reference = volume(load_platform("reference"), resolution=0.04)
    text = _reference_text(home__position="[0.0, 0.0, 2.4]")
    text = text.replace("[platform.joints]", "[platform.joints]\nz = -0.8", 1)
    raised = Platform.from_toml(text)
    hanging = Platform.from_toml(_reference_text(home__position="[0.0, 0.0, -1.6]"))
    assert volume(raised, resolution=0.04) == pytest.approx(reference, rel=1e-9)
    assert volume(hanging, resolution=0.04) == pytest.approx(reference, rel=1e-9)
    # Nothing is left outside the box: a box 1 m wider each way finds no more cells.
    for p in (raised, hanging):
        assert _brute_force_volume(p, 0.08, margin=1.0) == pytest.approx(
            volume(p, resolution=0.08), rel=1e-12
        )
    assert maps._bounds(hanging, np.eye(3))[3] < 0.0


def test_regression_a_the_reference_figures_of_docs_workspace_md_hold(platform):
    # The bounds search follows the machine's scale; on the reference (a 1 m stroke: a 0.1 m
    # step) it gives the figures docs/workspace.md gives.
    assert round(volume(platform, resolution=0.04), 3) == 1.717
    assert round(volume(platform, (0.0, 0.2, 0.0), resolution=0.04), 3) == 1.118
    areas = [round(section(platform, z, resolution=0.02).area(), 2) for z in (1.4, 1.6, 1.8)]
    assert areas == [2.86, 2.45, 1.26]
    assert round(max_travel(platform, *HOME, [1, 0, 0, 0, 0, 0]), 3) == 0.865


def test_regression_b_an_unreachable_orientation_gives_empty_maps_not_a_traceback(
    platform, tmp_path: Path, capsys
):
    # Tilted 1.5 rad nothing is reachable: Section.area() raised IndexError, and so did
    # `stewart workspace`. Now the area is 0, the figure and the command say so.
    tilted = (0.0, 1.5, 0.0)
    s = section(platform, 1.6, tilted, resolution=0.05)
    assert not s.ok.any() and s.area() == 0.0
    assert volume(platform, tilted, resolution=0.08) == 0.0
    out = tmp_path / "ws"
    argv = ["workspace", "reference", "--euler", "0", "1.5", "0", "--out", str(out)]
    assert main([*argv, "--resolution", "0.1", "--volume-resolution", "0.1"]) == 0
    assert "nothing is reachable at the orientation 0 1.5 0" in capsys.readouterr().out
    summary = json.loads((out / "workspace.json").read_text())
    assert summary["volume_m3"] == 0.0
    assert [s["area_m2"] for s in summary["sections"]] == [0.0]
    assert (out / "sections.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("call", "error", "words"),
    [
        (lambda p: check_pose(p, np.tile(HOME[0], (3, 1)), HOME[1]), InputError, "`position`"),
        (lambda p: check_pose(p, "abc", HOME[1]), ArgumentTypeError, "`position`"),
        (lambda p: check_pose(p, HOME[0], None), ArgumentTypeError, "`euler`"),
        (lambda p: check_pose(p, HOME[0], ["a", 0, 0]), ArgumentTypeError, "`euler`"),
        (lambda p: validate_move(p, np.array(HOME[0]), HOME, 1.0), InputError, "`start`"),
        (lambda p: validate_move(p, HOME, 1.6, 1.0), ArgumentTypeError, "`end`"),
        (lambda p: validate_move(p, HOME, (HOME[0], "x"), 1.0), ArgumentTypeError, "end euler"),
        (lambda p: max_travel(p, *HOME, "x"), ArgumentTypeError, "`direction`"),
        (lambda p: max_travel(p, *HOME, np.zeros((2, 6))), InputError, "`direction`"),
        (lambda p: section(p, "high"), ArgumentTypeError, "`z`"),
        (lambda p: volume(p, resolution="fine"), ArgumentTypeError, "`resolution`"),
    ],
)
def test_regression_c_the_wrappers_refuse_bad_input_by_name(platform, call, error, words):
    # A batch of positions, a string, a position for a pose: raw ValueErrors from numpy and
    # tuple unpacking got through; now a StewartError naming the argument.
    with pytest.raises(error, match=words) as info:
        call(platform)
    assert isinstance(info.value, StewartError)


def test_regression_a_a_short_stroke_on_long_legs_is_searched_in_a_moment():
    # A 30 mm stroke on 1.7 m legs: the coarse lattice (3 mm) over the search box has some
    # 10^9 points; blocks of it out of the stroke are dropped whole, so it takes well under a
    # second (it took 3 minutes point by point), and nothing reachable is lost.
    home = 1.72555434  # m, the reference's legs at home
    lengths = {"legs__min_length": f"{home - 0.01:.4f}", "legs__max_length": f"{home + 0.02:.4f}"}
    short = Platform.from_toml(_reference_text(**lengths))
    start = time.perf_counter()
    bounds = maps._bounds(short, np.eye(3))
    assert time.perf_counter() - start < 2.0
    assert 0.0 < bounds[0] < 0.1 and bounds[2] < 1.6 < bounds[3]
    v = volume(short, resolution=0.004)
    assert v > 1e-5
    assert v == pytest.approx(_brute_force_volume(short, 0.004, margin=0.05), rel=1e-12)


def test_regression_the_default_grids_did_not_follow_the_machines_scale(platform):
    # A hostile check: the default grids were 0.02 / 0.04 m whatever the machine, so a hexapod
    # with legs of 12-22 mm had a volume of 0 (exit 0), and one of 120-220 m allocated without
    # bound (24 GB, then killed). Now the stroke over 50 and 25 (the reference's 0.02 / 0.04),
    # and a grid of more than MAX_CELLS cells is refused by name.
    from stewart.workspace.maps import default_resolution

    assert (default_resolution(platform), default_resolution(platform, volume=True)) == (
        0.02,
        0.04,
    )
    desk = _desk_hexapod()
    assert default_resolution(desk) == pytest.approx(0.0008)
    assert volume(desk) == pytest.approx(volume(desk, resolution=0.004), rel=0.1)
    with pytest.raises(InputError, match="cells"):
        volume(platform, resolution=0.001)
    with pytest.raises(InputError, match="resolution must be in"):
        section(desk, 0.12, resolution=0.02 * 3)
