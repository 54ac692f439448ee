"""A recording replayed through the compliance controller: what it would have commanded.

Record the machine in plain position mode (``recording.csv``: encoders, currents, the drives'
velocities, the pose reference), then replay the supervised controller over it before letting
it move the machine. The output shows how far the compliance would have moved each leg, what the
estimator saw, and what the supervisor would have done. The commands are computed, not sent; the
recorded machine did not react to them, so the replay is faithful while they stay close to the
recorded motion (the controller's offset is small).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from stewart._core import ArgumentTypeError, Controller, InputError, euler_zxz_to_rotation
from stewart.outputs import write_csv
from stewart.recording import Recording, _check_type

_STATES = ("ready", "running", "holding", "stopping", "stopped", "fault")


@dataclass
class Replay:
    """The controller's outputs over a recording, one row per sample."""

    time: np.ndarray
    leg_position_cmd: np.ndarray
    """(n, 6) m; NaN where the supervisor was not yet commanding."""
    leg_velocity_cmd: np.ndarray
    wrench_est: np.ndarray
    """(n, 6) N and N m, base frame, about the platform origin; NaN where the controller did
    not run."""
    state: list[str]
    events: list[tuple[float, str, str]] = field(default_factory=list)

    def offset(self, leg_lengths: np.ndarray) -> np.ndarray:
        """Return the commands minus the measured legs, (n, 6) m: how far compliance moves."""
        return np.asarray(self.leg_position_cmd - leg_lengths, dtype=float)


def replay(controller: Controller, recording: Recording) -> Replay:
    """Run ``controller`` over every sample of ``recording``.

    Parameters
    ----------
    controller : Controller
        A fresh controller (see :func:`stewart.controller.load_controller`); its period should
        be the recording's.
    recording : Recording
        The recorded samples; the pose reference is the recording's when it has one, else
        the platform's home.

    Returns
    -------
    Replay
        Commands, estimates and supervisor states.

    Raises
    ------
    ArgumentTypeError
        If ``controller`` is not a Controller or ``recording`` not a Recording.
    InputError
        If the controller has run (its state is not ``"ready"``: replay through a fresh one,
        or one stopped and reset), an array of the recording is not one row per sample
        (``time`` (n,), the others (n, 6)), the recording's median interval differs from the
        controller's period by more than 1 % (the supervisor's watchdog and the filters assume
        that period), or it has no leg rates and the controller needs them
        (``Controller.needs_leg_rates``).
    """
    _check_type(controller, Controller, "controller")
    _check_type(recording, Recording, "recording")
    # A controller that has run goes on from its last sample: a second replay through it read
    # the recording's start as time gone back, and every sample said "stopped" (before).
    if controller.state != "ready":
        raise InputError(
            f"the controller has run (it is {controller.state}): replay through a fresh one "
            "(stewart.controller.load_controller), or stop it and reset it first"
        )
    recording = _checked(recording)
    t = recording.time
    if t.size > 1:
        median = float(np.median(np.diff(t)))
        if abs(median - controller.period) > 0.01 * controller.period:
            raise InputError(
                f"the recording's median interval is {median:g} s, the controller's period "
                f"{controller.period:g} s: set controller.period to match"
            )
    if recording.leg_rates is None and controller.needs_leg_rates:
        raise InputError(
            "the recording has no leg_rate_1..6 columns, and the controller's estimator takes "
            "its accelerations from the drives' velocities (estimator.accelerations = "
            '"drive_velocities"): record them, or use accelerations = "positions"'
        )
    n = t.size
    cmd = np.full((n, 6), np.nan)
    vel = np.full((n, 6), np.nan)
    wrench = np.full((n, 6), np.nan)
    states = []
    rates = recording.leg_rates
    ref = recording.reference
    for k in range(n):
        out = controller.update(
            float(t[k]),
            recording.leg_lengths[k],
            recording.currents[k],
            None if rates is None else rates[k],
            position=None if ref is None else ref[k, :3],
            rotation=None if ref is None else euler_zxz_to_rotation(ref[k, 3:]),
        )
        if out["commanding"]:
            cmd[k] = out["leg_position_cmd"]
            vel[k] = out["leg_velocity_cmd"]
        if out["ran"]:
            wrench[k] = out["wrench_est"]
        elif "stop_wrench" in out:  # the estimate that stopped it, at that sample
            wrench[k] = out["stop_wrench"]
        states.append(str(out["state"]))
    return Replay(t, cmd, vel, wrench, states, controller.events())


def _floats(value: object, name: str) -> np.ndarray:
    """Return ``value`` as a float array, or raise ArgumentTypeError naming it."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentTypeError(
            f"`recording.{name}` must be an array of numbers, got {type(value).__name__}"
        ) from None


def _checked(recording: Recording) -> Recording:
    """Return the recording's arrays as floats, checked to be one row per sample."""
    time = _floats(recording.time, "time")
    if time.ndim != 1:
        raise InputError(f"`recording.time` must have shape (n,), got {time.shape}")
    n = time.size

    def legs(name: str) -> np.ndarray:
        arr = _floats(getattr(recording, name), name)
        if arr.shape != (n, 6):
            raise InputError(
                f"`recording.{name}` must have shape ({n}, 6) (one row per sample), got {arr.shape}"
            )
        return arr

    def optional(name: str) -> np.ndarray | None:
        return None if getattr(recording, name) is None else legs(name)

    return Recording(
        time, legs("leg_lengths"), legs("currents"), optional("reference"), optional("leg_rates")
    )


def write_replay(result: Replay, path: str | os.PathLike[str]) -> None:
    """Write the replay as CSV, units in the header.

    The supervisor's state is written as its index (ready = 0 .. fault = 5), as in the
    simulation log. Written whole or not at all (:func:`stewart.outputs.write_file`); raises
    ``OutputError`` if the path cannot be written.
    """
    if not isinstance(result, Replay):
        raise ArgumentTypeError(f"`result` must be a Replay, got {type(result).__name__}")
    header = ["time [s]"]
    header += [f"leg_cmd_{i} [m]" for i in range(1, 7)]
    header += [f"leg_vel_cmd_{i} [m/s]" for i in range(1, 7)]
    header += [f"est_{c} [N]" for c in ("fx", "fy", "fz")]
    header += [f"est_{c} [N m]" for c in ("mx", "my", "mz")]
    header += ["supervisor_state"]
    state = np.array([_STATES.index(s) for s in result.state], dtype=float)[:, None]
    data = np.hstack(
        [
            result.time[:, None],
            result.leg_position_cmd,
            result.leg_velocity_cmd,
            result.wrench_est,
            state,
        ]
    )
    write_csv(path, data, header)
