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
        (lambda p: p.friction_force([0.0, np.nan]), "`leg_rate` must be finite"),
        (lambda p: p.motor_current([1.0, 2.0], [0.0, 0.0, 0.0], 0.0), "leading shape"),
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
