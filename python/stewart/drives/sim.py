"""Six simulated CiA 402 drives as CANopen nodes (``canopen.LocalNode``) on a bus.

Node ``node_ids[i]`` is drive ``i + 1`` of the core's ``SimulatedCia402Drives`` (leg ``i + 1``
of a simulated platform). Each node's object dictionary is the shipped EDS
(``stewart-sim-drive.eds``); it answers SDO from it, takes the PDO mapping written there when
it is started by NMT, and on each SYNC steps the simulated drives with the RPDOs received
since the last SYNC and sends its TPDOs (transmission type 1) from the values they report.
Given a scenario, the plant is the scenario's machine, pushed by its walls and, from
:meth:`SimulatedCanopenDrives.start_scenario` on, by its wrench profile (the scenario's clock
advances one period per SYNC). Faults are injected through the methods here, which wait for
the SYNC under way (the drives step in the thread that sends the SYNC, or on the bus's
receiving thread).

A real drive answers each SYNC within its cycle, whatever the master's computer does. On the
``virtual`` bus these drives connect themselves, they do too: what they receive is handled at
once in the sender's thread (the master's), not on a receiving thread of their own that a
loaded computer may leave waiting for several periods (their answers then came after the
master's next SYNC). Each TPDO carries the time of the SYNC it answers, so that an answer the
master handles late is seen as what it is, an answer to an earlier SYNC (``CanopenDrives``
drops it as stale). :meth:`SimulatedCanopenDrives.delay` makes a drive answer late on purpose.
"""

from __future__ import annotations

import math
import queue
import struct
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from stewart._core import Cia402Master, InputError, Platform, SimulatedCia402Drives
from stewart.extras import require

canopen: Any = require("canopen", "canopen")
can: Any = require("can", "canopen")
virtual: Any = require("can.interfaces.virtual", "canopen")

#: The simulated drive's object dictionary (CiA 306).
EDS_PATH = Path(__file__).with_name("stewart-sim-drive.eds")
#: COB-ID bit 31: the PDO does not exist (is off).
PDO_OFF = 1 << 31

Entry = tuple[int, int, int]


class _StampingNetwork(canopen.Network):  # type: ignore[misc]
    """A network whose frames carry a given timestamp (on a bus that keeps them).

    Each frame is stamped with ``timestamp``, else the wall clock when it is sent (what a bus
    that stamps its frames itself would give).
    """

    def send_message(
        self, can_id: int, data: bytes, remote: bool = False, timestamp: float | None = None
    ) -> None:
        """Send a frame stamped ``timestamp`` (s since the epoch; default: now)."""
        if not self.bus:
            raise RuntimeError("Not connected to CAN bus")
        msg = can.Message(
            is_extended_id=can_id > 0x7FF,
            arbitration_id=can_id,
            data=data,
            is_remote_frame=remote,
            timestamp=time.time() if timestamp is None else timestamp,
        )
        with self.send_lock:
            self.bus.send(msg)
        self.check()


class _Inbox:
    """Where a virtual bus puts the frames for this end: each is handled on arrival.

    In the sender's thread, as a network's listener would on its receiving thread.
    """

    def __init__(self, network: Any) -> None:
        self._listener = canopen.network.MessageListener(network)

    def put(self, msg: Any, block: bool = True, timeout: float | None = None) -> None:
        self._listener.on_message_received(msg)

    def get(self, block: bool = True, timeout: float | None = None) -> Any:
        raise queue.Empty  # nothing is left to receive: every frame was handled on arrival


def _answering_bus(channel: str, network: Any) -> Any:
    """Return a python-can ``virtual`` bus whose frames ``network`` handles on arrival.

    No receiving thread: each frame is handled in its sender's thread. The frames sent on it
    keep their timestamps.
    """
    bus = virtual.VirtualBus(channel=channel, preserve_timestamps=True)
    inbox = _Inbox(network)
    with virtual.channels_lock:
        bus.channel[bus.channel.index(bus.queue)] = inbox
        bus.queue = inbox  # what shutdown() removes from the channel
    return bus


def _load(node: Any, index: int, sub: int) -> bytes:
    """Return a value of the node's dictionary: its store, else the EDS default."""
    try:
        value: bytes = node.data_store[index][sub]
    except KeyError:
        value = node.get_data(index, sub)
    return value


def _store(node: Any, index: int, sub: int, data: bytes) -> None:
    """Store a value in the node's dictionary, where SDO reads it.

    ``set_data`` minus its checks, on the cycle's path: the values are the core's images', of
    the mapped sizes.
    """
    node.data_store.setdefault(index, {})[sub] = data


def _u32(data: bytes) -> int:
    value: int = struct.unpack("<I", data)[0]
    return value


class SimulatedCanopenDrives:
    """Six simulated CiA 402 drives answering on a CANopen bus.

    Parameters
    ----------
    platform : stewart.Platform
        The simulated platform (at home, at rest).
    period : float
        The cycle, s: the time the plant advances at each SYNC.
    node_ids : sequence of int, optional
        The six nodes, leg 1 first.
    network : canopen.Network, optional
        A connected network; otherwise one is connected with ``interface`` and ``channel``.
    interface, channel : str, optional
        python-can's bus (default: the ``virtual`` interface, channel ``"stewart"``). On a
        ``virtual`` bus this connects, the drives answer each frame in its sender's thread
        and each TPDO carries the time of the SYNC it answers.
    **drives : Any
        ``SimulatedCia402Drives``'s settings (``seed``, ``step``, ``rated_current``,
        ``offsets``, ``scenario``: a scenario's JSON, ``plant_platform``: the machine's own
        platform if the scenario names one in ``plant.platform``); ``rated_current`` is also
        written to 0x6075.
    """

    def __init__(
        self,
        platform: Platform,
        period: float,
        node_ids: Sequence[int] = (1, 2, 3, 4, 5, 6),
        *,
        network: Any = None,
        interface: str = "virtual",
        channel: str = "stewart",
        **drives: Any,
    ) -> None:
        self.drives = SimulatedCia402Drives(platform, period, **drives)
        self.period = float(period)
        self._scenario_time: float | None = None
        self._own = network is None
        #: Whether the TPDOs carry the time of the SYNC they answer.
        self.stamps_answers = network is None and interface == "virtual"
        if network is None:
            if self.stamps_answers:
                # Not connected: no receiving thread, the bus hands each frame over on arrival.
                network = _StampingNetwork()
                network.bus = _answering_bus(channel, network)
            else:
                network = canopen.Network()
                network.connect(interface=interface, channel=channel)
        self.network = network
        self.node_ids = [int(n) for n in node_ids]
        self.nodes: list[Any] = []
        rated = drives.get("rated_current")
        for n in self.node_ids:
            node = canopen.LocalNode(n, str(EDS_PATH))
            network.add_node(node)
            if rated is not None:
                node.set_data(0x6075, 0, struct.pack("<I", round(rated * 1000)))
            node.nmt.send_command(0x80)  # boot done: pre-operational
            self.nodes.append(node)
        self._rx_mapping = Cia402Master.rx_mapping()
        self._tx_mapping = Cia402Master.tx_mapping()
        self._lock = threading.Lock()
        self._fresh = [False] * 6
        self._rpdos: list[list[tuple[int, Callable[[int, bytes, float], None]]]] = [
            [] for _ in self.node_ids
        ]
        self._tpdos: list[list[tuple[int, int, list[Entry]]]] = [[] for _ in self.node_ids]
        self._syncs = 0
        # Per drive: SYNCs still to answer late, and the frames held for the next SYNC.
        self._late = [0] * len(self.node_ids)
        self._held: list[list[tuple[int, bytes, float]]] = [[] for _ in self.node_ids]
        network.subscribe(0, self._on_nmt)
        network.subscribe(0x80, self._on_sync)

    def _operational(self, k: int) -> bool:
        state: str = self.nodes[k].nmt.state
        return state == "OPERATIONAL"

    def _mapped(self, k: int, mapping: int) -> list[Entry]:
        node = self.nodes[k]
        count = node.get_data(mapping, 0)[0]
        out = []
        for s in range(1, count + 1):
            m = _u32(node.get_data(mapping, s))
            out.append((m >> 16, (m >> 8) & 0xFF, m & 0xFF))
        return out

    def _on_nmt(self, can_id: int, data: bytes, timestamp: float) -> None:
        # The LocalNode's own handler (subscribed first) has changed its state already.
        if len(data) < 2:
            return
        for k, n in enumerate(self.node_ids):
            if data[1] in (0, n):
                self._take_pdo_config(k)

    def _take_pdo_config(self, k: int) -> None:
        node = self.nodes[k]
        for cob_id, cb in self._rpdos[k]:
            self.network.unsubscribe(cob_id, cb)
        self._rpdos[k] = []
        self._tpdos[k] = []
        if not self._operational(k):
            return
        for p in range(4):
            cob = _u32(node.get_data(0x1400 + p, 1))
            if not cob & PDO_OFF:
                cb = self._on_rpdo(k, self._mapped(k, 0x1600 + p))
                self.network.subscribe(cob & 0x7FF, cb)
                self._rpdos[k].append((cob & 0x7FF, cb))
            cob = _u32(node.get_data(0x1800 + p, 1))
            kind = node.get_data(0x1800 + p, 2)[0]
            if not cob & PDO_OFF and 1 <= kind <= 240:
                self._tpdos[k].append((cob & 0x7FF, kind, self._mapped(k, 0x1A00 + p)))

    def _on_rpdo(self, k: int, entries: list[Entry]) -> Callable[[int, bytes, float], None]:
        node = self.nodes[k]

        def on_frame(can_id: int, data: bytes, timestamp: float) -> None:
            if not self._operational(k):
                return
            at = 0
            with self._lock:
                for index, sub, bits in entries:
                    _store(node, index, sub, bytes(data[at : at + bits // 8]))
                    at += bits // 8
                self._fresh[k] = True

        return on_frame

    def _on_sync(self, can_id: int, data: bytes, timestamp: float) -> None:
        with self._lock:
            rx: list[bytes | None] = []
            for k, node in enumerate(self.nodes):
                fresh = self._fresh[k] and self._operational(k)
                rx.append(
                    b"".join(_load(node, i, s) for i, s, _ in self._rx_mapping) if fresh else None
                )
                self._fresh[k] = False
            tx = self.drives.step(rx, self._scenario_time)
            if self._scenario_time is not None:
                self._scenario_time += self.period
            self._syncs += 1
            # A late drive's answers to the last SYNC go out first, now, after this one.
            frames = [f for held in self._held for f in held]
            for k, node in enumerate(self.nodes):
                self._held[k] = []
                image = tx[k]
                if image is None or not self._operational(k):
                    continue
                at = 0
                for index, sub, bits in self._tx_mapping:
                    _store(node, index, sub, image[at : at + bits // 8])
                    at += bits // 8
                answers = [
                    (cob_id, b"".join(_load(node, i, s) for i, s, _ in entries), timestamp)
                    for cob_id, kind, entries in self._tpdos[k]
                    if self._syncs % kind == 0
                ]
                if self._late[k] > 0:
                    self._late[k] -= 1
                    self._held[k] = answers
                else:
                    frames += answers
        for cob_id, payload, stamp in frames:
            if self.stamps_answers:
                self.network.send_message(cob_id, payload, timestamp=stamp)
            else:
                self.network.send_message(cob_id, payload)

    def start_scenario(self, time: float = 0.0) -> None:
        """Start the scenario's clock: the next SYNC is at ``time`` s of its wrench profile."""
        with self._lock:
            self._scenario_time = float(time)

    def inject_fault(self, leg: int, error_code: int) -> None:
        """Drive ``leg`` (1-6) faults with the 0x603F ``error_code`` until :meth:`clear`."""
        with self._lock:
            self.drives.inject_fault(leg, error_code)

    def inject_following_error(self, leg: int, counts: int) -> None:
        """Drive ``leg`` (1-6) reports ``counts`` more following error 0x60F4 (counts)."""
        with self._lock:
            self.drives.inject_following_error(leg, counts)

    def silence(self, leg: int) -> None:
        """Drive ``leg`` (1-6) stops answering (no TPDO) and ignores its RPDOs."""
        with self._lock:
            self.drives.silence(leg)

    def delay(self, leg: int, cycles: int = 1) -> None:
        """Drive ``leg`` (1-6) answers each of the next ``cycles`` SYNCs one SYNC late.

        Its TPDOs answering SYNC ``n`` go out just after SYNC ``n + 1`` came (before that
        one's answers), stamped with SYNC ``n``'s time: what the master sees when the drives'
        thread falls behind (as on a loaded computer). The drive itself steps on time.
        """
        if not (isinstance(cycles, int) and not isinstance(cycles, bool) and cycles >= 0):
            raise InputError(f"`cycles` must be an integer >= 0, got {cycles!r}")
        with self._lock:
            self._late[self._leg(leg)] = cycles

    def _leg(self, leg: int) -> int:
        if not (isinstance(leg, int) and 1 <= leg <= len(self.node_ids)):
            raise InputError(f"`leg` must be 1-{len(self.node_ids)}, got {leg!r}")
        return leg - 1

    def clear(self, leg: int) -> None:
        """Remove drive ``leg``'s injected fault (a latched Fault stays until reset)."""
        with self._lock:
            self.drives.clear(leg)

    def sample(self) -> tuple[float, Any]:
        """Return the scenario's clock and the platform's true position, (3,) m, at once.

        The clock (s) is the next SYNC's (NaN before :meth:`start_scenario`): the plant has
        advanced to it.
        """
        with self._lock:
            t = math.nan if self._scenario_time is None else self._scenario_time
            return t, self.drives.position

    @property
    def position(self) -> Any:
        """The simulated platform's true position, (3,) m (base frame)."""
        with self._lock:
            return self.drives.position

    @property
    def drive_states(self) -> list[str]:
        """Each simulated drive's CiA 402 state, snake_case."""
        with self._lock:
            return self.drives.drive_states

    @property
    def error_codes(self) -> list[int]:
        """Each simulated drive's error code 0x603F."""
        with self._lock:
            return self.drives.error_codes

    def close(self) -> None:
        """Unsubscribe, and disconnect a network this opened."""
        self.network.unsubscribe(0, self._on_nmt)
        self.network.unsubscribe(0x80, self._on_sync)
        for k in range(6):
            for cob_id, cb in self._rpdos[k]:
                self.network.unsubscribe(cob_id, cb)
        for node in self.nodes:
            del self.network[node.id]
        if self._own:
            self.network.disconnect()

    def __enter__(self) -> SimulatedCanopenDrives:
        """Return self."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close."""
        self.close()
