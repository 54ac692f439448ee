"""The compliance centre, axes and selected axes in closed loop (issue 13): the impedance acts
at a tool tip, a pure moment turns the platform about the tip, an axis that is not selected
holds stiff, and the defaults are the paper's controller."""

from __future__ import annotations

import numpy as np
import pytest

from stewart.scenario import ScenarioError, load_scenario
from stewart.simulate import run


def _at_rest(duration: float = 4.0):
    sc = load_scenario("tool-push").set("duration", duration)
    return sc


def _at(res, t_s: float, name: str) -> float:
    k = int(np.searchsorted(res.column("time_s"), t_s))
    return float(res.column(name)[k])


def _dev(res, t_s: float, what: str) -> float:
    return _at(res, t_s, f"true_{what}") - _at(res, t_s, f"ref_{what}")


@pytest.mark.parametrize("frame", ["base", "platform"])
def test_a_moment_turns_the_platform_about_the_compliance_centre(frame):
    # 20 N m about y for 2 s: the platform turns by ~30 mrad. About the tool tip 0.3 m above
    # the platform the tip stays (to the servo's tracking and the estimate's noise) and the
    # origin swings by 0.3 m * sin(ry); about the origin the origin stays.
    moment = [{"start": 1.0, "end": 3.0, "value": [0.0, 0.0, 0.0, 0.0, 20.0, 0.0]}]
    tip = run(_at_rest().set("wrench", moment).set("impedance.frame", frame))
    ry = _dev(tip, 2.99, "ry_rad")
    assert ry > 0.02
    for a in "xyz":
        assert abs(_dev(tip, 2.99, f"center_{a}_m")) < 1e-3, a
    assert _dev(tip, 2.99, "x_m") == pytest.approx(-0.3 * np.sin(ry), rel=0.05)
    origin = run(_at_rest().set("wrench", moment).set("impedance.center", [0.0, 0.0, 0.0]))
    assert _dev(origin, 2.99, "ry_rad") == pytest.approx(ry, rel=0.05)
    assert abs(_dev(origin, 2.99, "x_m")) < 1e-3


def test_a_force_through_the_centre_moves_it_without_turning():
    res = run(_at_rest())  # the shipped scenario's first push: 50 N along x at the tip
    assert _dev(res, 2.99, "center_x_m") > 0.06
    assert abs(_dev(res, 2.99, "ry_rad")) < 1e-3
    # About the origin the same push (15 N m about it) also turns the platform.
    origin = run(_at_rest().set("impedance.center", [0.0, 0.0, 0.0]))
    assert _dev(origin, 2.99, "ry_rad") > 0.015


def test_an_axis_that_is_not_selected_holds_stiff():
    sc = load_scenario("paper-1khz").set("duration", 9.0)
    sc.set("impedance.selected_axes", [False, True, True, True, True, True])
    res = run(sc)
    push = res.summary["pushes"]
    assert push and "x_expected_m" not in push[0]  # no second-order claim for a held axis
    t = res.column("time_s")
    dev_x = res.column("true_x_m") - res.column("ref_x_m")
    assert np.abs(dev_x[(t > 6.0) & (t < 8.0)]).max() < 1e-3  # 100 N along x: nothing moves
    assert _dev(res, 7.99, "z_m") < -0.07  # the z push still yields


def test_the_defaults_are_the_paper_controller():
    base = load_scenario("paper-1khz").set("duration", 3.0)
    explicit = load_scenario("paper-1khz").set("duration", 3.0)
    explicit.set("impedance.center", [0.0, 0.0, 0.0]).set("impedance.frame", "base")
    explicit.set("impedance.selected_axes", [True] * 6)
    a, b = run(base), run(explicit)
    np.testing.assert_array_equal(a.data, b.data)


@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("impedance.center", [0.0, 0.3], "impedance.center"),
        ("impedance.center", [0.0, 0.0, float("nan")], "impedance.center"),
        ("impedance.selected_axes", [1, 1, 1, 1, 1, 1], "impedance.selected_axes"),
        ("impedance.frame", "tool", "impedance.frame"),
        ("impedance.frame", "Work", "impedance.frame"),
        ("wrench", [{"start": 1, "end": 2, "value": [0.0] * 6, "point": [0.0]}], "point"),
    ],
)
def test_a_bad_compliance_field_is_refused_by_name(key, value, words):
    with pytest.raises(ScenarioError, match=words.replace(".", r"\.")):
        run(load_scenario("paper-1khz").set("duration", 0.1).set(key, value))


def test_a_reference_for_the_tool_in_the_work_frame(tmp_path):
    # W is 0.1 m along x from B and turned 90 degrees about z; the tool 0.3 m above P. A tool
    # reference in W (x a 50 mm sine, z = 1.9 m) puts the platform origin at B's y = the
    # tool's W x and z 0.3 m lower; W's y is not given, so it holds the tool where home puts it
    # (W y = 0.1 m), which is B's x = 0.
    from pathlib import Path

    text = Path("presets/reference.toml").read_text() + (
        "\n[frames]\n"
        "work = { position = [0.1, 0.0, 0.0], euler_zxz = [1.5707963267948966, 0.0, 0.0] }\n"
        "tool = { position = [0.0, 0.0, 0.3], euler_zxz = [0.0, 0.0, 0.0] }\n"
    )
    platform = tmp_path / "framed.toml"
    platform.write_text(text)
    sc = load_scenario("paper-1khz").set("platform", str(platform)).set("duration", 3.0)
    sc.set("wrench", [])
    sc.fields["reference"] = {
        "frame": "work",
        "tool": True,
        "x": {"kind": "sine", "offset": 0.0, "amplitude": 0.05, "frequency_hz": 0.5},
        "z": {"kind": "constant", "value": 1.9},
    }
    res = run(sc)
    t = res.column("time_s")
    tool_x = 0.05 * np.sin(2 * np.pi * 0.5 * t)
    np.testing.assert_allclose(res.column("ref_y_m"), tool_x, atol=1e-12)
    np.testing.assert_allclose(res.column("ref_x_m"), 0.0, atol=1e-12)
    np.testing.assert_allclose(res.column("ref_z_m"), 1.6, atol=1e-12)
    assert np.abs(res.column("true_y_m") - tool_x).max() < 1e-3
    # The log reports the tool point too: 0.3 m above the origin, at the tool's W x along B's y.
    np.testing.assert_allclose(res.column("ref_tool_z_m"), 1.9, atol=1e-12)
    np.testing.assert_allclose(res.column("ref_tool_y_m"), tool_x, atol=1e-12)
    # and the tool's pose in W, which round-trips to what the reference gave (W x, W z) and,
    # for the axes it left out, to where the home puts the tool in W: W y = 0.1 m (B's origin
    # is 0.1 m along W's y), turned -90 degrees about W's z (W is turned +90 degrees).
    np.testing.assert_allclose(res.column("ref_tool_w_x_m"), tool_x, atol=1e-12)
    np.testing.assert_allclose(res.column("ref_tool_w_y_m"), 0.1, atol=1e-12)
    np.testing.assert_allclose(res.column("ref_tool_w_z_m"), 1.9, atol=1e-12)
    for r, v in (("rx", 0.0), ("ry", 0.0), ("rz", -np.pi / 2)):
        np.testing.assert_allclose(res.column(f"ref_tool_w_{r}_rad"), v, atol=1e-12)
    assert np.abs(res.column("true_tool_w_x_m") - tool_x).max() < 1e-3
    # Without the frames in the platform file there is nothing to refer to: W = B, T = P.
    plain = load_scenario("paper-1khz").set("duration", 0.5).set("wrench", [])
    plain.fields["reference"] = {"frame": "work", "z": {"kind": "constant", "value": 1.6}}
    np.testing.assert_allclose(run(plain).column("ref_z_m"), 1.6, atol=1e-12)


def test_work_axes_hold_a_work_axis_that_is_not_selected(tmp_path):
    # W turned 30 degrees about z and tilted 0.3 rad about its x; the impedance in W's axes
    # with W's x not selected. 100 N along W's x moves nothing; the same force along W's y
    # yields. In base axes with B's x not selected the W-x push yields (its B y part).
    from pathlib import Path

    from stewart._core import euler_zxz_to_rotation

    euler = [np.pi / 6, 0.3, 0.0]
    text = Path("presets/reference.toml").read_text() + (
        "\n[frames]\n"
        f"work = {{ position = [0.2, -0.1, 0.0], euler_zxz = [{euler[0]!r}, 0.3, 0.0] }}\n"
    )
    platform = tmp_path / "work.toml"
    platform.write_text(text)
    rw = np.asarray(euler_zxz_to_rotation(np.asarray(euler)))
    wx, wy = 100.0 * rw[:, 0], 100.0 * rw[:, 1]
    pushes = [
        {"start": 1.0, "end": 3.0, "value": [*wx, 0.0, 0.0, 0.0]},
        {"start": 4.0, "end": 6.0, "value": [*wy, 0.0, 0.0, 0.0]},
    ]

    def run_with(frame):
        sc = load_scenario("paper-1khz").set("duration", 6.0).set("platform", str(platform))
        sc.set("reference.z", {"kind": "constant", "value": 1.6}).set("wrench", pushes)
        sc.set("impedance.frame", frame)
        sc.set("impedance.selected_axes", [False, True, True, True, True, True])
        return run(sc)

    def offset(res, t0, t1):
        t = res.column("time_s")
        k = (t > t0) & (t < t1)
        return np.column_stack(
            [res.column(f"true_{a}_m")[k] - res.column(f"ref_{a}_m")[k] for a in "xyz"]
        )

    work = run_with("work")
    held = offset(work, 1.5, 3.0)
    assert np.abs(held @ rw[:, 0]).max() < 1e-3  # nothing along W's x
    assert np.linalg.norm(held, axis=1).max() < 2e-3  # nor elsewhere: no force there
    pushed = offset(work, 5.5, 6.0)
    assert (pushed @ rw[:, 1]).mean() > 0.05  # W's y yields (~0.19 m at 100 N)
    assert np.abs(pushed @ rw[:, 0]).max() < 1e-3
    base = run_with("base")
    assert (offset(base, 2.5, 3.0) @ np.array([0.0, 1.0, 0.0])).mean() > 0.03
