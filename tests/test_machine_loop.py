"""The supervised loop over CANopen (stewart.machine.session) against simulated CiA 402 drives.

Six simulated drives (``stewart.drives.sim``) on python-can's virtual bus, real SDO, PDO, NMT
and SYNC frames, at 100 Hz. No timing assertions: the figures compared are the platform's
motion in simulated time (the drives step one period per SYNC).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("canopen")
pytest.importorskip("can")

import stewart  # noqa: E402
from stewart.controller import load_controller  # noqa: E402
from stewart.machine import load_machine  # noqa: E402
from stewart.machine.session import MachineFault, MachineSession, reference_of  # noqa: E402
from stewart.scenario import Scenario, load_scenario  # noqa: E402
from stewart.simulate import run  # noqa: E402

_channels = itertools.count()

# Generous watchdogs: a shared CI machine may stall a cycle (the faults tested are injected).
MACHINE = """
platform = "reference"
period = 0.01
[bus]
interface = "virtual"
channel = "unused"
sdo_timeout = 5.0
[drives]
node_ids = [21, 22, 23, 24, 25, 26]
max_step = 0.006
max_missed_cycles = 3
watchdog_periods = 100
[supervisor]
watchdog_periods = 100
"""

# The push of the criterion. The online adaptation is off: at 100 Hz it may learn part
# of a push as friction, depending on the noise (the plain simulation's deviation then ranges
# 0.03-0.11 m over seeds 2-7; without it 0.187-0.194 m).
PUSH = """
description = "one 100 N push along X, at 100 Hz"
platform = "reference"
duration = 3.0
[controller]
period = 0.01
[plant]
seed = 2
[impedance]
mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
damping = [300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
stiffness = [500.0, 500.0, 500.0, 500.0, 500.0, 500.0]
[[wrench]]
start = 0.5
end = 2.5
value = [100.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[mismatch]
friction_scale = 1.05
[estimator.adaptation]
enabled = false
[supervisor]
watchdog_periods = 100
"""

# Up and down in z (0.13 m/s at t = 0.6 s), starting at rest at its lowest point.
MOVING = """
platform = "reference"
duration = 1.5
[controller]
period = 0.01
compliance = false
[reference]
z = { kind = "sine", offset = 1.6, amplitude = 0.1, frequency_hz = 0.25, phase = -1.5707963 }
[impedance]
mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
damping = [300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
stiffness = [500.0, 500.0, 500.0, 500.0, 500.0, 500.0]
[supervisor]
watchdog_periods = 100
contact_force_limit = 1.0e4  # position mode: the estimate is not what stops it here
"""


def files(tmp_path: Path, scenario: str) -> tuple[stewart.machine.Machine, Scenario]:
    (tmp_path / "machine.toml").write_text(MACHINE, encoding="utf-8")
    (tmp_path / "scenario.toml").write_text(scenario, encoding="utf-8")
    return load_machine(tmp_path / "machine.toml"), load_scenario(tmp_path / "scenario.toml")


def session(machine, scenario) -> MachineSession:
    return MachineSession(machine, sim=True, scenario=scenario, channel=f"loop-{next(_channels)}")


def test_a_push_yields_as_in_the_simulation_of_the_same_scenario(tmp_path: Path) -> None:
    machine, scenario = files(tmp_path, PUSH)
    with session(machine, scenario) as s:
        s.configure()
        s.enable()
        controller = load_controller(machine.controller_scenario(scenario), s.platform)
        log = s.follow(controller, reference_of(scenario, s.platform), 3.0)
    assert log.fault is None, log.fault
    causes = [cause for _, cause, _ in log.events]
    assert "stop_complete" in causes and "drive_fault" not in causes, log.events
    # The end of the push on the simulated drives' clock (the push follows it; a late cycle
    # on a loaded machine moves the wall clock, not it).
    t = log.column("sim_time_s")
    k = int(np.flatnonzero(t < 2.5 - 1e-9)[-1])
    assert abs(t[k] - 2.49) < 1e-6
    machine_dx = float(log.column("true_x_m")[k] - log.column("ref_x_m")[k])
    push = run(scenario).summary["pushes"][0]
    sim_dx = push["x_deviation_m"]
    held = sum(cause == "non_finite_input" for _, cause, _ in log.events)
    print(
        f"x at the end of the push: machine {machine_dx:.5f} m, simulation {sim_dx:.5f} m "
        f"({machine_dx / sim_dx - 1:+.2%}); samples held (a drive's TPDOs late): {held}"
    )
    assert sim_dx > 0.05
    assert abs(machine_dx - sim_dx) <= 0.02 * sim_dx
    # The measured pose (forward kinematics of the drives' positions) saw the same.
    assert abs(log.column("meas_x_m")[k] - log.column("true_x_m")[k]) < 1e-3
    assert log.stop_time is not None


@pytest.mark.parametrize(
    ("inject", "kind", "code"),
    [
        (lambda sim: sim.inject_fault(3, 0x2310), "drive_fault", 0x2310),
        (lambda sim: sim.inject_following_error(3, 2_000_000), "following_error", 0x8611),
        (lambda sim: sim.silence(3), "no_response", 0x8130),
    ],
    ids=["fault-bit", "following-error", "silent-node"],
)
def test_a_fault_in_one_drive_stops_the_platform_and_nothing_reenables(
    tmp_path: Path, inject, kind: str, code: int
) -> None:
    machine, scenario = files(tmp_path, MOVING)
    stop_time = float(scenario.get("supervisor.stop_time", 0.2))
    injected: list[float] = []
    positions: list[tuple[int, np.ndarray]] = []

    def on_cycle(t: float, s: MachineSession) -> None:
        assert s.sim is not None
        positions.append((len(positions), np.asarray(s.sim.position)))
        if t >= 0.6 and not injected:
            inject(s.sim)
            injected.append(len(positions))

    with session(machine, scenario) as s:
        s.configure()
        s.enable()
        controller = load_controller(machine.controller_scenario(scenario), s.platform)
        log = s.follow(controller, reference_of(scenario, s.platform), 5.0, on_cycle=on_cycle)
        assert log.fault is not None
        leg, got_kind, got_code, _ = log.fault
        assert (leg, got_kind, got_code) == (3, kind, code)
        causes = [cause for _, cause, _ in log.events]
        assert "drive_fault" in causes and controller.state == "fault", log.events
        # The platform was moving, and stopped within the supervisor's stop time: every drive
        # off and the platform below 1 cm/s (from 0.13 m/s), in simulated time (the drives
        # step one period per SYNC, so cycles count it).
        x = np.array([p for _, p in positions])
        speed = np.linalg.norm(np.diff(x, axis=0), axis=1) / machine.period
        k0 = injected[0]
        assert speed[k0 - 2] > 0.1
        moving = np.flatnonzero(speed[k0:] > 1e-2)
        stopped_after = (moving[-1] + 1 if moving.size else 0) * machine.period
        assert log.stop_time is not None
        print(
            f"{kind}: below 1 cm/s {stopped_after:.2f} s after the injection; drives off "
            f"{log.stop_time:.3f} s after the master found it"
        )
        assert stopped_after <= stop_time
        assert log.stop_time <= stop_time
        # Found within 0.1 s of simulated time (the controller's clock: the SYNCs).
        found = next(t for t, cause, _ in log.events if cause == "drive_fault")
        assert 0 < found - 0.6 < 0.1
        # Nothing re-enables by itself.
        s.drives.run(0.3)
        m = s.master
        assert m.state == "fault"
        assert not any(
            st in ("operation_enabled", "quick_stop_active") for st in s.sim.drive_states
        )
        with pytest.raises(stewart.StewartError):
            m.enable()
        with pytest.raises(MachineFault, match="reset first"):
            s.enable()
        # The operator's reset, the cause gone, leaves the drives disabled; enabling is a
        # further explicit step.
        s.sim.clear(3)
        assert s.fault_reset()
        assert m.state == "disabled" and m.fault is None
        s.drives.run(0.2)
        assert m.state == "disabled"
        assert all(st != "operation_enabled" for st in s.sim.drive_states)
        s.enable()
        assert m.state == "enabled"
        s.disable()
        assert m.state == "disabled"


def test_a_leg_outside_its_stroke_is_refused_before_enabling(tmp_path: Path) -> None:
    from stewart._core import Cia402Master

    machine, _ = files(tmp_path, PUSH)
    with MachineSession(machine, sim=True, channel=f"loop-{next(_channels)}") as s:
        s.configure()
        # The drives count from another zero than the machine file says: every leg reads
        # 1 m longer than it is, outside the 1.2-2.2 m stroke.
        s.drives.master = Cia402Master(s.platform, machine.period, offsets=[2.2] * 6)
        report = s.check()
        assert report.inside == [False] * 6
        with pytest.raises(MachineFault, match=r"outside the stroke.*not enabled"):
            s.enable()
        s.drives.run(0.1)
        assert s.sim is not None and s.sim.drive_states == ["switch_on_disabled"] * 6


def test_a_stalled_cycle_reaches_the_supervisor_as_a_drive_fault(tmp_path: Path) -> None:
    import dataclasses
    import time

    machine, scenario = files(tmp_path, MOVING)
    # The master's watchdog at 5 periods (the simulated drives' wait added: 8 periods, 80 ms).
    machine = dataclasses.replace(machine, master={**machine.master, "watchdog_periods": 5})
    stalled: list[float] = []

    def on_cycle(t: float, s: MachineSession) -> None:
        if t >= 0.5 and not stalled:
            stalled.append(t)
            time.sleep(0.3)  # the computer stalls: no SYNC for 30 periods

    with session(machine, scenario) as s:
        s.configure()
        s.enable()
        controller = load_controller(machine.controller_scenario(scenario), s.platform)
        log = s.follow(controller, reference_of(scenario, s.platform), 5.0, on_cycle=on_cycle)
        assert log.fault is not None and log.fault[:3] == (0, "missed_cycle", 0)
        assert controller.state == "fault"
        assert "drive_fault" in [cause for _, cause, _ in log.events]
        s.drives.run(0.2)
        assert s.master.state == "fault"
        assert s.sim is not None
        assert not any(st == "operation_enabled" for st in s.sim.drive_states)


def test_ctrl_c_is_the_supervisors_controlled_stop(tmp_path: Path) -> None:
    machine, scenario = files(tmp_path, MOVING)
    pressed: list[float] = []

    def on_cycle(t: float, s: MachineSession) -> None:
        if t >= 0.3 and not pressed:
            pressed.append(t)
            raise KeyboardInterrupt

    with session(machine, scenario) as s:
        s.configure()
        s.enable()
        controller = load_controller(machine.controller_scenario(scenario), s.platform)
        log = s.follow(controller, reference_of(scenario, s.platform), 5.0, on_cycle=on_cycle)
        causes = [cause for _, cause, _ in log.events]
        assert "stop_request" in causes and "stop_complete" in causes, log.events
        assert log.fault is None and s.master.state == "disabled"
        assert log.column("time_s")[-1] < 1.5


def test_regression_a_drive_at_its_current_limit_was_not_passed_to_the_supervisor(
    tmp_path: Path,
) -> None:
    # The simulated drives at 1 A, which the push needs more than: their statusword bit 11
    # (internal limit active) now reaches the supervisor through the master, as the plain
    # simulation tells it directly: `current_limit`, then `persistent_fault`. Before, the master
    # dropped bit 11 and the Python Controller had no report_current_limit.
    limited = PUSH.replace(
        "[plant]\nseed = 2\n", "[plant]\nseed = 2\n[plant.drive]\ncurrent_limit = 1.0\n"
    )
    assert limited != PUSH
    machine, scenario = files(tmp_path, limited)
    plain = [cause for _, cause, _ in run(scenario).events]
    assert plain[1] == "current_limit" and "persistent_fault" in plain, plain
    with session(machine, scenario) as s:
        s.configure()
        s.enable()
        controller = load_controller(machine.controller_scenario(scenario), s.platform)
        log = s.follow(controller, reference_of(scenario, s.platform), 3.0)
    causes = [cause for _, cause, _ in log.events]
    assert "current_limit" in causes and "persistent_fault" in causes, log.events
    assert causes.index("current_limit") < causes.index("persistent_fault")
