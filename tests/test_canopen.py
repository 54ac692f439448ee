"""The CANopen backend against six simulated CiA 402 nodes over python-can's virtual bus.

Real CANopen frames (SDO, PDO, NMT, SYNC) between two ``canopen.Network``s on one virtual
channel; no timing assertions (the virtual bus runs in real time on a shared machine).
"""

from __future__ import annotations

import itertools
import struct
from collections.abc import Iterator

import numpy as np
import pytest

import stewart

pytest.importorskip("canopen")
pytest.importorskip("can")

from stewart._core import Cia402Master  # noqa: E402
from stewart.drives.canopen import CanopenDrives  # noqa: E402
from stewart.drives.sim import SimulatedCanopenDrives  # noqa: E402

PERIOD = 0.005  # 200 Hz
NODES = (11, 12, 13, 14, 15, 16)
_channels = itertools.count()


@pytest.fixture
def bus(platform: stewart.Platform) -> Iterator[tuple[SimulatedCanopenDrives, CanopenDrives]]:
    channel = f"stewart-test-{next(_channels)}"
    sim = SimulatedCanopenDrives(platform, PERIOD, NODES, channel=channel, seed=3)
    # Generous watchdog and SDO timeout: a shared CI machine may stall a cycle. The simulated
    # drives step on a thread of this process: wait up to 3 periods for their answers, as
    # `[sim] receive_window` does (an answer later than its cycle is stale, not used).
    master = CanopenDrives(
        platform,
        NODES,
        PERIOD,
        interface="virtual",
        channel=channel,
        sdo_timeout=5.0,
        receive_window=3.0,
        watchdog_periods=40,
        max_missed_cycles=5,
    )
    try:
        yield sim, master
    finally:
        master.close()
        sim.close()


def enable(drives: CanopenDrives) -> None:
    m = drives.master
    assert m is not None
    m.enable()
    assert drives.run(10.0, until=lambda: m.state in ("enabled", "fault")), m.drive_states
    assert m.state == "enabled", m.fault


def enabled(
    bus: tuple[SimulatedCanopenDrives, CanopenDrives],
) -> tuple[SimulatedCanopenDrives, CanopenDrives, Cia402Master]:
    """Configure the drives, walk them to Operation enabled; return them and the master."""
    sim, drives = bus
    drives.configure()
    assert drives.master is not None
    enable(drives)
    return sim, drives, drives.master


def test_configures_six_nodes_by_sdo_and_reads_their_identity(bus) -> None:
    sim, drives = bus
    idents = drives.configure()
    assert [i.node_id for i in idents] == list(NODES)
    for i in idents:
        assert i.product_code == 0x53544557 and i.revision == 0x00010000
        assert i.device_type & 0xFFFF == 402 and i.supported_modes & 0x80
        assert i.rated_current_a == 10.0
    # The nodes now hold the core's images split over 8-byte PDOs (the EDS ships only the
    # controlword in RPDO1 and the statusword in TPDO1).
    node = sim.nodes[2]
    u32 = lambda i, s: struct.unpack("<I", node.get_data(i, s))[0]  # noqa: E731
    assert [u32(0x1600, s) for s in (1, 2)] == [0x60400010, 0x607A0020]
    assert [u32(0x1601, s) for s in (1, 2)] == [0x60B10020, 0x60600008]
    assert [u32(0x1A00, s) for s in (1, 2, 3)] == [0x60410010, 0x60610008, 0x60640020]
    assert [u32(0x1A01, s) for s in (1, 2, 3)] == [0x606C0020, 0x60780010, 0x60770010]
    assert [u32(0x1A02, s) for s in (1, 2)] == [0x60F40020, 0x603F0010]
    assert u32(0x1800, 1) == 0x180 + NODES[2] and u32(0x1803, 1) & 1 << 31
    assert node.get_data(0x6060, 0) == b"\x08"
    drives.run(0.05)  # the NMT start frame is on its way
    assert all(n.nmt.state == "OPERATIONAL" for n in sim.nodes)


def test_enables_at_the_measured_positions_and_holds_without_a_jump(bus) -> None:
    sim, drives = bus
    drives.configure()
    m = drives.master
    assert m is not None
    lengths: list[np.ndarray] = []
    drives.run(0.1, on_cycle=lambda t, meas: lengths.append(meas[0]))
    before = np.nanmedian(np.array(lengths), axis=0)
    assert np.all(np.isfinite(before))
    enable(drives)
    assert sim.drive_states == ["operation_enabled"] * 6
    # Enabling commanded no jump: every target is at the measured position.
    assert np.max(np.abs(m.targets - before)) < 1e-6
    held: list[np.ndarray] = []
    drives.run(0.5, on_cycle=lambda t, meas: held.append(meas[0]))
    assert m.state == "enabled" and m.fault is None
    h = np.array(held)
    assert len(h) > 20
    assert np.nanmax(np.abs(h - before)) < 1e-5  # 10 um: the servo's standstill


def test_regression_a_full_garbage_collection_stalled_the_cycle_past_the_watchdog(bus) -> None:
    # `stewart machine record` at 200 Hz faulted with missed_cycle about 7.6 s in, every run at
    # the same cycle: Python's full collections come at fixed counts of allocations. The
    # cycle runs with the collector off, and gives it back as it found it.
    import gc

    _, drives = bus
    drives.configure()
    seen: list[bool] = []
    assert gc.isenabled()
    drives.run(0.05, on_cycle=lambda t, meas: seen.append(gc.isenabled()))
    assert seen and not any(seen)
    assert gc.isenabled()
    gc.disable()
    try:
        drives.run(0.02)
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_a_drive_fault_reaches_the_master_and_nothing_reenables_until_reset(bus) -> None:
    sim, drives, m = enabled(bus)
    sim.inject_fault(3, 0x2310)
    assert drives.run(5.0, until=lambda: m.fault is not None)
    leg, kind, code, _ = m.fault
    assert (leg, kind, code) == (3, "drive_fault", 0x2310)

    # The others quick-stop and end disabled; nothing re-enables by itself.
    def others_off() -> bool:
        states = sim.drive_states
        return all(s == "switch_on_disabled" for i, s in enumerate(states) if i != 2)

    assert drives.run(5.0, until=others_off)
    drives.run(0.3)
    states = sim.drive_states
    assert states[2] == "fault"
    assert all(s == "switch_on_disabled" for i, s in enumerate(states) if i != 2), states
    assert m.state == "fault"
    with pytest.raises(stewart.StewartError):
        m.enable()
    # The cause gone, the operator's reset leaves the drives disabled, then enable works.
    sim.clear(3)
    m.fault_reset()
    assert drives.run(5.0, until=lambda: m.state == "disabled")
    assert m.fault is None
    drives.run(0.1)
    assert m.state == "disabled"
    assert all(s != "operation_enabled" for s in sim.drive_states)
    enable(drives)


def test_the_simulated_drives_answer_each_sync_at_once_not_on_a_thread_of_their_own(
    bus,
) -> None:
    # Issue 12: the simulated drives answered on a receiving thread of their own, which a
    # loaded computer left waiting for periods. A real drive answers within its cycle: here
    # the answers are on the bus before sending the SYNC returns, stamped with its time.
    import can

    sim, drives = bus
    drives.configure()
    drives.run(0.05)
    probe = can.Bus(interface="virtual", channel=sim.network.bus.channel_id)
    try:
        drives.network.sync.transmit()
        frames = []
        while (msg := probe.recv(timeout=0)) is not None:
            frames.append(msg)
    finally:
        probe.shutdown()
    # (A third end on the channel may get the SYNC after the answers: the virtual bus hands
    # it over to the drives before it reaches the ends after them; the master is not one.)
    tpdos = sorted(f.arbitration_id for f in frames if f.arbitration_id != 0x80)
    assert tpdos == sorted(cob + n for n in NODES for cob in (0x180, 0x280, 0x380))
    (sync,) = (f for f in frames if f.arbitration_id == 0x80)
    assert all(f.timestamp == sync.timestamp for f in frames)


def test_recording_under_load_marks_or_avoids_stale_pdos(bus) -> None:
    # Issue 12: on a loaded computer the simulated drives' thread answered a SYNC only after
    # the master had sent the next one; the master took those answers as the next SYNC's, so
    # a sample held the data of one period earlier at the later time (identify failed on the
    # recording). Here two drives answer three SYNCs each one SYNC late, on purpose, while
    # the legs ramp: every sample the master reads must be its SYNC's, the late ones missing.
    sim, drives, m = enabled(bus)
    start = np.asarray(m.targets)
    step = 2e-5  # m per cycle: 4 mm/s
    samples: list[tuple[int, np.ndarray]] = []

    def on_cycle(t: float, meas: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
        k = len(samples)
        samples.append((drives.sampled_sync[0], meas[0]))
        if k == 40:
            sim.delay(2, 3)
            sim.delay(5, 3)
        return start + step * (k + 1), np.full(6, step / PERIOD)

    assert drives.run(10.0, on_cycle=on_cycle, until=lambda: len(samples) >= 80)
    assert m.fault is None, m.fault
    syncs = np.array([n for n, _ in samples[20:]])
    legs = np.array([x for _, x in samples[20:]])
    assert np.all(np.diff(syncs) == 1)
    for i in range(6):
        fresh = np.flatnonzero(np.isfinite(legs[:, i]))
        # Between any two samples the leg moved one step per SYNC: no sample is an older
        # SYNC's data at a later SYNC's number.
        per_sync = np.diff(legs[fresh, i]) / np.diff(syncs[fresh])
        assert np.allclose(per_sync, step, rtol=0.2), (i + 1, per_sync / step)
        if i in (1, 4):
            assert len(fresh) <= len(syncs) - 3, i + 1  # the late answers were not used
    assert drives.stale_frames >= 2 * 3 * 3  # two drives, three SYNCs, three TPDOs each


def test_without_the_extra_the_import_says_what_to_install(monkeypatch) -> None:
    import importlib
    import sys

    monkeypatch.setitem(sys.modules, "canopen", None)
    monkeypatch.delitem(sys.modules, "stewart.drives.canopen", raising=False)
    from stewart.extras import MissingDependencyError

    with pytest.raises(MissingDependencyError, match=r"stewart\[canopen\]"):
        importlib.import_module("stewart.drives.canopen")


def test_regression_no_node_answering_raised_attribute_error():
    # Second hostile pass: python-canopen 2.x has no `SdoError`; a node that did not answer
    # raised AttributeError instead of CanopenError, and a bad interface a raw python-can error.
    from stewart.drives.canopen import CanopenDrives, CanopenError

    platform = stewart.load_platform("reference")
    with (
        CanopenDrives(
            platform, range(1, 7), 0.005, interface="virtual", channel="nobody", sdo_timeout=0.2
        ) as drives,
        pytest.raises(CanopenError, match="node 1"),
    ):
        drives.configure()
    with pytest.raises(CanopenError, match="cannot open the CAN bus"):
        CanopenDrives(platform, range(1, 7), 0.005, interface="nonexistent", channel="x")


def test_regression_bad_constructor_arguments_were_accepted_or_hung():
    # Second hostile pass: sdo_timeout=nan hung, node ids of 6.7 were truncated to 6, and
    # platform=None / period=0 failed only later.
    from stewart.drives.canopen import CanopenDrives

    platform = stewart.load_platform("reference")
    kw = {"interface": "virtual", "channel": "args"}
    with pytest.raises(stewart.ArgumentTypeError, match="node_ids"):
        CanopenDrives(platform, [1, 2, 3, 4, 5, 6.7], 0.005, **kw)
    with pytest.raises(stewart.ArgumentTypeError, match="node_ids"):
        CanopenDrives(platform, "abcdef", 0.005, **kw)
    with pytest.raises(stewart.ArgumentTypeError, match="platform"):
        CanopenDrives(None, range(1, 7), 0.005, **kw)
    for bad in ({"period": 0.0}, {"sdo_timeout": float("nan")}):
        args = {"period": 0.005, **bad}
        with pytest.raises(stewart.InputError):
            CanopenDrives(platform, range(1, 7), args.pop("period"), **args, **kw)
