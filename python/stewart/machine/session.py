"""A machine brought up over CANopen: check, enable and hold, and the supervised loop.

:class:`MachineSession` connects the six drives of a machine file (or, with ``sim=True``, six
simulated CiA 402 drives on python-can's virtual bus), configures them by SDO and cycles at the
machine's period. Each cycle (:meth:`MachineSession.follow`): the TPDO images through the
core's ``Cia402Master`` (its checks: drive fault, following error, a drive leaving Operation
enabled, a node that stops answering, a late cycle), the supervised ``Controller`` on the
measured legs and currents with the master's fault passed on, the master told the supervisor's
state (its controlled stop ends in the drives' quick stop), the command through the RPDOs. A
fault stops the platform and is never reset here: :meth:`MachineSession.fault_reset` is the
operator's.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stewart._core import Controller, Platform, ScenarioReference, StewartError
from stewart.drives.canopen import CanopenDrives, Identity
from stewart.drives.sim import SimulatedCanopenDrives
from stewart.machine.file import Machine
from stewart.scenario import Scenario

#: The supervisor's states in the order the simulation log numbers them.
STATES = ("ready", "running", "holding", "stopping", "stopped", "fault")
#: The interpreter's thread switch interval while a session runs, s.
SWITCH_INTERVAL = 2e-4
#: CiA 402 states with the power stage on.
POWERED = ("operation_enabled", "quick_stop_active", "fault_reaction_active")


class MachineFault(StewartError):
    """The machine could not do what was asked (enable, hold, reset); the message says why."""


def columns(sim: bool) -> list[str]:
    """Return the machine log's columns: the simulation log's that exist on a machine.

    With ``sim`` only: ``sim_time_s`` (the simulated drives' clock, which the scenario's
    pushes follow: one period per SYNC, whatever the wall clock did) and ``true_x_m`` ..
    ``true_z_m`` (the simulated platform's position then). ``drives_answered`` counts the
    drives whose TPDOs all answered the cycle's SYNC (the others read NaN), ``stale_tpdos``
    the TPDO frames dropped in the cycle as answers to an earlier SYNC. The orientations
    (``ref_r*``, ``meas_r*``: rotation vectors, rad, base frame) come last.
    """

    def legs(name: str) -> list[str]:
        return [name.format(i) for i in range(1, 7)]

    cols = ["time_s", "ref_x_m", "ref_y_m", "ref_z_m", "meas_x_m", "meas_y_m", "meas_z_m"]
    if sim:
        cols += ["sim_time_s", "true_x_m", "true_y_m", "true_z_m"]
    for kind in ("est", "gated"):
        cols += [f"{kind}_{a}_n" for a in ("fx", "fy", "fz")]
        cols += [f"{kind}_{a}_nm" for a in ("mx", "my", "mz")]
    cols += legs("leg_length_{}_m") + legs("leg_cmd_{}_m") + legs("leg_vel_cmd_{}_m_s")
    cols += legs("leg_acc_cmd_{}_m_s2") + legs("leg_rate_{}_m_s") + legs("current_raw_{}_a")
    cols += ["contact", "clamped", "rate_limited", "cmd_limited", "emergency_brake"]
    cols += ["controller_ok", "supervisor_state", "drives_answered", "stale_tpdos"]
    cols += [f"{k}_{a}_rad" for k in ("ref", "meas") for a in ("rx", "ry", "rz")]
    return cols


@dataclass
class MachineLog:
    """What :meth:`MachineSession.follow` saw and did, one row per cycle."""

    columns: list[str]
    data: np.ndarray
    """(n, len(columns)), SI units as the column names say."""
    reference_euler: np.ndarray
    """(n, 3) the reference's ZXZ angles, rad (for the recording)."""
    events: list[tuple[float, str, str]] = field(default_factory=list)
    """The supervisor's events ``(time s, cause, state)``."""
    fault: tuple[int, str, int, float] | None = None
    """The drive layer's fault ``(leg, kind, 0x603F code, time)``, or None; the time is the
    master's (wall clock), s since the loop's first cycle."""
    stop_time: float | None = None
    """Seconds from the fault (or the stop request) until no drive was powered."""

    def column(self, name: str) -> np.ndarray:
        """Return one column."""
        return np.asarray(self.data[:, self.columns.index(name)])


@dataclass
class CheckReport:
    """What :meth:`MachineSession.check` read; nothing moved."""

    identities: list[Identity]
    drive_states: list[str | None]
    leg_lengths: np.ndarray
    """(6,) m."""
    stroke: tuple[float, float]
    """The platform file's leg stroke, m."""
    position: np.ndarray | None
    """(3,) m, the pose by forward kinematics (None if it failed)."""
    euler: np.ndarray | None
    """(3,) rad, ZXZ."""
    fault: tuple[int, str, int, float] | None
    in_counts: list[bool]
    """Per leg: whether its whole stroke is 32-bit position counts (else 0x6064 wraps)."""

    @property
    def inside(self) -> list[bool]:
        """Whether each leg is inside its stroke."""
        lo, hi = self.stroke
        return [bool(lo <= x <= hi) for x in self.leg_lengths]


class MachineSession:
    """The machine's six drives on its bus (or simulated), configured and cycling.

    Parameters
    ----------
    machine : Machine
        The machine file.
    sim : bool, optional
        Six simulated drives on python-can's ``virtual`` interface instead of the machine
        file's bus (channel ``machine.sim_channel`` unless ``channel`` is given).
    scenario : Scenario, optional
        With ``sim``: the simulated platform is this scenario's machine (mismatch, walls,
        pushes, starting on its reference).
    channel : str, optional
        The virtual channel with ``sim``.
    """

    def __init__(
        self,
        machine: Machine,
        sim: bool = False,
        scenario: Scenario | None = None,
        channel: str | None = None,
    ) -> None:
        self.machine = machine
        self.platform: Platform = machine.platform()
        self.sim: SimulatedCanopenDrives | None = None
        bus: dict[str, Any] = {
            "interface": machine.bus.interface,
            "channel": machine.bus.channel,
            "bitrate": machine.bus.bitrate,
        }
        if sim:
            bus = {"interface": "virtual", "channel": channel or machine.sim_channel}
            settings: dict[str, Any] = {
                k: machine.master[k] for k in ("offsets", "rated_current") if k in machine.master
            }
            if scenario is not None:
                settings["scenario"] = scenario.to_json()
                settings["plant_platform"] = scenario.plant_platform()
            else:
                settings["seed"] = machine.sim_seed
            try:
                self.sim = SimulatedCanopenDrives(
                    self.platform,
                    machine.period,
                    machine.node_ids,
                    channel=bus["channel"],
                    **settings,
                )
            except StewartError as exc:
                if scenario is None:
                    raise
                from stewart.scenario import describe_error

                raise describe_error(scenario, exc) from None
        master = dict(machine.master)
        if sim:
            # A cycle may wait `sim.receive_window` periods for the simulated drives: the
            # watchdog counts from there.
            master["watchdog_periods"] = master.get("watchdog_periods", 3.0) + (
                machine.sim_receive_window
            )
        try:
            self.drives = CanopenDrives(
                self.platform,
                machine.node_ids,
                machine.period,
                sdo_timeout=machine.bus.sdo_timeout,
                receive_window=machine.sim_receive_window if sim else machine.bus.receive_window,
                **bus,
                **master,
            )
        except BaseException:
            if self.sim is not None:
                self.sim.close()
            raise
        self.identities: list[Identity] = []
        # The bus's threads (python-can's, and the simulated drives') take the interpreter's
        # lock from the cycle's thread: hand it over within 0.2 ms, not Python's 5 ms.
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, SWITCH_INTERVAL))

    # ------------------------------------------------------------------ basics

    @property
    def master(self) -> Any:
        """The core's ``Cia402Master`` (after :meth:`configure`)."""
        return self.drives._need_master()

    def configure(self) -> list[Identity]:
        """Configure the drives by SDO and start them by NMT (``CanopenDrives.configure``)."""
        self.identities = self.drives.configure()
        return self.identities

    def measure(self, cycles: int = 10) -> np.ndarray:
        """Cycle without commanding and return the legs' median length, (6,) m.

        Raises
        ------
        MachineFault
            If a drive never answered.
        """
        seen: list[np.ndarray] = []
        timeout = cycles * self.machine.period + 2.0
        self.drives.run(
            timeout,
            on_cycle=lambda t, m: seen.append(m[0]),
            until=lambda: sum(bool(np.all(np.isfinite(x))) for x in seen) >= cycles,
        )
        legs = np.array(seen) if seen else np.full((1, 6), np.nan)
        missing = [i + 1 for i in range(6) if not np.any(np.isfinite(legs[:, i]))]
        if missing:
            why = "".join(
                f"; leg {leg}'s TPDO{pdo} came with {got} bytes, its mapping has {mapped}"
                " (a drive padding its PDOs, or another mapping: they are not used)"
                for leg, (pdo, got, mapped) in sorted(self.drives.wrong_length.items())
                if leg in missing
            )
            raise MachineFault(f"no position from the drives of legs {missing}{why}")
        return np.asarray(np.nanmedian(legs, axis=0))

    def check(self) -> CheckReport:
        """Read identities, states and positions; the pose by forward kinematics. Nothing moves."""
        if not self.identities:
            self.configure()
        legs = self.measure()
        p = self.platform
        position: np.ndarray | None
        euler: np.ndarray | None
        try:
            pos, rot, _ = p.forward_kinematics(legs, p.home_position, p.home_rotation)
            from stewart._core import rotation_to_euler_zxz

            position, euler = np.asarray(pos), np.asarray(rotation_to_euler_zxz(rot))
        except StewartError:
            position = euler = None
        return CheckReport(
            identities=self.identities,
            drive_states=list(self.master.drive_states),
            leg_lengths=legs,
            stroke=(float(p.min_length), float(p.max_length)),
            position=position,
            euler=euler,
            fault=self.master.fault,
            in_counts=list(self.master.stroke_in_range(p.min_length, p.max_length)),
        )

    def _fault_text(self) -> str:
        f = self.master.fault
        if f is None:
            return "no fault"
        leg, kind, code, t = f
        return f"leg {leg}: {kind}, error code 0x{code:04X} at {t:.3f} s"

    def _drive_report(self) -> str:
        # What each drive last said: its state, statusword (bit 12: follows the target) and
        # modes of operation display 0x6061 (8: cyclic synchronous position).
        parts = []
        for leg, (state, report) in enumerate(
            zip(self.master.drive_states, self.master.drive_reports, strict=True), start=1
        ):
            if report is None:
                parts.append(f"leg {leg}: no answer")
            else:
                word, mode = report
                parts.append(f"leg {leg}: {state}, statusword 0x{word:04X}, 0x6061 = {mode}")
        return "; ".join(parts)

    def enable(self, timeout: float = 10.0) -> np.ndarray:
        """Walk the drives to Operation enabled at their measured positions.

        Returns
        -------
        numpy.ndarray
            The legs when enabled, (6,) m.

        Raises
        ------
        MachineFault
            If a leg is outside its stroke (nothing is enabled then), or a drive faults or
            does not reach Operation enabled.
        """
        m = self.master
        if m.state == "fault":
            raise MachineFault(f"the drives are in fault ({self._fault_text()}): reset first")
        report = self.check()
        outside = [i + 1 for i, ok in enumerate(report.inside) if not ok]
        if outside:
            lo, hi = report.stroke
            raise MachineFault(
                f"legs {outside} are outside the stroke {lo:.4f} .. {hi:.4f} m "
                f"({np.array2string(report.leg_lengths, precision=4)} m): not enabled; "
                "check the offsets (drives.offsets) or move the legs by hand"
            )
        wraps = [i + 1 for i, ok in enumerate(report.in_counts) if not ok]
        if wraps:
            raise MachineFault(
                f"legs {wraps}: the stroke is beyond the drives' 32-bit position counts with "
                "drives.offsets (0x6064 would wrap inside it, a multi-turn encoder's count near "
                "2^31): not enabled; set the drives' home offset (0x607C) so that the stroke's "
                "counts are small, and drives.offsets to match"
            )
        if m.state not in ("disabled", "enabling", "enabled"):
            why = self._fault_text() if m.fault else "the quick stop has not completed"
            raise MachineFault(f"cannot enable from {m.state!r} ({why})")
        m.enable()
        self.drives.run(timeout, until=lambda: m.state in ("enabled", "fault"))
        if m.state != "enabled":
            why = self._fault_text() if m.fault else "not in time"
            raise MachineFault(
                f"the drives did not reach Operation enabled: {why}; {self._drive_report()}"
            )
        return np.asarray(m.targets)

    def hold(self, duration: float) -> float:
        """Hold the targets for ``duration`` s; return the largest leg deviation seen, m.

        Raises
        ------
        MachineFault
            If a fault stops the drives meanwhile.
        """
        m = self.master
        start = np.asarray(m.targets)
        dev = [0.0]

        def on_cycle(t: float, meas: tuple[np.ndarray, ...]) -> None:
            if np.all(np.isfinite(meas[0])):
                dev[0] = max(dev[0], float(np.max(np.abs(meas[0] - start))))

        self.drives.run(duration, on_cycle=on_cycle, until=lambda: m.state != "enabled")
        if m.state != "enabled":
            raise MachineFault(f"holding stopped: {self._fault_text()}")
        return dev[0]

    def disable(self, timeout: float = 5.0) -> None:
        """Quick stop (when powered) and cycle until every drive is off."""
        m = self.master
        if m.state in ("enabled", "enabling"):
            m.quick_stop()
        self.drives.run(timeout, until=lambda: m.state in ("disabled", "fault"))

    def fault_reset(self, timeout: float = 5.0) -> bool:
        """Operator: reset the drives' faults; the drives stay disabled.

        Returns
        -------
        bool
            Whether there was a fault (False: nothing to reset).

        Raises
        ------
        MachineFault
            If a drive is still in fault after the reset (its cause persists).
        """
        m = self.master
        self.drives.run(3 * self.machine.period + 0.05)  # the drives' states, and a fault
        if m.state != "fault":
            return False
        m.fault_reset()
        self.drives.run(timeout, until=lambda: m.state != "fault")
        if m.state == "fault":
            raise MachineFault(f"the fault did not clear ({self._fault_text()})")
        return True

    # ------------------------------------------------------------------ the loop

    def follow(
        self,
        controller: Controller,
        reference: ScenarioReference,
        duration: float,
        on_cycle: Callable[[float, MachineSession], None] | None = None,
        linger: float = 0.3,
    ) -> MachineLog:
        """Run the supervised controller on the drives along ``reference`` for ``duration`` s.

        The drives must be enabled (:meth:`enable`). Time 0 is the first cycle; with simulated
        drives of a scenario, its wrench profile starts then. At ``duration`` the supervisor's
        controlled stop is requested (Ctrl-C requests it too); once stopped, the drives
        quick-stop (the core's ``follow_supervisor``). A drive fault reaches the supervisor
        through the master's report (and stops it); the loop ends once no drive is powered,
        ``linger`` s later, the drives left disabled or in fault, never re-enabled.

        Parameters
        ----------
        controller : Controller
            A fresh supervised controller at the machine's period.
        reference : ScenarioReference
            The pose reference (the scenario's).
        duration : float
            Seconds before the stop is requested.
        on_cycle : callable, optional
            ``on_cycle(time, session)`` at the start of each cycle (a test injects faults).
        linger : float, optional
            Seconds logged after the drives are off.

        Returns
        -------
        MachineLog
            The log, the supervisor's events, the drive layer's fault and the stop time.
        """
        m = self.master
        sim = self.sim
        cols = columns(sim is not None)
        rows: list[list[float]] = []
        eulers: list[np.ndarray] = []
        state: dict[str, Any] = {"t0": None, "stop": None, "off": None, "fault_t": None}
        state.update(n0=0, bus0=0.0, stale=self.drives.stale_frames)
        from stewart._core import rotation_to_euler_zxz, rotation_to_vector

        period = self.machine.period

        def cycle(t_bus: float, meas: tuple[np.ndarray, np.ndarray, np.ndarray]) -> Any:
            # The controller's clock is the measurement's: the SYNC at which the drives sampled
            # it (the estimator differences over it). Simulated drives step one period per
            # SYNC, so there it counts SYNCs; on a machine it is the SYNC's wall time.
            n, t_sync = self.drives.sampled_sync
            if state["t0"] is None:
                state["t0"], state["n0"], state["bus0"] = t_sync, n, t_bus
                if sim is not None:
                    sim.start_scenario(period)  # the next SYNC samples at one period
            t = (n - state["n0"]) * period if sim is not None else t_sync - state["t0"]
            if on_cycle is not None:
                on_cycle(t, self)
            legs, rates, currents = meas
            pos, rot, twist, rate = reference.at(min(t, duration))
            if t >= duration and state["stop"] is None:
                controller.request_stop(t)
                state["stop"] = t
            fault = m.fault
            if fault is not None and state["fault_t"] is None:
                state["fault_t"] = t
            limited = m.current_limited
            if any(limited):
                # Statusword bit 11: those drives' currents do not tell the force.
                controller.report_current_limit(limited)
            out = controller.update(
                t, legs, currents, rates, pos, rot, twist, rate, drive_fault=fault is not None
            )
            m.follow_supervisor(out["state"])
            if out["state"] == "fault" and m.state == "enabled":
                m.quick_stop()  # the supervisor's own fault: it holds, the drives stop
            ran = bool(out["ran"])
            nan3, nan6 = [math.nan] * 3, [math.nan] * 6
            lim = out["limited"]
            row = [t, *pos, *(out["position_measured"] if ran else nan3)]
            if sim is not None:
                sim_t, true = sim.sample()
                row += [sim_t, *true]
            # At a stop on the estimate, the one that tripped it (the sample did not run).
            est = out["wrench_est"] if ran else out.get("stop_wrench", nan6)
            row += list(est)
            row += list(out["wrench_gated"]) if ran else nan6
            row += [*legs, *out["leg_position_cmd"], *out["leg_velocity_cmd"]]
            row += [*out["leg_acceleration_cmd"], *rates, *currents]
            guarded = lim["position"] or lim["velocity"] or lim["acceleration"]
            row += [float(out.get("contact", False)), float(out.get("clamped", False))]
            row += [float(lim["rate"]), float(guarded), float(lim["emergency_brake"])]
            row += [float(ran), float(STATES.index(out["state"]))]
            stale = self.drives.stale_frames - state["stale"]
            state["stale"] = self.drives.stale_frames
            row += [float(sum(self.drives.answered)), float(stale)]
            row += list(rotation_to_vector(rot))
            row += list(rotation_to_vector(out["rotation_measured"])) if ran else nan3
            rows.append(row)
            eulers.append(np.asarray(rotation_to_euler_zxz(rot)))
            if out["commanding"]:
                return out["leg_position_cmd"], out["leg_velocity_cmd"]
            return None

        def done() -> bool:
            # A drive that does not answer is off by now (its own watchdog, or no power).
            answered = self.drives.answered
            powered = any(s in POWERED and answered[i] for i, s in enumerate(m.drive_states))
            t = rows[-1][0] if rows else 0.0
            finished = controller.state in ("stopped", "fault") or m.state == "fault"
            if finished and not powered and m.state in ("disabled", "fault"):
                if state["off"] is None:
                    state["off"] = t
                return bool(t - state["off"] >= linger)
            return False

        try:
            try:
                self.drives.run(duration + 30.0, on_cycle=cycle, until=done)
            except KeyboardInterrupt:
                # The operator's stop (Ctrl-C): the supervisor's controlled stop, then the
                # drives' quick stop, as at the end; a second Ctrl-C quick-stops at once.
                t = rows[-1][0] if rows else 0.0
                if state["stop"] is None:
                    controller.request_stop(t)
                    state["stop"] = t
                self.drives.run(5.0, on_cycle=cycle, until=done)
        finally:
            if m.state in ("enabled", "enabling"):
                m.quick_stop()
                self.drives.run(5.0, until=lambda: m.state != "quick_stopping")
        began = state["fault_t"] if state["fault_t"] is not None else state["stop"]
        stop_time = None
        if began is not None and state["off"] is not None:
            stop_time = float(state["off"] - began)
        data = np.array(rows, dtype=float).reshape(-1, len(cols))
        fault = m.fault
        if fault is not None and state["t0"] is not None:
            fault = (*fault[:3], float(fault[3] - state["bus0"]))  # since the first cycle
        return MachineLog(
            columns=cols,
            data=data,
            reference_euler=np.array(eulers).reshape(-1, 3),
            events=controller.events(),
            fault=fault,
            stop_time=stop_time,
        )

    def power_down(self, timeout: float = 5.0) -> bool:
        """Cycle until no drive that answers is powered: what every way out ends with.

        Enabled or enabling, the drives get their quick stop; in fault the master sends
        powered drives the quick stop and disable voltage once at rest (or after
        ``drives.quick_stop_timeout``); disabled, disable voltage. Before: a failed enable
        (a drive too slow, or one faulting on the way) left the other five in Operation
        enabled, the bus's last cycle being the one that latched the fault.

        Returns
        -------
        bool
            Whether every drive that answers is off (not powered).
        """
        if self.drives.master is None:
            return True
        m = self.master
        if m.state in ("enabled", "enabling"):
            m.quick_stop()

        def off() -> bool:
            answered = self.drives.answered
            return not any(s in POWERED and answered[i] for i, s in enumerate(m.drive_states))

        if not off() or m.state == "quick_stopping":
            self.drives.run(timeout, until=lambda: off() and m.state != "quick_stopping")
        return off()

    def close(self) -> None:
        """Power the drives down, stop them by NMT, leave the bus (simulated drives too)."""
        try:
            try:
                self.power_down()
            except Exception as exc:  # the bus itself failing: NMT stop is still tried
                print(f"warning   powering the drives down failed: {exc}", file=sys.stderr)
            self.drives.close()
        finally:
            sys.setswitchinterval(self._switch)
            if self.sim is not None:
                self.sim.close()

    def __enter__(self) -> MachineSession:
        """Return self."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close."""
        self.close()


def reference_of(scenario: Scenario, platform: Platform) -> ScenarioReference:
    """Return the scenario's reference as the core evaluates it (``ScenarioReference``)."""
    from stewart.scenario import describe_error

    try:
        return ScenarioReference(platform, scenario.to_json())
    except StewartError as exc:
        raise describe_error(scenario, exc) from None
