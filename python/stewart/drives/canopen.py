"""Six CiA 402 servo drives over CANopen, the drive layer being the core's ``Cia402Master``.

The bus is configured as in python-can (``interface``, ``channel``, ``bitrate``), or given as an
already connected ``canopen.Network``. :meth:`CanopenDrives.configure` reads each node's identity
(0x1018), device type (0x1000), supported modes (0x6502) and rated current (0x6075) by SDO,
maps the core's process images onto PDOs of at most 8 bytes (RPDOs: controlword, target
position, velocity offset, mode; TPDOs: statusword, mode display, position, velocity, current,
torque, following error, error code), sets cyclic synchronous position mode (0x6060 = 8) and
starts the nodes by NMT. A cycle is :meth:`CanopenDrives.receive` (the TPDOs that answered the
last SYNC, checked by the core), the controller, then :meth:`CanopenDrives.send` (the RPDOs,
then SYNC). Python only moves bytes: the state machine, the units and the checks are the core's.
"""

from __future__ import annotations

import gc
import math
import struct
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from stewart._core import ArgumentTypeError, Cia402Master, InputError, Platform, StewartError
from stewart.extras import require

canopen: Any = require("canopen", "canopen")
can: Any = require("can", "canopen")

#: Bytes a CAN frame (one PDO) carries.
PDO_BYTES = 8
#: python-can buses that stamp received frames with the host's wall clock (``time.time()``).
WALL_CLOCK_BUSES = ("SocketcanBus", "VirtualBus")
#: The default COB-IDs (CiA 301 predefined connection set) of RPDO1-4 and TPDO1-4, without
#: the node id.
RPDO_COB_IDS = (0x200, 0x300, 0x400, 0x500)
TPDO_COB_IDS = (0x180, 0x280, 0x380, 0x480)
#: Transmission type: synchronous, every SYNC (TPDO); actuated at the next SYNC (RPDO).
SYNCHRONOUS = 1
#: 0x1000 device type, low 16 bits: the device profile (402).
PROFILE_402 = 402
#: 0x6502 bit 7: cyclic synchronous position mode supported.
CSP_SUPPORTED = 1 << 7

Entry = tuple[int, int, int]
Vector = npt.NDArray[np.float64]


class CanopenError(StewartError):
    """A CANopen node refused or did not answer what the backend needs (names the node)."""


# python-canopen raises SdoAbortedError for an SDO refused, SdoCommunicationError for one not
# answered (2.x has no common base): both are caught where an SDO is sent.

#: SDO abort codes of an object or subindex the drive does not have (CiA 301).
_NO_OBJECT = frozenset({0x06020000, 0x06090011})


@dataclass(frozen=True)
class Identity:
    """A node's identity object 0x1018 and what else the backend read from it by SDO."""

    node_id: int
    vendor_id: int
    product_code: int | None
    """0x1018:02, None when the drive has none (CiA 301: only the vendor id is mandatory)."""
    revision: int | None
    """0x1018:03, or None."""
    serial: int | None
    """0x1018:04, or None."""
    device_type: int
    supported_modes: int
    rated_current_a: float
    """0x6075 (A), or the machine file's ``drives.rated_current`` when given (then not read)."""


def split(mapping: Sequence[Entry], limit: int = PDO_BYTES) -> list[list[Entry]]:
    """Split an image's mapping, in order, over PDOs of at most ``limit`` bytes.

    Parameters
    ----------
    mapping : sequence of (int, int, int)
        ``(index, subindex, bits)`` in the image's byte order.
    limit : int, optional
        Bytes per PDO.

    Returns
    -------
    list of list of (int, int, int)
        The entries of each PDO; their bytes concatenated are the image.
    """
    pdos: list[list[Entry]] = [[]]
    used = 0
    for entry in mapping:
        size = entry[2] // 8
        if used + size > limit:
            pdos.append([])
            used = 0
        pdos[-1].append(entry)
        used += size
    return pdos


def _size(entries: Sequence[Entry]) -> int:
    return sum(e[2] // 8 for e in entries)


class CanopenDrives:
    """Six CiA 402 drives on a CANopen bus, leg ``i`` on ``node_ids[i]``.

    Parameters
    ----------
    platform : stewart.Platform
        The platform (its encoder and screw give the drives' units).
    node_ids : sequence of int
        The six node ids (1-127), leg 1 first.
    period : float
        The cycle, s (the SYNC period).
    network : canopen.Network, optional
        An already connected network; otherwise one is connected with ``interface``,
        ``channel`` and ``bitrate`` as python-can takes them (and disconnected by
        :meth:`close`).
    interface, channel : str, optional
        python-can's bus settings (e.g. ``"socketcan"``, ``"can0"``; ``"virtual"`` for tests).
    bitrate : int, optional
        Bit rate, bit/s.
    sdo_timeout : float, optional
        Seconds to wait for each SDO answer.
    receive_window : float, optional
        In :meth:`run`, the fraction of the period after each SYNC within which the TPDOs
        answering it must come (they are taken as soon as all have); what comes later is
        missing this cycle. Above 1 a cycle waits for late answers past the next SYNC's time
        (it lasts longer than the period): for simulated drives, which step one period per
        SYNC whatever the wall clock does.
    wall_clock_stamps : bool, optional
        Whether the bus stamps received frames with the host's wall clock (``time.time()``),
        as python-can's ``socketcan`` and ``virtual`` interfaces do. Then a TPDO received
        before the SYNC of the cycle was sent answers an earlier SYNC and is stale, however
        late it is handled: it is not used, and counted in :attr:`stale_frames`. Default:
        true for those two interfaces; on others a frame counts as this cycle's when it is
        handled after its SYNC was sent.
    **master : float or int or sequence of float
        ``Cia402Master``'s settings (``offsets``, ``following_error_limit``,
        ``max_missed_cycles``, ``enable_timeout``, ``max_step``, ``watchdog_periods``,
        ``standstill_velocity``, ``quick_stop_timeout``, ``rated_current`` to override
        0x6075).
    """

    def __init__(
        self,
        platform: Platform,
        node_ids: Sequence[int],
        period: float,
        *,
        network: Any = None,
        interface: str | None = None,
        channel: str | None = None,
        bitrate: int | None = None,
        sdo_timeout: float = 1.0,
        receive_window: float = 0.7,
        wall_clock_stamps: bool | None = None,
        **master: Any,
    ) -> None:
        given = list(node_ids) if not isinstance(node_ids, (str, bytes)) else [node_ids]
        if not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) for n in given):
            raise ArgumentTypeError(f"`node_ids` must be six integers, got {given!r}")
        ids = [int(n) for n in given]
        if len(ids) != 6 or len(set(ids)) != 6 or not all(1 <= n <= 127 for n in ids):
            raise CanopenError(f"need six distinct node ids in 1-127, got {given}")
        if not (isinstance(platform, Platform)):
            raise ArgumentTypeError(f"`platform` must be a Platform, got {type(platform).__name__}")
        for name, value in (("period", period), ("sdo_timeout", sdo_timeout)):
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise InputError(f"`{name}` must be a finite number > 0 s, got {value!r}")
        if not (isinstance(receive_window, (int, float)) and 0 < receive_window <= 10):
            raise InputError(f"`receive_window` must be in (0, 10] periods, got {receive_window!r}")
        self.receive_window = float(receive_window)
        self.platform = platform
        self.node_ids = ids
        self.period = float(period)
        self._settings = master
        self._own = network is None
        if network is None:
            bus = {"interface": interface, "channel": channel, "bitrate": bitrate}
            network = canopen.Network()
            try:
                network.connect(**{k: v for k, v in bus.items() if v is not None})
            except (OSError, ValueError, can.CanError) as exc:
                raise CanopenError(f"cannot open the CAN bus {bus}: {exc}") from None
        self.network = network
        if wall_clock_stamps is None:
            wall_clock_stamps = type(network.bus).__name__ in WALL_CLOCK_BUSES
        self.wall_clock_stamps = bool(wall_clock_stamps)
        self.nodes = []
        for n in ids:
            node = canopen.RemoteNode(n, canopen.ObjectDictionary())
            node.sdo.RESPONSE_TIMEOUT = sdo_timeout
            network.add_node(node)
            self.nodes.append(node)
        self.master: Cia402Master | None = None
        self.identities: list[Identity] = []
        self._rx_pdos = split(Cia402Master.rx_mapping())
        self._tx_pdos = split(Cia402Master.tx_mapping())
        if len(self._rx_pdos) > len(RPDO_COB_IDS) or len(self._tx_pdos) > len(TPDO_COB_IDS):
            raise CanopenError("the process images need more than four PDOs per direction")
        self._lock = threading.Condition()
        self._frames: list[list[bytes | None]] = [[None] * len(self._tx_pdos) for _ in ids]
        # This cycle, per drive and TPDO: frames taken, and whether a stale one (stamped
        # before the SYNC) came; and per drive whether its answer was missing last cycle.
        self._counts = [[0] * len(self._tx_pdos) for _ in ids]
        self._stale_seen = [[False] * len(self._tx_pdos) for _ in ids]
        self._suspect = [False] * len(ids)
        #: TPDO frames dropped because their length is not the mapping's, per leg: (TPDO
        #: number 1-4, bytes received, bytes mapped) of the last one.
        self.wrong_length: dict[int, tuple[int, int, int]] = {}
        self._subscribed: list[tuple[int, Callable[[int, bytes, float], None]]] = []
        self._start = 0.0
        self._last_sync = 0.0
        self._sync_stamp = -math.inf
        #: TPDO frames not used because they were received before the SYNC of the cycle
        #: they were handled in (they answer an earlier one), since :meth:`configure`.
        self.stale_frames = 0
        #: Frames the interface refused to transmit (SYNCs and RPDOs), since construction.
        self.tx_errors = 0
        #: Whether each drive's TPDOs all came in the last :meth:`receive`.
        self.answered = [False] * 6
        self._syncs = 0
        #: The SYNC the last :meth:`receive` took the answers of: its number (counted from
        #: :meth:`configure`) and when it was sent (s since :meth:`configure`), the instant
        #: the drives sampled what it returned.
        self.sampled_sync: tuple[int, float] = (0, math.nan)

    # ------------------------------------------------------------------ SDO

    def _failed(self, k: int, what: str, exc: Exception) -> CanopenError:
        return CanopenError(f"node {self.node_ids[k]}: {what} failed: {exc}")

    def _read(self, k: int, index: int, sub: int, fmt: str, optional: bool) -> int | None:
        # `optional`: an object CiA 301 leaves optional, None when the drive has none.
        try:
            data = self.nodes[k].sdo.upload(index, sub)
            value: int = struct.unpack("<" + fmt, data[: struct.calcsize(fmt)])[0]
        except canopen.SdoAbortedError as exc:
            if optional and exc.code in _NO_OBJECT:
                return None
            raise self._failed(k, f"reading 0x{index:04X}:{sub:02X}", exc) from None
        except (canopen.SdoCommunicationError, struct.error) as exc:
            raise self._failed(k, f"reading 0x{index:04X}:{sub:02X}", exc) from None
        return value

    def _upload(self, k: int, index: int, sub: int, fmt: str) -> int:
        value = self._read(k, index, sub, fmt, optional=False)
        assert value is not None  # only an optional read gives None
        return value

    def _upload_optional(self, k: int, index: int, sub: int, fmt: str) -> int | None:
        return self._read(k, index, sub, fmt, optional=True)

    def _download(
        self, k: int, index: int, sub: int, fmt: str, value: int, optional: bool = False
    ) -> None:
        # `optional`: a drive without the object (a PDO not used, which it need not have).
        what = f"writing 0x{index:04X}:{sub:02X} = {value:#x}"
        try:
            self.nodes[k].sdo.download(index, sub, struct.pack("<" + fmt, value))
        except canopen.SdoAbortedError as exc:
            if not (optional and exc.code in _NO_OBJECT):
                raise self._failed(k, what, exc) from None
        except canopen.SdoCommunicationError as exc:
            raise self._failed(k, what, exc) from None

    def _map(self, k: int, comm: int, pdos: list[list[Entry]], tx: bool) -> None:
        node_id = self.node_ids[k]
        for p in range(4):
            cob_id = (TPDO_COB_IDS if tx else RPDO_COB_IDS)[p] + node_id
            # CiA 301: disable (COB-ID bit 31), clear the mapping, map, count, enable. A PDO
            # not used is only disabled, and a drive without it (fewer PDOs) is fine.
            unused = p >= len(pdos)
            self._download(k, comm + p, 1, "I", 0x8000_0000 | cob_id, optional=unused)
            if unused:
                continue
            self._download(k, comm + 0x200 + p, 0, "B", 0)
            for s, (index, sub, bits) in enumerate(pdos[p], start=1):
                self._download(k, comm + 0x200 + p, s, "I", index << 16 | sub << 8 | bits)
            self._download(k, comm + 0x200 + p, 0, "B", len(pdos[p]))
            self._download(k, comm + p, 2, "B", SYNCHRONOUS)
            self._download(k, comm + p, 1, "I", cob_id)

    def configure(self) -> list[Identity]:
        """Read the nodes' identities, map the PDOs, set mode 8 and start the nodes by NMT.

        Returns
        -------
        list of Identity
            Each node's, leg 1 first.

        Raises
        ------
        CanopenError
            A node does not answer, is not a CiA 402 drive, lacks cyclic synchronous position
            mode, refuses a mapping, or the rated currents differ and none is given.
        """
        idents = []
        given = self._settings.get("rated_current")
        for k, node in enumerate(self.nodes):
            node.nmt.send_command(0x80)  # enter pre-operational: PDOs configurable
            device = self._upload(k, 0x1000, 0, "I")
            if device & 0xFFFF != PROFILE_402:
                raise CanopenError(
                    f"node {self.node_ids[k]}: device type 0x{device:08X} is not a CiA 402 drive"
                )
            modes = self._upload(k, 0x6502, 0, "I")
            if not modes & CSP_SUPPORTED:
                raise CanopenError(
                    f"node {self.node_ids[k]}: no cyclic synchronous position mode "
                    f"(0x6502 = 0x{modes:08X})"
                )
            idents.append(
                Identity(
                    node_id=self.node_ids[k],
                    vendor_id=self._upload(k, 0x1018, 1, "I"),
                    product_code=self._upload_optional(k, 0x1018, 2, "I"),
                    revision=self._upload_optional(k, 0x1018, 3, "I"),
                    serial=self._upload_optional(k, 0x1018, 4, "I"),
                    device_type=device,
                    supported_modes=modes,
                    # Given in the machine file, 0x6075 is not read (a drive may lack it).
                    rated_current_a=float(given)
                    if given is not None
                    else self._upload(k, 0x6075, 0, "I") / 1000.0,
                )
            )
        settings = dict(self._settings)
        if settings.get("rated_current") is None:
            rated = {i.rated_current_a for i in idents}
            if len(rated) != 1:
                raise CanopenError(
                    f"the drives' rated currents 0x6075 differ ({sorted(rated)} A): "
                    "give rated_current"
                )
            settings["rated_current"] = rated.pop()
        self.master = Cia402Master(self.platform, self.period, **settings)
        for k in range(6):
            self._map(k, 0x1400, self._rx_pdos, tx=False)
            self._map(k, 0x1800, self._tx_pdos, tx=True)
            self._download(k, 0x6060, 0, "b", 8)
        self._subscribe()
        for node in self.nodes:
            node.nmt.send_command(0x01)  # start: operational
        self.identities = idents
        self._start = time.perf_counter()
        return idents

    # ------------------------------------------------------------------ cycle

    def _subscribe(self) -> None:
        for k, n in enumerate(self.node_ids):
            for p in range(len(self._tx_pdos)):
                cb = self._on_tpdo(k, p, _size(self._tx_pdos[p]))
                self.network.subscribe(TPDO_COB_IDS[p] + n, cb)
                self._subscribed.append((TPDO_COB_IDS[p] + n, cb))

    def _on_tpdo(self, k: int, p: int, size: int) -> Callable[[int, bytes, float], None]:
        def on_frame(can_id: int, data: bytes, timestamp: float) -> None:
            if len(data) != size:
                self.wrong_length[k + 1] = (p + 1, len(data), size)
                return
            with self._lock:
                if self.wall_clock_stamps and timestamp < self._sync_stamp:
                    self.stale_frames += 1  # on the bus before this cycle's SYNC
                    self._stale_seen[k][p] = True
                    return
                if self._frames[k][p] is not None:
                    # A second answer in one cycle: the first answered an earlier SYNC,
                    # queued behind it (a drive that fell a SYNC behind). The last is this
                    # cycle's.
                    self.stale_frames += 1
                self._frames[k][p] = bytes(data)
                self._counts[k][p] += 1
                self._lock.notify()

        return on_frame

    def _need_master(self) -> Cia402Master:
        if self.master is None:
            raise CanopenError("call configure() first")
        return self.master

    @property
    def time(self) -> float:
        """Seconds since :meth:`configure`."""
        return time.perf_counter() - self._start

    def receive(self) -> tuple[Vector, Vector, Vector]:
        """Take the TPDOs that answered the last SYNC through the core's checks.

        A drive whose TPDOs did not all arrive since the last call is missing this cycle.

        Returns
        -------
        tuple of numpy.ndarray
            ``(leg_lengths m, leg_rates m/s, motor_currents A)``, (6,) each, NaN for a
            missing drive.
        """
        master = self._need_master()
        with self._lock:
            images: list[bytes | None] = []
            for k, frames in enumerate(self._frames):
                complete = None not in frames
                if complete and not self._settled(k):
                    # Missing last cycle, and one frame now: it may be last cycle's answer
                    # arriving late (after this SYNC, so not stale by its stamp), with this
                    # cycle's still to come. Not used: missing again, never a period old.
                    self.stale_frames += sum(self._counts[k])
                    images.append(None)
                else:
                    images.append(b"".join(f or b"" for f in frames) if complete else None)
                self._suspect[k] = not complete
                frames[:] = [None] * len(frames)
        self.answered = [image is not None for image in images]
        self.sampled_sync = (self._syncs, self._last_sync - self._start)
        return master.receive(self.time, images)

    def send(
        self,
        leg_positions: npt.ArrayLike | None = None,
        leg_velocities: npt.ArrayLike | None = None,
    ) -> None:
        """Send the RPDOs (the core's images of this cycle), then SYNC.

        Parameters
        ----------
        leg_positions, leg_velocities : array_like, optional
            (6,) m and m/s, the supervised controller's commands; None holds the targets.
        """
        self._send_rpdos(leg_positions, leg_velocities)
        self._sync()

    def _send_rpdos(
        self, leg_positions: npt.ArrayLike | None, leg_velocities: npt.ArrayLike | None
    ) -> None:
        images = self._need_master().send(leg_positions, leg_velocities)
        for n, image in zip(self.node_ids, images, strict=True):
            at = 0
            for p, entries in enumerate(self._rx_pdos):
                size = _size(entries)
                self._transmit(
                    self.network.send_message, RPDO_COB_IDS[p] + n, image[at : at + size]
                )
                at += size

    def _transmit(self, send: Callable[..., Any], *args: Any) -> None:
        # A frame the interface refuses (SocketCAN's full transmit queue, a bus-off) is lost
        # like one lost on the bus, counted in `tx_errors`: a SYNC not sent leaves the drives'
        # answers missing (the master's missed-cycle count decides), an RPDO the drive's last
        # target. Before: the error ended `record` with a traceback and nothing written.
        try:
            send(*args)
        except can.CanError:
            self.tx_errors += 1

    def _sync(self) -> None:
        # Only the answers to this SYNC count for its cycle: an older frame is stale, also one
        # received before the SYNC went out but handled after (by its stamp, where the bus
        # stamps frames with the wall clock).
        with self._lock:
            for k, frames in enumerate(self._frames):
                frames[:] = [None] * len(frames)
                self._counts[k] = [0] * len(frames)
                self._stale_seen[k] = [False] * len(frames)
            self._sync_stamp = time.time()
        self._transmit(self.network.sync.transmit)
        self._last_sync = time.perf_counter()
        self._syncs += 1

    def _settled(self, k: int) -> bool:
        # Drive k's frames can be taken as this cycle's: it answered last cycle, or, missing
        # then, each of its TPDOs has come twice now (the late one and this cycle's) or once
        # beside a stale one the stamp told (that late answer accounted for). Under the lock.
        if not self._suspect[k]:
            return True
        return all(
            n >= 2 or (n == 1 and seen)
            for n, seen in zip(self._counts[k], self._stale_seen[k], strict=True)
        )

    def _wait_for_answers(self, deadline: float) -> None:
        """Wait until every drive's TPDOs have come, or until ``deadline`` (perf_counter)."""
        with self._lock:
            while any(
                None in frames or not self._settled(k) for k, frames in enumerate(self._frames)
            ):
                left = deadline - time.perf_counter()
                if left <= 0 or not self._lock.wait(left):
                    return

    def run(
        self,
        duration: float,
        on_cycle: Callable[[float, tuple[Vector, Vector, Vector]], Any] | None = None,
        until: Callable[[], bool] | None = None,
    ) -> bool:
        """Cycle at the period for up to ``duration`` s of real time.

        Each cycle: SYNC (on the schedule; a late cycle starts at once, the missed ones are
        not made up), the TPDOs answering it (as soon as all have come, at the latest
        ``receive_window`` periods after it), ``on_cycle``, the RPDOs (which the drives take
        on at the next SYNC). Python's cyclic garbage collector is off meanwhile (after one
        collection before the first cycle): its full collections, which come at fixed counts
        of allocations, stalled the loop by more than the watchdog's five periods (200 Hz,
        ~7.6 s into a recording: a ``missed_cycle`` fault). Reference counting still frees
        what the cycles allocate.

        Parameters
        ----------
        duration : float
            Seconds.
        on_cycle : callable, optional
            ``on_cycle(time, measurement)`` each cycle; it returns ``None`` (hold) or
            ``(leg_positions, leg_velocities)``.
        until : callable, optional
            Stop early once it returns True (checked after each cycle).

        Returns
        -------
        bool
            Whether ``until`` became true (True when none is given and the time ran out).
        """
        collecting = gc.isenabled()
        gc.collect()
        gc.disable()
        try:
            return self._cycle(duration, on_cycle, until)
        finally:
            if collecting:
                gc.enable()

    def _cycle(
        self,
        duration: float,
        on_cycle: Callable[[float, tuple[Vector, Vector, Vector]], Any] | None,
        until: Callable[[], bool] | None,
    ) -> bool:
        """Cycle as ``run`` describes, the collector left as the caller has it."""
        end = time.perf_counter() + duration
        window = self.receive_window * self.period
        # SYNC on the schedule; the TPDOs answering it are taken once all have come, at the
        # latest `receive_window` periods later; then the controller and the RPDOs, which the
        # drives take on at the next SYNC.
        next_sync = max(time.perf_counter(), self._last_sync + self.period)
        while True:
            now = time.perf_counter()
            if next_sync > now:
                time.sleep(next_sync - now)
            else:
                next_sync = now
            self._sync()
            self._wait_for_answers(self._last_sync + window)
            measured = self.receive()
            command = on_cycle(self.time, measured) if on_cycle is not None else None
            if command is None:
                self._send_rpdos(None, None)
            else:
                self._send_rpdos(*command)
            if until is not None and until():
                return True
            next_sync += self.period
            if time.perf_counter() >= end:
                return until is None

    def close(self) -> None:
        """Stop the nodes by NMT, unsubscribe, and disconnect a network this opened."""
        for cob_id, cb in self._subscribed:
            self.network.unsubscribe(cob_id, cb)
        self._subscribed.clear()
        for node in self.nodes:
            node.nmt.send_command(0x02)
            del self.network[node.id]
        if self._own:
            self.network.disconnect()

    def __enter__(self) -> CanopenDrives:
        """Return self."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close."""
        self.close()
