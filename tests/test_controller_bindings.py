"""Regressions of the eighteenth hostile review that needed the bindings: a stop request from
another thread while `Controller.update` reads its arguments, a batch where one sample is
meant, one rule for the controller's times, and rotation vectors at every angle."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import stewart
from stewart._core import rotation_to_vector
from stewart.controller import load_controller
from stewart.scenario import load_scenario


def _controller() -> tuple[stewart.Controller, np.ndarray, np.ndarray]:
    """The paper-1khz controller and the reference platform at home, at rest: legs, currents."""
    ctl = load_controller(load_scenario("paper-1khz"))
    platform = stewart.load_platform("reference")
    home_p, home_r = platform.home_position, platform.home_rotation
    legs = platform.inverse_kinematics(home_p, home_r)["lengths"]
    forces = platform.inverse_dynamics(home_p, home_r, np.zeros(6), np.zeros(6))
    return ctl, legs, platform.motor_current(forces, np.zeros(6), np.zeros(6))


def vector_to_rotation(v: np.ndarray) -> np.ndarray:
    """Rodrigues' formula in NumPy (an independent exponential map), for (..., 3) vectors."""
    v = np.asarray(v, dtype=float)
    angle = np.linalg.norm(v, axis=-1)[..., None, None]
    k = np.zeros(v.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    k = k - np.swapaxes(k, -1, -2)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = np.where(angle > 0, np.sin(angle) / angle, 1.0)
        b = np.where(angle > 0, (1 - np.cos(angle)) / angle**2, 0.5)
    return np.eye(3) + a * k + b * (k @ k)


class SlowArray:
    """An array whose conversion runs Python code (as a pandas Series' does), long enough for
    another thread to run meanwhile."""

    def __init__(self, values: np.ndarray, started: threading.Event, release: threading.Event):
        self.values, self.started, self.release = values, started, release

    def __array__(self, dtype=None, copy=None):
        self.started.set()
        assert self.release.wait(10.0)
        return np.asarray(self.values, dtype=dtype)


def test_regression_a_stop_request_during_an_update_raised_already_borrowed():
    # Before: `update` held the controller borrowed while it converted its arguments; a stop
    # button's `request_stop` from another thread meanwhile raised RuntimeError("Already
    # borrowed") and the stop was lost (200 of 200 calls in the review's test).
    ctl, legs, currents = _controller()
    ctl.update(0.0, legs, currents, np.zeros(6))
    started, release = threading.Event(), threading.Event()
    errors: list[BaseException] = []

    def stop() -> None:
        assert started.wait(10.0)
        try:
            ctl.request_stop(0.0015)
        except BaseException as exc:  # noqa: BLE001 - the test reports whatever it was
            errors.append(exc)
        finally:
            release.set()

    thread = threading.Thread(target=stop)
    thread.start()
    ctl.update(0.001, SlowArray(legs, started, release), currents, np.zeros(6))
    thread.join(10.0)
    assert errors == []
    ctl.update(0.002, legs, currents, np.zeros(6))
    assert any("stop" in cause for _, cause, _ in ctl.events()), ctl.events()


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("position", np.zeros((2, 3))),
        ("rotation", np.stack([np.eye(3), np.eye(3)])),
        ("twist", np.zeros((2, 6))),
        ("twist_rate", np.zeros((1, 6))),
    ],
)
def test_regression_update_took_the_first_row_of_a_batch(name, value):
    # Before: a (2, 3) position, a (2, 3, 3) rotation, a (2, 6) twist passed, the first row
    # used and the rest dropped without a word.
    ctl, legs, currents = _controller()
    kwargs = {name: value}
    if name != "position":
        kwargs["position"] = stewart.load_platform("reference").home_position
    with pytest.raises(stewart.InputError, match=f"`{name}` must have shape"):
        ctl.update(0.0, legs, currents, np.zeros(6), **kwargs)


def test_regression_a_negative_time_passed_update_and_then_nothing_could_stop_it():
    # Before: update(-5.0) ran, and request_stop, report_overrun and reset at that clock's
    # times were refused: one rule now, the event log's (finite, >= 0 s).
    ctl, legs, currents = _controller()
    with pytest.raises(stewart.InputError, match="`time` must be finite and >= 0 s, got -5"):
        ctl.update(-5.0, legs, currents, np.zeros(6))
    assert ctl.state == "ready"


def _half_turn(axis: np.ndarray) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return 2.0 * np.outer(a, a) - np.eye(3)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [1, 1, 0], [1, -2, 3]])
def test_regression_the_rotation_vector_of_a_half_turn_was_zero_nan_or_wrong(axis):
    # Before (nalgebra's scaled_axis): diag(1, -1, -1) gave [0, 0, 0] (no rotation), a half
    # turn about (1, 1, 0) NaN, one about (1, -2, 3) a rotation 0.43 rad off.
    r = _half_turn(np.array(axis))
    v = np.asarray(rotation_to_vector(r))
    assert np.isfinite(v).all()
    np.testing.assert_allclose(np.linalg.norm(v), np.pi, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(vector_to_rotation(v)), r, atol=1e-12)


def test_rotation_vectors_round_trip_to_rounding_at_every_angle():
    # Cross-checked against the exponential map: small angles kept their digits too
    # (nalgebra's scaled_axis lost 4e-5 of a 1e-6 rad rotation and all of a 1e-12 rad one).
    rng = np.random.default_rng(3)
    axes = rng.normal(size=(20, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    for angle in (1e-12, 1e-6, 0.5, 2.0, np.pi - 1e-9):
        v = axes * angle
        back = np.asarray(rotation_to_vector(np.asarray(vector_to_rotation(v))))
        np.testing.assert_allclose(back, v, rtol=0, atol=1e-15 * angle + 2e-9 * (angle > 3))


def test_regression_quiet_nans_of_the_review():
    # Before: admittance_step_response at 1e100 s NaN (the exponential overflowed; the response
    # is F / K there), min_sin_theta = 0 NaN at home and a negative one accepted, and
    # Simulation.advance(nan) did nothing without a word.
    from stewart._core import (
        Simulation,
        admittance_step_response,
        angular_velocity_to_euler_zxz_rates,
    )

    assert admittance_step_response(20.0, 300.0, 500.0, 100.0, 1e100) == 0.2
    for bad in (0.0, -1e-6, float("nan")):
        with pytest.raises(stewart.InputError, match="`min_sin_theta` must be finite and > 0"):
            angular_velocity_to_euler_zxz_rates(np.zeros(3), np.zeros(3), min_sin_theta=bad)
    sc = load_scenario("paper-1khz").set("duration", 0.05)
    sim = Simulation(sc.platform(), sc.to_json())
    with pytest.raises(stewart.InputError, match="`until` must be a time"):
        sim.advance(float("nan"))
    sim.advance(float("inf"))
    assert sim.done
