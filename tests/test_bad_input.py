"""Bad input at every Python entry point: a StewartError that says what was wrong, never a crash."""

from __future__ import annotations

import numpy as np
import pytest

import stewart
from stewart import InputError, StewartError

H = np.array([0.0, 0.0, 1.6])
R = np.eye(3)
Z = np.zeros(6)


def test_error_tree():
    for exc in (
        stewart.ParameterError,
        stewart.PlatformFileError,
        stewart.InputError,
        stewart.SingularityError,
        stewart.ConvergenceError,
    ):
        assert issubclass(exc, StewartError)
    assert issubclass(stewart.PlatformFileError, stewart.ParameterError)


@pytest.mark.parametrize(
    "call, match",
    [
        (
            lambda p: p.inverse_kinematics([0.0, 1.6], R),
            r"`position` must have shape \(\.\.\., 3\)",
        ),
        (
            lambda p: p.inverse_kinematics(H, np.eye(4)),
            r"`rotation` must have shape \(\.\.\., 3, 3\)",
        ),
        (lambda p: p.inverse_kinematics([0.0, np.nan, 1.6], R), "`position` must be finite"),
        (lambda p: p.inverse_kinematics(H, 2 * np.eye(3)), "orthonormal"),
        (lambda p: p.inverse_kinematics(H, np.diag([1.0, 1.0, -1.0])), "determinant"),
        (lambda p: p.inverse_kinematics(H, "abc"), "`rotation` must be an array of numbers"),
        (lambda p: p.inverse_dynamics(H, R, Z, [0.0] * 5), r"`twist_rate` must have shape"),
        (
            lambda p: p.inverse_dynamics(H, R, Z, Z, [np.inf] + [0.0] * 5),
            "`wrench_ext` must be finite",
        ),
        (
            lambda p: p.inverse_dynamics(np.zeros((2, 3)) + H, np.stack([R] * 3), Z, Z),
            "leading shape",
        ),
        (lambda p: p.forward_kinematics([1.6] * 5), r"`lengths` must have shape"),
        (lambda p: p.forward_kinematics([1.6, 1.6, -1.0, 1.6, 1.6, 1.6]), "leg_lengths"),
        (lambda p: p.forward_kinematics([1.6] * 6, tolerance=0.0), "tolerance"),
        (lambda p: p.forward_dynamics(H, R, Z, Z, None, [-1.0] * 6), "reflected_inertia"),
        (lambda p: p.friction_force([0.0] * 5 + [np.nan]), "`leg_rate` must be finite"),
        (lambda p: p.friction_force([0.0, 0.0]), r"`leg_rate` must have shape \(\.\.\., 6\)"),
        (lambda p: p.motor_current(np.ones((2, 6)), np.zeros((3, 6)), 0.0), "leading shape"),
    ],
)
def test_bad_arrays_raise_input_error(platform, call, match):
    with pytest.raises(InputError, match=match):
        call(platform)


def test_batch_errors_name_the_row(platform):
    rot = np.stack([np.eye(3)] * 3)
    rot[2] *= 2.0
    with pytest.raises(InputError, match="rotation row 2"):
        platform.inverse_kinematics(np.zeros((3, 3)) + H, rot)
    lengths = np.full((4, 6), 1.7)
    lengths[3, 5] = 4.5
    with pytest.raises((stewart.ConvergenceError, stewart.SingularityError), match="row 3"):
        platform.forward_kinematics(lengths)


def test_degenerate_pose_is_refused_not_returned_as_nan(platform):
    # Regression: a pose that collapses leg 1 to zero length gave NaN unit vectors.
    pos = platform.base_joints[0] - platform.platform_joints[0]
    with pytest.raises(StewartError):
        platform.inverse_dynamics(pos, np.eye(3), Z, Z)
    ik = platform.inverse_kinematics(pos, np.eye(3))
    assert ik["lengths"][0] < 1e-12 and ik["limits"][0] == -1


def test_singular_configuration_raises_singularity_error(platform):
    # Rotating the platform 90 degrees about x at the home height puts it edge-on: the
    # Jacobian loses rank long before that; FK refuses a nearly singular solution.
    m = platform.jacobian(platform.home_position, platform.home_rotation)
    assert np.linalg.matrix_rank(m) == 6
    with pytest.raises(stewart.SingularityError):
        platform.forward_kinematics(
            platform.inverse_kinematics(platform.home_position, platform.home_rotation)["lengths"],
            condition_limit=1.5,
        )


def test_bad_quaternion_is_refused():
    with pytest.raises(InputError, match="quaternion"):
        stewart.quaternion_to_rotation([0.0, 0.0, 0.0, 0.0])


def test_unknown_preset_and_missing_file(tmp_path):
    with pytest.raises(stewart.PlatformFileError, match="no preset named 'nope'"):
        stewart.load_platform("nope")
    with pytest.raises(stewart.PlatformFileError, match="cannot read"):
        stewart.load_platform(tmp_path / "missing.toml")


def _reference_text() -> str:
    return stewart.preset_path("reference").read_text()


@pytest.mark.parametrize(
    "find, replace, exc, match",
    [
        ("mass = 120.0", "mass = -5.0", stewart.ParameterError, r"platform\.mass.*-5.*> 0"),
        ("mass = 120.0", "mass = nan", stewart.ParameterError, r"platform\.mass.*NaN"),
        ("mass = 120.0", "massa = 120.0", stewart.PlatformFileError, "platform"),
        ("lead = 0.010", 'lead = "ten"', stewart.PlatformFileError, r"actuator\.lead"),
        ("efficiency = 0.90", "efficiency = 1.5", stewart.ParameterError, r"actuator\.efficiency"),
        ("max_length = 2.20", "max_length = 1.10", stewart.ParameterError, r"legs\.min_length"),
        (
            "position = [0.0, 0.0, 1.6]",
            "position = [0.0, 0.0, 0.5]",
            stewart.ParameterError,
            "home",
        ),
        ("[sensing]", "[sensing\n", stewart.PlatformFileError, "line"),
    ],
)
def test_bad_platform_files_name_the_field(tmp_path, find, replace, exc, match):
    text = _reference_text()
    assert find in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(find, replace, 1))
    with pytest.raises(exc, match=match) as info:
        stewart.load_platform(path)
    assert str(path) in str(info.value)


def test_truncated_and_binary_files_are_refused(tmp_path):
    text = _reference_text()
    path = tmp_path / "cut.toml"
    path.write_text(text[: len(text) // 2])
    with pytest.raises(stewart.PlatformFileError):
        stewart.load_platform(path)
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(stewart.PlatformFileError, match="cannot read"):
        stewart.load_platform(path)


def test_argument_type_error_is_both_a_stewart_error_and_a_type_error():
    assert issubclass(stewart.ArgumentTypeError, stewart.InputError)
    assert issubclass(stewart.ArgumentTypeError, TypeError)
    assert issubclass(stewart.OutputError, StewartError)
    assert issubclass(stewart.MissingDependencyError, StewartError)


_POINTS4 = (
    "points = ["
    + ", ".join(f"[{np.cos(a):.3f}, {np.sin(a):.3f}, 0.0, 9.0]" for a in range(6))
    + "]"
)


@pytest.mark.parametrize(
    "find, replace, field, given, takes",
    [
        ("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -9.81, 0.0]", "gravity", 4, 3),
        (
            "euler_zxz = [0.0, 0.0, 0.0]",
            "euler_zxz = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
            "home.euler_zxz",
            7,
            3,
        ),
        ("com = [0.0, 0.0, 0.10]", "com = [0.0, 0.0, 0.10, 5.0]", "platform.com", 4, 3),
        ("position = [0.0, 0.0, 1.6]", "position = [0.0, 0.0, 1.6, 1.0]", "home.position", 4, 3),
        (
            "inertia = [12.0, 12.0, 20.0]",
            "inertia = [12.0, 12.0, 20.0, 1.0]",
            "platform.inertia",
            4,
            3,
        ),
        (
            "angles_deg = [260.0, 280.0, 20.0, 40.0, 140.0, 160.0]",
            "angles_deg = [260.0, 280.0, 20.0, 40.0, 140.0, 160.0, 180.0]",
            "base.joints.angles_deg",
            7,
            6,
        ),
        (
            "radius = 1.0                          # m\n"
            "angles_deg = [260.0, 280.0, 20.0, 40.0, 140.0, 160.0]",
            _POINTS4,
            "base.joints.points[0]",
            4,
            3,
        ),
    ],
)
def test_regression_platform_arrays_longer_than_documented_are_refused_not_truncated(
    tmp_path, find, replace, field, given, takes
):
    text = _reference_text()
    assert find in text
    path = tmp_path / "long.toml"
    path.write_text(text.replace(find, replace, 1))
    with pytest.raises(stewart.PlatformFileError) as info:
        stewart.load_platform(path)
    msg = str(info.value)
    assert f"`{field}`" in msg and f"{given} values given, the field takes {takes}" in msg
    assert str(path) in msg


@pytest.mark.parametrize(
    "call",
    [
        lambda p: stewart.euler_zxz_to_rotation([0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0]),
        lambda p: stewart.quaternion_to_rotation([1.0, 0.0, 0.0, 0.0, 0.0]),
        lambda p: p.inverse_kinematics([0.0, 0.0, 1.6, 1.0], R),
        lambda p: p.leg_rates(H, R, [0.0] * 7),
        lambda p: stewart._core.Controller(
            p,
            '{"controller": {"period": 0.001}, "impedance": {"mass": [1,1,1,1,1,1,1],'
            ' "damping": [0,0,0,0,0,0], "stiffness": [0,0,0,0,0,0]}}',
        ),
    ],
)
def test_regression_python_arrays_longer_than_documented_are_refused(platform, call):
    with pytest.raises(StewartError):
        call(platform)


def _recording_text(header_unit_of_time: str) -> str:
    cols = ["time" + header_unit_of_time]
    cols += [f"leg_length_{i} [m]" for i in range(1, 7)]
    cols += [f"motor_current_{i} [A]" for i in range(1, 7)]
    row = lambda t: ",".join([str(t)] + ["1.7"] * 6 + ["0.1"] * 6)  # noqa: E731
    return "\n".join([",".join(cols), row(0.0), row(0.001), row(0.002)]) + "\n"


@pytest.mark.parametrize("unit", [" [ms]", " [min]", " [S]", " []", " [m]"])
def test_regression_units_in_recording_headers_are_checked(tmp_path, unit):
    from stewart.recording import RecordingError, read_recording

    path = tmp_path / "rec.csv"
    path.write_text(_recording_text(unit))
    with pytest.raises(RecordingError, match=r"line 1, column 'time': unit \[.*\], expected \[s\]"):
        read_recording(path)


def test_documented_units_and_no_units_are_read(tmp_path):
    from stewart.recording import read_recording

    for unit in (" [s]", "", "[s]"):
        path = tmp_path / "rec.csv"
        path.write_text(_recording_text(unit))
        assert read_recording(path).time.size == 3


def test_regression_units_in_reference_csv_headers_are_checked(tmp_path):
    from stewart.scenario import read_reference_csv

    path = tmp_path / "ref.csv"
    path.write_text(
        "time [s],x [mm],y [m],z [m],phi [rad],theta [rad],psi [rad]\n0,0,0,1.6,0,0,0\n"
    )
    with pytest.raises(stewart.PlatformFileError, match=r"column 'x': unit \[mm\], expected \[m\]"):
        read_reference_csv(path)
    path.write_text("time [s],x [m],y,z [m],phi [rad],theta [deg],psi\n0,0,0,1.6,0,0,0\n")
    with pytest.raises(stewart.PlatformFileError, match=r"'theta': unit \[deg\]"):
        read_reference_csv(path)
