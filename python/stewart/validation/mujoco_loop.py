"""The supervised controller in a closed loop on a MuJoCo plant, with drives of its own.

Every other closed loop of the project runs the core's own simulated machine (``sim/``), built
from the same model the controller uses. Here the machine is MuJoCo's rigid bodies, and the
drives are written in this file from the platform file's numbers alone:

- the mechanism: :func:`stewart.validation.mujoco_model.build_mjcf` (platform on a free joint,
  legs on ball and slide joints, ``connect`` equalities made stiff), integrated by MuJoCo's
  ``implicitfast`` at the drives' rate; the drives' reflected rotor inertia is the slides'
  ``armature``, their Coulomb and viscous friction the slides' ``frictionloss`` and
  ``damping``;
- the machine differs from the file (:class:`MachineDifference`): more friction, a payload
  on the platform the file does not know, a torque constant off;
- each drive is a position-mode servo at its own rate (:class:`DriveTuning`): a position P
  loop with the controller's velocity as feedforward, a velocity PI loop with anti-windup on
  the encoder's difference, a current limit, and the force ``K_t i 2 pi / lead * eta`` on the
  slide (an ideal current loop: the current is the one commanded);
- the bus: the command computed from sample ``k`` is taken by the drives at sample ``k + 1``
  (``DriveTuning.command_delay``), as CANopen and EtherCAT drives take a cycle's targets at
  the next SYNC, and extrapolated within the cycle by its velocity;
- the sensors: encoder lengths quantized to the file's counts per revolution; the current each
  drive reports is the one it commanded, averaged over the control period, plus Gaussian noise
  of the file's ``sensing.current_noise_std`` and rounded to its ``current_resolution``; the
  drives' velocity at the sample is the encoder's difference over the last drive step;
- an external push: ``data.xfrc_applied`` on the platform body, a force at the platform's
  origin (base frame).

:func:`run_closed_loop` runs it and returns the samples; :func:`measure` reduces them to the
figures of docs/validation.md, "Closed loop on a MuJoCo plant". SI units throughout. MuJoCo
is the ``test`` extra and is imported when a plant is built (a missing one raises
:class:`stewart.extras.MissingDependencyError` saying what to install).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stewart._core import Controller, Platform, admittance_step_response
from stewart.extras import require

Array = NDArray[np.float64]

#: A reference: time (s) -> position (3,) m, rotation (3, 3), twist (6,) and twist rate (6,).
Reference = Callable[[float], tuple[Array, Array, Array, Array]]

#: Supervisor states in which the controller no longer runs the compliance loop.
STOPPED_STATES = ("stopping", "stopped", "fault")


def _mujoco() -> Any:
    return require("mujoco", "test")


@dataclass(frozen=True)
class DriveTuning:
    """The six drives' servo loops and limits (the same on every leg).

    Parameters
    ----------
    rate_hz : float
        Rate of the drives' loops, Hz; also MuJoCo's step (``1 / rate_hz``). Must divide the
        controller's period into a whole number of steps.
    position_gain : float
        Position loop gain, 1/s: velocity command per position error.
    velocity_bandwidth : float
        Velocity loop bandwidth, rad/s, on the file's mass per leg (reflected inertia, rod,
        cylinder and a sixth of the platform): the proportional gain is this times that mass
        over the file's force per ampere (A s/m).
    integral_corner : float
        The velocity loop's integral corner, rad/s: integral gain = proportional gain times
        this (A/m).
    current_limit : float
        Current limit, A (a drive at it is reported to the supervisor).
    command_delay : int
        Samples between a measurement and the drives taking the command computed from it
        (1: the next SYNC, as a fieldbus; 0: at once).
    """

    rate_hz: float = 8000.0
    position_gain: float = 60.0
    velocity_bandwidth: float = 250.0
    integral_corner: float = 50.0
    current_limit: float = 20.0
    command_delay: int = 1


@dataclass(frozen=True)
class MachineDifference:
    """How the MuJoCo machine differs from the platform file the controller runs on.

    Parameters
    ----------
    friction_scale : float
        Factor on the file's Coulomb (``frictionloss``) and viscous (``damping``) friction.
    payload_mass : float
        Mass on the platform the file does not know, kg (0: none).
    payload_position : tuple of float
        Its centre of mass in the platform frame, m.
    payload_inertia : float
        Its principal moments of inertia about its centre of mass, kg m^2.
    torque_constant_scale : float
        Factor on the file's torque constant (the drives still convert with the file's).
    coulomb_law : str
        ``"frictionloss"``: the Coulomb friction is MuJoCo's dry friction on the slides (it
        sticks: at rest it holds up to its level); ``"tanh"``: the platform file's smooth law
        ``F_c tanh(v / v_s)`` instead, applied as a force from the slide's velocity at each
        step (no sticking: to tell the two apart).
    """

    friction_scale: float = 1.2
    payload_mass: float = 10.0
    payload_position: tuple[float, float, float] = (0.0, 0.0, 0.1)
    payload_inertia: float = 0.05
    torque_constant_scale: float = 0.98
    coulomb_law: str = "frictionloss"


#: The same machine as the file: no difference.
SAME_MACHINE = MachineDifference(1.0, 0.0, (0.0, 0.0, 0.0), 0.0, 1.0)


@dataclass(frozen=True)
class Push:
    """A force on the platform at its origin, constant from ``start`` to ``end``.

    Parameters
    ----------
    start, end : float
        When it acts, s.
    force : tuple of float
        The force, N, in the base frame.
    """

    start: float
    end: float
    force: tuple[float, float, float]

    def at(self, t: float) -> Array:
        """Return the force (3,) N at time ``t`` s (zero outside ``[start, end)``)."""
        if self.start <= t < self.end:
            return np.asarray(self.force, dtype=float)
        return np.zeros(3)


def hold_reference(platform: Platform) -> Reference:
    """Return a reference that holds the platform at its home pose."""
    pos, rot = platform.home_position.copy(), platform.home_rotation.copy()
    zero = np.zeros(6)

    def reference(t: float) -> tuple[Array, Array, Array, Array]:
        return pos, rot, zero, zero

    return reference


def sine_z_reference(
    platform: Platform, offset: float = 1.6, amplitude: float = 0.2, frequency_hz: float = 0.125
) -> Reference:
    """Return the paper's reference: ``z = offset + amplitude sin(2 pi f t)`` m, else home."""
    home, rot = platform.home_position.copy(), platform.home_rotation.copy()
    w = 2.0 * np.pi * frequency_hz

    def reference(t: float) -> tuple[Array, Array, Array, Array]:
        pos = home.copy()
        pos[2] = offset + amplitude * np.sin(w * t)
        twist = np.zeros(6)
        twist[2] = amplitude * w * np.cos(w * t)
        rate = np.zeros(6)
        rate[2] = -amplitude * w * w * np.sin(w * t)
        return pos, rot, twist, rate

    return reference


class MujocoPlant:
    """The machine: MuJoCo's mechanism, six position-mode drives and their sensors.

    Parameters
    ----------
    platform : Platform
        The platform file's model: geometry, masses, the drive chain and the sensors' numbers
        (the machine differs from it by ``machine``).
    drive : DriveTuning
        The drives' loops.
    machine : MachineDifference
        How the machine differs from the file.
    seed : int
        Seed of the current noise.

    Notes
    -----
    The drives hold their targets from the start; :meth:`settle` lets them take up the
    machine's weight before a controller is connected.
    """

    def __init__(
        self,
        platform: Platform,
        drive: DriveTuning | None = None,
        machine: MachineDifference | None = None,
        seed: int = 0,
    ) -> None:
        mujoco = _mujoco()
        from stewart.validation.mujoco_model import MujocoPlatform, build_mjcf

        self.drive = drive = DriveTuning() if drive is None else drive
        self.machine = machine = MachineDifference() if machine is None else machine
        self.platform = platform
        self.step = 1.0 / drive.rate_hz
        params = platform.parameters()
        act, sensing = params["actuator"], params["sensing"]
        xml = build_mjcf(
            platform,
            timestep=self.step,
            integrator="implicitfast",
            armature=platform.reflected_inertia,
            constraint_solref=(2.0 * self.step, 1.0),
            constraint_solimp=(0.9999, 0.9999, 0.001, 0.5, 2.0),
        )
        spec = mujoco.MjSpec.from_string(xml)
        if machine.payload_mass > 0.0:
            spec.body("platform").add_body(
                name="payload",
                pos=list(machine.payload_position),
                mass=machine.payload_mass,
                inertia=[machine.payload_inertia] * 3,
                explicitinertial=True,
            )
        model = spec.compile()
        self.mj = MujocoPlatform(platform, model, mujoco.MjData(model))
        if machine.coulomb_law not in ("frictionloss", "tanh"):
            raise ValueError(
                f"coulomb_law must be 'frictionloss' or 'tanh', got {machine.coulomb_law!r}"
            )
        coulomb = float(act["coulomb_friction"]) * machine.friction_scale
        for dof in self.mj.drive_dofs:  # the legs' friction, on the compiled model's slides
            if machine.coulomb_law == "frictionloss":
                model.dof_frictionloss[dof] = coulomb
            model.dof_damping[dof] = float(act["viscous_friction"]) * machine.friction_scale
        self._dofs = np.array(self.mj.drive_dofs)
        self._smooth_coulomb = coulomb if machine.coulomb_law == "tanh" else 0.0
        self._smoothing = float(act["friction_smoothing_velocity"])
        self._mj_step = mujoco.mj_step
        m = model

        obj = mujoco.mjtObj
        slides = [mujoco.mj_name2id(m, obj.mjOBJ_JOINT, f"drive{i + 1}") for i in range(6)]
        self._slide_q = np.array([int(m.jnt_qposadr[j]) for j in slides])
        rods = [mujoco.mj_name2id(m, obj.mjOBJ_BODY, f"rod{i + 1}") for i in range(6)]
        self._rod_offset = np.array([float(m.body_pos[b][2]) for b in rods])
        self._body = int(mujoco.mj_name2id(m, obj.mjOBJ_BODY, "platform"))

        # The drive chain: the file's numbers, the machine's torque constant.
        lead, eta = float(act["lead"]), float(act["efficiency"])
        kt = float(act["torque_constant"])
        self.force_per_amp = kt * machine.torque_constant_scale * 2.0 * np.pi / lead * eta
        legs = params["legs"]
        leg_mass = (
            platform.reflected_inertia
            + float(legs["rod"]["mass"])
            + float(legs["cylinder"]["mass"])
            + float(params["platform"]["mass"]) / 6.0
        )
        self.velocity_gain = drive.velocity_bandwidth * leg_mass / platform.force_per_amp
        self.integral_gain = self.velocity_gain * drive.integral_corner
        self.encoder_step = lead / float(sensing["encoder_counts_per_rev"])
        self.noise_std = float(sensing["current_noise_std"])
        self.resolution = float(sensing["current_resolution"])
        self._rng = np.random.default_rng(seed)

        self.mj.set_positions(platform.home_position, platform.home_rotation)
        self.time = 0.0
        self._lengths = self.encoder()
        self.leg_rates = np.zeros(6)
        self._integral = np.zeros(6)
        self._target = self._lengths.copy()
        self._target_rate = np.zeros(6)
        self._target_time = 0.0
        self._force = np.zeros(3)
        self.currents = np.zeros(6)
        self.limited = np.zeros(6, dtype=bool)

    # ---- sensors -------------------------------------------------------------------------
    def true_lengths(self) -> Array:
        """Return the legs' lengths, m, joint centre to joint centre (MuJoCo's slides)."""
        return np.asarray(self._rod_offset + self.mj.data.qpos[self._slide_q], dtype=float)

    def encoder(self) -> Array:
        """Return the legs' lengths as the encoders read them, m (quantized to one count)."""
        q = self.encoder_step
        return np.asarray(np.round(self.true_lengths() / q) * q, dtype=float)

    def position(self) -> Array:
        """Return the platform origin in the base frame, m."""
        return np.array(self.mj.data.qpos[0:3], dtype=float)

    def rotation(self) -> Array:
        """Return the platform's rotation matrix (3, 3)."""
        return np.array(self.mj.data.xmat[self._body], dtype=float).reshape(3, 3)

    def reported_currents(self, mean_current: Array) -> Array:
        """Return what the drives report for a period of this mean commanded current, A."""
        out = mean_current + self._rng.normal(0.0, self.noise_std, 6)
        if self.resolution > 0.0:
            out = np.round(out / self.resolution) * self.resolution
        return np.asarray(out, dtype=float)

    # ---- drives --------------------------------------------------------------------------
    def command(self, position: Array, velocity: Array) -> None:
        """Take new leg targets (m) and velocities (m/s) now; extrapolated by the velocity."""
        self._target = np.array(position, dtype=float)
        self._target_rate = np.array(velocity, dtype=float)
        self._target_time = self.time

    def advance(self, steps: int, push: Callable[[float], Array] | None = None) -> Array:
        """Run ``steps`` drive steps; returns the mean commanded current (6,) A over them.

        ``push(t)`` gives the force (3,) N at the platform origin (base frame) at time t.
        Sets :attr:`limited` to the legs whose current reached the limit in these steps and
        :attr:`leg_rates` to the encoder's difference over the last step.
        """
        d = self.mj.data
        model = self.mj.model
        dt = self.step
        kp, kv, ki = self.drive.position_gain, self.velocity_gain, self.integral_gain
        limit = self.drive.current_limit
        total = np.zeros(6)
        limited = np.zeros(6, dtype=bool)
        lengths = self._lengths
        rates = self.leg_rates
        for _ in range(steps):
            target = self._target + self._target_rate * (self.time - self._target_time)
            velocity_ref = self._target_rate + kp * (target - lengths)
            error = velocity_ref - rates
            wanted = kv * error + self._integral
            current = np.clip(wanted, -limit, limit)
            saturated = current != wanted
            limited |= saturated
            # Anti-windup: no integration that would drive a saturated output further.
            grow = ~saturated | (np.sign(error) != np.sign(wanted))
            self._integral += np.where(grow, ki * error * dt, 0.0)
            d.ctrl[:] = current * self.force_per_amp
            if self._smooth_coulomb > 0.0:
                slide_v = d.qvel[self._dofs]
                d.qfrc_applied[self._dofs] = -self._smooth_coulomb * np.tanh(
                    slide_v / self._smoothing
                )
            total += current
            force = self._force if push is None else push(self.time)
            self._apply(force)
            self._mj_step(model, d)
            self.time += dt
            new = self.encoder()
            rates = (new - lengths) / dt
            lengths = new
        self._lengths, self.leg_rates = lengths, rates
        self.limited = limited
        self.currents = total / steps
        return self.currents

    def _apply(self, force: Array) -> None:
        # xfrc_applied acts at the body's centre of mass; the force is at the platform origin.
        d = self.mj.data
        arm = d.xipos[self._body] - d.xpos[self._body]
        d.xfrc_applied[self._body, :3] = force
        d.xfrc_applied[self._body, 3:] = -np.cross(arm, force)

    def settle(self, duration: float, chunk: int = 1) -> None:
        """Hold the present targets for ``duration`` s, with no controller.

        The drives take up the machine's weight meanwhile. Run ``chunk`` steps at a time, so
        that :attr:`currents` is the last chunk's mean (a controller period's). The clock is
        set back to 0 afterwards.
        """
        for _ in range(max(1, int(round(duration / (chunk * self.step))))):
            self.advance(chunk)
        self._target_time -= self.time
        self.time = 0.0


@dataclass
class ClosedLoopRun:
    """The samples of :func:`run_closed_loop`, one row per controller period (SI units).

    Attributes
    ----------
    time : ndarray (n,)
        Sample times, s.
    position, reference : ndarray (n, 3)
        The platform origin (MuJoCo's) and the reference, m, base frame.
    tilt : ndarray (n,)
        The angle between the platform's rotation and the reference's, rad.
    applied : ndarray (n, 3)
        The force applied at the platform origin over the period after the sample, N.
    wrench_est : ndarray (n, 6)
        The controller's estimate, N and N m (NaN where it did not run).
    contact, warming_up : ndarray (n,) of bool
        The controller's contact flag and warm-up flag.
    state : list of str
        The supervisor's state after each update.
    currents : ndarray (n, 6)
        The currents reported to the controller, A.
    leg_lengths, leg_rates : ndarray (n, 6)
        The encoders' lengths, m, and the drives' velocities, m/s, reported to the controller.
    leg_commands : ndarray (n, 6)
        The controller's leg position commands, m (NaN where it sent none).
    limited : ndarray (n,) of bool
        Whether a drive was at its current limit in the period before the sample.
    events : list of tuple
        The supervisor's events ``(time, cause, state)``.
    period : float
        The controller's period, s.
    """

    time: Array
    position: Array
    reference: Array
    tilt: Array
    applied: Array
    wrench_est: Array
    contact: NDArray[np.bool_]
    warming_up: NDArray[np.bool_]
    state: list[str]
    currents: Array
    leg_lengths: Array
    leg_rates: Array
    leg_commands: Array
    limited: NDArray[np.bool_]
    events: list[tuple[float, str, str]] = field(default_factory=list)
    period: float = 0.0

    @property
    def stopped(self) -> bool:
        """Whether the supervisor stopped the platform (or faulted) at any sample."""
        return any(s in STOPPED_STATES for s in self.state)


def run_closed_loop(
    platform: Platform,
    controller: Controller,
    duration: float,
    reference: Reference | None = None,
    pushes: Sequence[Push] = (),
    plant: MujocoPlant | None = None,
    settle: float = 0.5,
) -> ClosedLoopRun:
    """Run ``controller`` on a MuJoCo plant for ``duration`` s.

    Parameters
    ----------
    platform : Platform
        The platform file the plant is built from (see :class:`MujocoPlant`).
    controller : Controller
        The supervised controller (e.g. :func:`stewart.controller.load_controller`), fresh.
    duration : float
        Run length, s, from the first sample.
    reference : callable, optional
        ``t -> (position, rotation, twist, twist_rate)`` (default: held at home).
    pushes : sequence of Push
        External forces at the platform origin.
    plant : MujocoPlant, optional
        The machine (default: ``MujocoPlant(platform)``: the default drives and difference).
    settle : float
        Seconds the drives hold the home pose before the first sample, s.

    Returns
    -------
    ClosedLoopRun
        One row per controller sample.

    Raises
    ------
    ValueError
        If the controller's period is not a whole number of the drives' steps.
    """
    if reference is None:
        reference = hold_reference(platform)
    if plant is None:
        plant = MujocoPlant(platform)
    period = float(controller.period)
    steps = int(round(period / plant.step))
    if steps < 1 or abs(steps * plant.step - period) > 1e-9 * period:
        raise ValueError(
            f"controller period {period} s is not a whole number of drive steps ({plant.step} s)"
        )
    plant.settle(settle, steps)

    def push(t: float) -> Array:
        total = np.zeros(3)
        for p in pushes:
            total += p.at(t)
        return total

    n = int(round(duration / period)) + 1
    out = ClosedLoopRun(
        time=np.arange(n, dtype=float) * period,
        position=np.zeros((n, 3)),
        reference=np.zeros((n, 3)),
        tilt=np.zeros(n),
        applied=np.zeros((n, 3)),
        wrench_est=np.full((n, 6), np.nan),
        contact=np.zeros(n, dtype=bool),
        warming_up=np.zeros(n, dtype=bool),
        state=[],
        currents=np.zeros((n, 6)),
        leg_lengths=np.zeros((n, 6)),
        leg_rates=np.zeros((n, 6)),
        leg_commands=np.full((n, 6), np.nan),
        limited=np.zeros(n, dtype=bool),
        period=period,
    )
    pending: list[tuple[Array, Array]] = []
    mean_current = plant.currents
    for k in range(n):
        t = k * period
        pos, rot, twist, rate = reference(t)
        currents = plant.reported_currents(mean_current)
        if plant.limited.any():
            controller.report_current_limit([bool(x) for x in plant.limited])
        lengths = plant.encoder()
        out.leg_lengths[k] = lengths
        out.leg_rates[k] = plant.leg_rates
        res = controller.update(
            t,
            lengths,
            currents,
            plant.leg_rates,
            position=pos,
            rotation=rot,
            twist=twist,
            twist_rate=rate,
        )
        out.position[k] = plant.position()
        out.reference[k] = pos
        cos = (np.trace(rot.T @ plant.rotation()) - 1.0) / 2.0
        out.tilt[k] = float(np.arccos(np.clip(cos, -1.0, 1.0)))
        out.currents[k] = currents
        out.limited[k] = bool(plant.limited.any())
        out.state.append(str(res["state"]))
        if res.get("ran", False):
            out.wrench_est[k] = res["wrench_est"]
            out.contact[k] = bool(res["contact"])
            out.warming_up[k] = bool(res["warming_up"])
        cmd_p = np.asarray(res["leg_position_cmd"], dtype=float)
        cmd_v = np.asarray(res["leg_velocity_cmd"], dtype=float)
        if res["commanding"] and np.isfinite(cmd_p).all() and np.isfinite(cmd_v).all():
            pending.append((cmd_p, cmd_v))
            out.leg_commands[k] = cmd_p
        if len(pending) > plant.drive.command_delay:
            plant.command(*pending.pop(0))
        out.applied[k] = push(t)
        mean_current = plant.advance(steps, push)
    out.events = [(float(a), str(b), str(c)) for a, b, c in controller.events()]
    return out


def measure(
    run: ClosedLoopRun,
    push: Push,
    mass: float,
    damping: float,
    stiffness: float,
    after: float,
    settle_after: float = 4.0,
) -> dict[str, Any]:
    """Reduce a run with one push along one base axis to its figures.

    Parameters
    ----------
    run : ClosedLoopRun
        The run.
    push : Push
        Its push (along one axis of the base frame).
    mass, damping, stiffness : float
        The impedance along that axis, kg, N s/m, N/m.
    after : float
        Free motion is counted from this time, s (the end of the warm-up and tare).
    settle_after : float
        Seconds after the push's end before free motion is counted again (the admittance's
        return), s.

    Returns
    -------
    dict
        ``axis`` (0, 1, 2); ``push_deviation_m`` (the platform's deviation from the reference
        along the push at the push's last sample), ``second_order_m`` (the admittance's step
        response at that time), ``static_m`` (F / K); ``free_max_m`` (3,) and
        ``free_max_norm_m`` (the largest deviation from the reference per axis and its norm,
        outside contact after ``after``), ``free_max_tilt_rad``; ``estimate_error_mean_n`` and
        ``estimate_error_rms_n`` (3,) (estimated minus applied force over the push's second
        half, when the filters have risen), ``estimate_error_full_mean_n`` (3,) (over the whole
        push); ``bias_mean_n`` and ``bias_max_n`` (3,) (the estimate's mean and largest
        magnitude outside contact); ``returned_m`` (the deviation along the push
        ``settle_after`` s after it); ``false_contact_fraction``; ``stopped``, ``stop_time_s``
        (the first sample in a stopped state, or None), ``events``.
    """
    t = run.time
    force = np.asarray(push.force, dtype=float)
    axis = int(np.argmax(np.abs(force)))
    f = float(force[axis])
    dev = run.position - run.reference
    k_end = int(np.searchsorted(t, push.end - 1e-9)) - 1
    k_ret = min(int(np.searchsorted(t, push.end + settle_after - 1e-9)), t.size - 1)
    in_push = (t >= push.start) & (t < push.end)
    late = (t >= 0.5 * (push.start + push.end)) & (t < push.end)
    running = np.array([s not in STOPPED_STATES for s in run.state])
    free = (t >= after) & ~((t >= push.start) & (t < push.end + settle_after)) & running
    err = run.wrench_est[:, :3] - run.applied
    est = run.wrench_est[:, :3]

    def stat(values: Array, how: str) -> list[float]:
        if values.shape[0] == 0 or not np.isfinite(values).any():
            return [float("nan")] * 3
        if how == "mean":
            return [float(v) for v in np.nanmean(values, axis=0)]
        if how == "rms":
            return [float(v) for v in np.sqrt(np.nanmean(values**2, axis=0))]
        return [float(v) for v in np.nanmax(np.abs(values), axis=0)]

    return {
        "axis": axis,
        "force_n": f,
        "push_deviation_m": float(dev[k_end, axis]),
        "second_order_m": admittance_step_response(
            mass, damping, stiffness, f, float(t[k_end]) - push.start
        ),
        "static_m": f / stiffness,
        "returned_m": float(dev[k_ret, axis]),
        "free_max_m": stat(dev[free], "max"),
        "free_max_norm_m": float(np.linalg.norm(dev[free], axis=1).max()) if free.any() else 0.0,
        "free_max_tilt_rad": float(run.tilt[free].max()) if free.any() else 0.0,
        "estimate_error_mean_n": stat(err[late], "mean"),
        "estimate_error_rms_n": stat(err[late], "rms"),
        "estimate_error_full_mean_n": stat(err[in_push], "mean"),
        "bias_mean_n": stat(est[free], "mean"),
        "bias_max_n": stat(est[free], "max"),
        "false_contact_fraction": float(run.contact[free].mean()) if free.any() else 0.0,
        "stopped": run.stopped,
        "stop_time_s": float(t[~running][0]) if (~running).any() else None,
        "events": list(run.events),
    }
