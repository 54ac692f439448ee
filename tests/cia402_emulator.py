"""An independent CiA 402 / CiA 301 drive emulator on python-can's virtual bus.

Written from the standards by the ninth hostile review (2026-12-25), not from
``stewart.drives.sim``: drives of a vendor the master was not written against. Six (or any
number of) nodes share one python-can ``VirtualBus`` (frames are stamped with the wall clock
when sent, as a real bus stamps them at reception, never back-dated). Each node: NMT slave
(boot-up, pre-operational, operational, stopped), SDO server (expedited, optional segmented
upload, configurable aborts), synchronous RPDOs (actuated at the next SYNC), synchronous
TPDOs (sent after each SYNC, optionally delayed, FIFO), EMCY on a fault, and a CiA 402 state
machine with the quirks of :class:`Quirks` (each one a drive's legitimate behaviour).
"""

from __future__ import annotations

import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import can

# CiA 402 states -> statusword low bits (bits 0-3,5,6; bit 4 voltage enabled added where powered)
SW = {
    "not_ready": 0x0000,
    "switch_on_disabled": 0x0040,
    "ready_to_switch_on": 0x0021,
    "switched_on": 0x0023,
    "operation_enabled": 0x0027,
    "quick_stop_active": 0x0007,
    "fault_reaction_active": 0x000F,
    "fault": 0x0008,
}

ABORT_NO_OBJECT = 0x06020000
ABORT_NO_SUB = 0x06090011
ABORT_CANNOT_MAP = 0x06040041
ABORT_PDO_LEN = 0x06040042
ABORT_STATE = 0x08000022
ABORT_VALUE_RANGE = 0x06090030
ABORT_GENERAL = 0x08000000


@dataclass
class Quirks:
    transition_cycles: int = 3  # cycles per state transition
    enable_cycles: int = 5  # cycles from switched on to operation enabled
    warning_bit: bool = False  # statusword bit 7 set permanently
    manufacturer_bits: int = 0  # OR'd into statusword (bits 8, 14, 15)
    remote_only_operational: bool = True  # bit 9 set only in NMT operational
    target_reached_bit: bool = True  # bit 10
    internal_limit_bit: bool = False  # bit 11 always
    quick_stop_option: int = 2  # 0x605A: 2 -> SOD after ramp; 6 -> stay in QSA
    velocity_noise: int = 0  # +- counts/s of noise in 0x606C at standstill
    fault_reset_edges: int = 1  # rising edges of bit 7 needed
    fault_clear_delay: float = 0.0  # s after the last edge before leaving fault
    modes_display_only_enabled: bool = False  # 0x6061 = 8 only in operation enabled
    follow_delay_cycles: int = 0  # CSP bit 12 ("drive follows") rises this many cycles
    # after operation enabled; meanwhile targets are ignored (brake release)
    following_error_at_enable: int = 0  # counts reported in 0x60F4 for the first cycles of OE
    tpdo_pad_to_8: bool = False  # TPDOs padded to 8 bytes
    tpdo_delay: float = 0.0  # s after SYNC before sending the TPDOs
    tpdo_delay_every: int = 0  # only every n-th SYNC delayed (0: all)
    tpdo_delay_base: float = 0.0  # s of latency on the other SYNCs (with tpdo_delay)
    tpdo_duplicate: bool = False  # each TPDO sent twice
    sdo_aborts: dict = field(default_factory=dict)  # (index, sub or None) -> abort code
    sdo_abort_download: dict = field(default_factory=dict)  # (index, sub or None) -> code
    sdo_no_size: bool = False  # expedited uploads without size indicated
    sdo_segmented: set = field(default_factory=set)  # indices uploaded segmented
    mapping_only_preop: bool = True  # mapping writes refused outside pre-op
    boot_delay: float = 0.0  # s before boot-up
    rated_current_ma: int = 8000
    position0: int = 0  # initial 0x6064
    nonexistent: set = field(default_factory=set)  # indices that do not exist
    drop_to: str | None = None  # state the drive falls to on its own at drop_at
    drop_at: float | None = None  # s after entering operation enabled
    drop_error: int = 0  # 0x603F when dropping
    emcy_code: int = 0  # EMCY sent when dropping
    current_permille: int = 100


class Node:
    def __init__(self, emu: Emulator, node_id: int, q: Quirks, period: float) -> None:
        self.emu, self.id, self.q, self.period = emu, node_id, q, period
        self.lock = threading.RLock()
        self.nmt = "boot"  # boot, preop, operational, stopped
        self.state = "switch_on_disabled"
        self.state_timer = 0
        self.pending_state: str | None = None
        self.controlword = 0
        self.pending_rpdo: dict[int, bytes] = {}
        self.error_code = 0
        self.fault_edges = 0
        self.fault_cleared_at: float | None = None
        self.last_bit7 = False
        self.pos = q.position0
        self.demand = q.position0
        self.target = q.position0
        self.vel = 0
        self.oe_cycles = 0
        self.oe_since: float | None = None
        self.sync_count = 0
        self.log: list[tuple[float, str, int, int]] = []  # (t, state, target, pos)
        self.seg: dict[str, Any] | None = None
        self.cw_seen: list[int] = []
        self.reset_od()

    # ---------------- object dictionary
    def reset_od(self) -> None:
        n = self.id
        od: dict[tuple[int, int], list] = {}

        def put(i, s, v, size, signed=False):
            od[(i, s)] = [v, size, signed]

        put(0x1000, 0, 0x00020192, 4)
        put(0x1001, 0, 0, 1)
        put(0x1005, 0, 0x80, 4)
        put(0x1017, 0, 0, 2)
        put(0x1018, 0, 4, 1)
        put(0x1018, 1, 0x0000ABCD, 4)
        put(0x1018, 2, 0x00001234, 4)
        put(0x1018, 3, 0x00020003, 4)
        put(0x1018, 4, 1000 + n, 4)
        for p in range(4):
            put(0x1400 + p, 0, 2, 1)
            put(0x1400 + p, 1, (0x80000000 if p else 0) | (0x200 + 0x100 * p + n), 4)
            put(0x1400 + p, 2, 0xFF, 1)
            put(0x1600 + p, 0, 1 if p == 0 else 0, 1)
            for s in range(1, 9):
                put(0x1600 + p, s, 0x60400010 if (p == 0 and s == 1) else 0, 4)
            put(0x1800 + p, 0, 5, 1)
            put(0x1800 + p, 1, (0x80000000 if p else 0) | 0x40000000 | (0x180 + 0x100 * p + n), 4)
            put(0x1800 + p, 2, 0xFF, 1)
            put(0x1A00 + p, 0, 1 if p == 0 else 0, 1)
            for s in range(1, 9):
                put(0x1A00 + p, s, 0x60410010 if (p == 0 and s == 1) else 0, 4)
        put(0x603F, 0, 0, 2)
        put(0x6040, 0, 0, 2)
        put(0x6041, 0, 0, 2)
        put(0x605A, 0, self.q.quick_stop_option, 2, True)
        put(0x6060, 0, 0, 1, True)
        put(0x6061, 0, 0, 1, True)
        put(0x6064, 0, 0, 4, True)
        put(0x606C, 0, 0, 4, True)
        put(0x6075, 0, self.q.rated_current_ma, 4)
        put(0x6077, 0, 0, 2, True)
        put(0x6078, 0, 0, 2, True)
        put(0x607A, 0, 0, 4, True)
        put(0x60B1, 0, 0, 4, True)
        put(0x60C2, 1, 1, 1)
        put(0x60C2, 2, -3, 1, True)
        put(0x60F4, 0, 0, 4, True)
        put(0x6502, 0, 0x000003AD, 4)
        for idx in self.q.nonexistent:
            for key in [k for k in od if k[0] == idx]:
                del od[key]
        self.od = od

    def get(self, i, s=0):
        return self.od[(i, s)][0]

    def setv(self, i, s, v):
        e = self.od[(i, s)]
        bits = 8 * e[1]
        v &= (1 << bits) - 1
        if e[2] and v >= 1 << (bits - 1):
            v -= 1 << bits
        e[0] = v

    def raw(self, i, s):
        v, size, signed = self.od[(i, s)]
        return int(v).to_bytes(size, "little", signed=signed)

    # ---------------- frames
    def send(self, cob, data: bytes) -> None:
        self.emu.send(cob, data)

    def abort(self, cmd_index, sub, code):
        self.send(0x580 + self.id, struct.pack("<BHBI", 0x80, cmd_index, sub, code))

    def on_sdo(self, data: bytes) -> None:
        ccs = data[0] >> 5
        if ccs == 3 and self.seg is not None:  # upload segment request
            toggle = data[0] & 0x10
            rest = self.seg["data"]
            chunk, self.seg["data"] = rest[:7], rest[7:]
            last = not self.seg["data"]
            b0 = toggle | ((7 - len(chunk)) << 1) | (1 if last else 0)
            self.send(0x580 + self.id, bytes([b0]) + chunk.ljust(7, b"\0"))
            if last:
                self.seg = None
            return
        index, sub = struct.unpack_from("<HB", data, 1)
        if ccs == 2:  # initiate upload
            code = self.q.sdo_aborts.get((index, sub), self.q.sdo_aborts.get((index, None)))
            if code is None and (index, sub) not in self.od:
                code = ABORT_NO_OBJECT if not any(k[0] == index for k in self.od) else ABORT_NO_SUB
            if code is not None:
                return self.abort(index, sub, code)
            raw = self.raw(index, sub)
            if index in self.q.sdo_segmented:
                self.seg = {"data": raw}
                self.send(0x580 + self.id, struct.pack("<BHBI", 0x41, index, sub, len(raw)))
                return
            if self.q.sdo_no_size:
                b0 = 0x42
            else:
                b0 = 0x43 | ((4 - len(raw)) << 2)
            self.send(0x580 + self.id, struct.pack("<BHB", b0, index, sub) + raw.ljust(4, b"\0"))
            return
        if ccs == 1:  # initiate download
            e = data[0] & 2
            s = data[0] & 1
            n = ((data[0] >> 2) & 3) if (e and s) else 0
            payload = data[4 : 8 - n] if e else b""
            code = self.q.sdo_abort_download.get(
                (index, sub), self.q.sdo_abort_download.get((index, None))
            )
            if code is None:
                code = self.write(index, sub, payload)
            if code:
                return self.abort(index, sub, code)
            self.send(0x580 + self.id, struct.pack("<BHBI", 0x60, index, sub, 0))
            return
        self.abort(index, sub, 0x05040001)

    def write(self, index, sub, payload: bytes) -> int:
        if (index, sub) not in self.od:
            return ABORT_NO_OBJECT if not any(k[0] == index for k in self.od) else ABORT_NO_SUB
        comm_or_map = 0x1400 <= index <= 0x1BFF
        if comm_or_map and self.q.mapping_only_preop and self.nmt != "preop":
            return ABORT_STATE
        v = int.from_bytes(payload, "little")
        if 0x1600 <= index <= 0x1603 or 0x1A00 <= index <= 0x1A03:
            if self.get(index - 0x200, 1) & 0x80000000 == 0:
                return ABORT_STATE  # mapping while PDO valid
            if sub == 0:
                total = 0
                for s in range(1, v + 1):
                    total += self.get(index, s) & 0xFF
                if total > 64:
                    return ABORT_PDO_LEN
            elif self.get(index, 0) != 0:
                return ABORT_STATE
            else:
                obj = (v >> 16, (v >> 8) & 0xFF)
                if v and obj not in self.od:
                    return ABORT_CANNOT_MAP
        self.setv(index, sub, v)
        return 0

    # ---------------- NMT
    def on_nmt(self, cmd: int) -> None:
        with self.lock:
            if self.nmt == "boot":
                return
            if cmd == 0x01:
                self.nmt = "operational"
            elif cmd == 0x02:
                self.nmt = "stopped"
            elif cmd == 0x80:
                self.nmt = "preop"
            elif cmd in (0x81, 0x82):
                self.boot(0.0)

    def boot(self, delay: float) -> None:
        def go():
            with self.lock:
                if cmd_reset:
                    self.reset_od()
                self.nmt = "preop"
            self.send(0x700 + self.id, b"\x00")

        cmd_reset = True
        self.nmt = "boot"
        if delay > 0:
            threading.Timer(delay, go).start()
        else:
            go()

    # ---------------- PDO
    def mapping(self, m):
        out = []
        for s in range(1, self.get(m, 0) + 1):
            v = self.get(m, s)
            out.append((v >> 16, (v >> 8) & 0xFF, v & 0xFF))
        return out

    def on_rpdo(self, p: int, data: bytes) -> None:
        with self.lock:
            if self.nmt != "operational":
                return
            self.pending_rpdo[p] = bytes(data)

    def apply_rpdos(self) -> None:
        for p, data in self.pending_rpdo.items():
            at = 0
            for i, s, bits in self.mapping(0x1600 + p):
                n = bits // 8
                if (i, s) in self.od:
                    self.setv(i, s, int.from_bytes(data[at : at + n], "little"))
                at += n
        self.pending_rpdo.clear()

    def tpdo_frames(self) -> list[tuple[int, bytes]]:
        frames = []
        for p in range(4):
            if (0x1800 + p, 1) not in self.od:
                continue
            cob = self.get(0x1800 + p, 1)
            if cob & 0x80000000:
                continue
            data = b"".join(self.raw(i, s) for i, s, _ in self.mapping(0x1A00 + p))
            if self.q.tpdo_pad_to_8:
                data = data.ljust(8, b"\0")
            frames.append((cob & 0x7FF, data))
        return frames

    def txq_put(self, at, frames):
        import queue

        if not hasattr(self, "txq"):
            self.txq = queue.Queue()
            self.tx_last = 0.0
            threading.Thread(target=self._txloop, daemon=True).start()
        at = max(at, self.tx_last)
        self.tx_last = at
        self.txq.put((at, frames))

    def _txloop(self):
        while self.emu.alive:
            at, frames = self.txq.get()
            d = at - time.time()
            if d > 0:
                time.sleep(d)
            self.emu._send_frames(self, frames)

    # ---------------- CiA 402
    def go(self, state: str, cycles: int | None = None) -> None:
        if self.pending_state == state or self.state == state:
            return
        self.pending_state = state
        self.state_timer = self.q.transition_cycles if cycles is None else cycles

    def enter_fault(self, code: int, emcy: int | None = None) -> None:
        self.state = "fault_reaction_active"
        self.pending_state = "fault"
        self.state_timer = 2
        self.error_code = code
        self.setv(0x603F, 0, code)
        self.fault_edges = 0
        self.fault_cleared_at = None
        if emcy is not None:
            self.send(0x80 + self.id, struct.pack("<HB5s", emcy, 0x01, b"\0" * 5))

    def step402(self, now: float) -> None:
        cw = self.get(0x6040)
        self.cw_seen.append(cw)
        bit7 = bool(cw & 0x80)
        rising = bit7 and not self.last_bit7
        self.last_bit7 = bit7
        st = self.state
        if self.pending_state is not None:
            self.state_timer -= 1
            if self.state_timer <= 0:
                self.state = self.pending_state
                self.pending_state = None
                if self.state == "operation_enabled":
                    self.oe_cycles = 0
                    self.oe_since = now
                    self.demand = self.pos
            st = self.state
            if self.pending_state is not None and st not in ("fault", "fault_reaction_active"):
                return
        if st == "fault":
            if rising:
                self.fault_edges += 1
                if self.fault_edges >= self.q.fault_reset_edges:
                    self.fault_cleared_at = now + self.q.fault_clear_delay
            if self.fault_cleared_at is not None and now >= self.fault_cleared_at:
                self.state = "switch_on_disabled"
                self.pending_state = None
                self.error_code = 0
                self.setv(0x603F, 0, 0)
                self.fault_cleared_at = None
            return
        if st == "fault_reaction_active":
            return
        qs = not (cw & 0x04)  # quick stop bit 2 low (with bit 1 high)
        disable_voltage = not (cw & 0x02)
        if st == "switch_on_disabled":
            if (cw & 0x87) == 0x06:
                self.go("ready_to_switch_on")
        elif st == "ready_to_switch_on":
            if disable_voltage or qs:
                self.go("switch_on_disabled", 1)
            elif (cw & 0x8F) in (0x07, 0x0F) and (cw & 0x0F) != 0x0F:
                self.go("switched_on")
            elif (cw & 0x0F) == 0x0F:
                self.go("switched_on")
        elif st == "switched_on":
            if disable_voltage or qs:
                self.go("switch_on_disabled", 1)
            elif (cw & 0x0F) == 0x06 or (cw & 0x0F) == 0x0E:
                self.go("ready_to_switch_on", 1)
            elif (cw & 0x0F) == 0x0F:
                self.go("operation_enabled", self.q.enable_cycles)
        elif st == "operation_enabled":
            if disable_voltage:
                self.go("switch_on_disabled", 1)
            elif qs:
                self.state = "quick_stop_active"
                self.pending_state = None
            elif (cw & 0x0F) == 0x07:
                self.go("switched_on", 1)
            elif (cw & 0x0F) in (0x06, 0x0E):
                self.go("ready_to_switch_on", 1)
        elif st == "quick_stop_active":
            if disable_voltage:
                self.go("switch_on_disabled", 1)
            elif self.q.quick_stop_option in (1, 2, 3, 4) and self.vel == 0:
                self.go("switch_on_disabled", 1)
            elif (cw & 0x0F) == 0x0F and self.q.quick_stop_option in (5, 6, 7, 8):
                self.state = "operation_enabled"  # transition 16
        # the drive's own drop out of operation enabled
        if (
            self.state == "operation_enabled"
            and self.q.drop_at is not None
            and self.oe_since is not None
            and now - self.oe_since >= self.q.drop_at
        ):
            self.q.drop_at = None
            if self.q.drop_to == "fault":
                self.enter_fault(self.q.drop_error, self.q.emcy_code or None)
            else:
                self.state = self.q.drop_to or "quick_stop_active"
                self.pending_state = None
                self.setv(0x603F, 0, self.q.drop_error)
                if self.q.emcy_code:
                    self.send(0x80 + self.id, struct.pack("<HB5s", self.q.emcy_code, 1, b"\0" * 5))

    def motion(self) -> None:
        st = self.state
        old = self.pos
        follows = False
        if st == "operation_enabled":
            self.oe_cycles += 1
            follows = self.oe_cycles > self.q.follow_delay_cycles
            if follows and self.get(0x6061) == 8:
                self.demand = self.get(0x607A)
        elif st == "quick_stop_active":
            # decelerate: halve the velocity each cycle
            v = int(self.vel * 0.5)
            self.demand = self.pos + int(v * self.period)
            if abs(v) < 50:
                v = 0
                self.demand = self.pos
        else:
            self.demand = self.pos
        powered = st in ("operation_enabled", "quick_stop_active")
        if powered:
            self.pos = (self.demand + 2**31) % 2**32 - 2**31
        dv = (self.pos - old + 2**31) % 2**32 - 2**31
        self.vel = int(round(dv / self.period))
        self.setv(0x6064, 0, self.pos)
        noise = 0
        if self.q.velocity_noise:
            noise = self.q.velocity_noise if (self.sync_count % 2) else -self.q.velocity_noise
        self.setv(0x606C, 0, self.vel + noise)
        fe = 0
        if st == "operation_enabled" and self.oe_cycles <= 3 and self.q.following_error_at_enable:
            fe = self.q.following_error_at_enable
        self.setv(0x60F4, 0, fe)
        cur = self.q.current_permille if powered else 0
        self.setv(0x6078, 0, cur)
        self.setv(0x6077, 0, cur)
        self.follows = follows

    def statusword(self) -> int:
        sw = SW[self.state]
        if self.state != "not_ready" and not getattr(self, "voltage_lost", False):
            sw |= 0x10  # voltage enabled
        if self.q.warning_bit:
            sw |= 0x80
        sw |= self.q.manufacturer_bits
        if self.nmt == "operational" or not self.q.remote_only_operational:
            sw |= 0x200
        if self.q.target_reached_bit and self.state == "operation_enabled":
            sw |= 0x400
        if self.q.internal_limit_bit:
            sw |= 0x800
        if self.state == "operation_enabled" and getattr(self, "follows", False):
            sw |= 0x1000
        return sw

    def update_display(self) -> None:
        mode = self.get(0x6060)
        if self.q.modes_display_only_enabled and self.state != "operation_enabled":
            self.setv(0x6061, 0, 0)
        else:
            self.setv(0x6061, 0, mode)

    def on_sync(self, now: float) -> list[tuple[int, bytes]]:
        with self.lock:
            self.sync_count += 1
            if self.nmt != "operational":
                # still run the state machine (power stage) even without PDOs
                self.step402(now)
                self.motion()
                self.update_display()
                self.setv(0x6041, 0, self.statusword())
                return []
            self.apply_rpdos()
            self.step402(now)
            self.update_display()
            self.motion()
            self.setv(0x6041, 0, self.statusword())
            self.log.append((now, self.state, self.get(0x607A), self.pos))
            return self.tpdo_frames()


class Emulator:
    """Nodes on one virtual bus channel; a receive thread dispatches frames."""

    def __init__(
        self,
        channel: str,
        period: float,
        quirks: dict[int, Quirks] | None = None,
        node_ids=range(1, 7),
    ) -> None:
        self.bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        self.period = period
        self.send_lock = threading.Lock()
        quirks = quirks or {}
        self.nodes = {n: Node(self, n, quirks.get(n, Quirks()), period) for n in node_ids}
        self.alive = True
        self.syncs = 0
        self.sdo_log: list[tuple[int, bytes]] = []
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()
        for n in self.nodes.values():
            n.boot(n.q.boot_delay)

    def send(self, cob: int, data: bytes) -> None:
        with self.send_lock:
            if self.alive:
                self.bus.send(can.Message(arbitration_id=cob, data=data, is_extended_id=False))

    def _loop(self) -> None:
        while self.alive:
            msg = self.bus.recv(0.05)
            if msg is None:
                continue
            cob, data = msg.arbitration_id, bytes(msg.data)
            try:
                self._dispatch(cob, data, msg.timestamp)
            except Exception as exc:  # noqa: BLE001
                print("EMU ERROR", hex(cob), data.hex(), repr(exc))

    def _dispatch(self, cob: int, data: bytes, ts: float) -> None:
        if cob == 0x000:
            cmd, target = data[0], data[1]
            for n in self.nodes.values():
                if target in (0, n.id):
                    n.on_nmt(cmd)
            return
        if cob == 0x080:
            self.syncs += 1
            now = time.time()
            for n in self.nodes.values():
                frames = n.on_sync(now)
                if not frames:
                    continue
                d = n.q.tpdo_delay
                if d:
                    # The node's transmit queue is FIFO: a delayed answer delays the next ones.
                    late = n.q.tpdo_delay_every == 0 or self.syncs % n.q.tpdo_delay_every == 0
                    at = now + (d if late else n.q.tpdo_delay_base)
                    n.txq_put(at, frames)
                else:
                    self._send_frames(n, frames)
            return
        fn, node = cob & 0x780, cob & 0x7F
        n = self.nodes.get(node)
        if n is None:
            return
        if fn == 0x600:
            self.sdo_log.append((node, data))
            with n.lock:
                if n.nmt not in ("boot", "stopped"):
                    n.on_sdo(data)
            return
        for p in range(4):
            c = n.get(0x1400 + p, 1) if (0x1400 + p, 1) in n.od else 0x80000000
            if not c & 0x80000000 and (c & 0x7FF) == cob:
                n.on_rpdo(p, data)

    def _send_frames(self, n: Node, frames) -> None:
        for cob, data in frames:
            self.send(cob, data)
            if n.q.tpdo_duplicate:
                self.send(cob, data)

    def states(self) -> dict[int, str]:
        return {i: n.state for i, n in self.nodes.items()}

    def close(self) -> None:
        self.alive = False
        self.thread.join(1)
        self.bus.shutdown()


def machine_file(
    path: str, channel: str, period: float = 0.01, extra_drives: str = "", extra: str = ""
) -> str:
    text = f"""
platform = "reference"
period = {period}
[bus]
interface = "virtual"
channel = "{channel}"
sdo_timeout = 0.5
receive_window = 0.8
[drives]
node_ids = [1, 2, 3, 4, 5, 6]
watchdog_periods = 50
max_step = 0.006
{extra_drives}
[supervisor]
watchdog_periods = 50
{extra}
"""
    with open(path, "w") as f:
        f.write(text)
    return path


HOME = 55108367  # counts at home on the reference platform (offsets = legs.min_length)
HOME_PERMILLE = 59  # ~0.475 A static current at home with 8 A rated


def start(channel, period=0.01, quirks=None):
    """An emulator with six nodes at home; quirks: {node: Quirks}."""
    quirks = dict(quirks or {})
    for n in range(1, 7):
        q = quirks.setdefault(n, Quirks())
        if q.position0 == 0:
            q.position0 = HOME
        q.current_permille = HOME_PERMILLE
    return Emulator(channel, period, quirks)


def cli(*argv):
    from stewart.cli import main

    print("$ stewart", " ".join(argv), flush=True)
    t = time.time()
    rc = main(list(argv))
    print(f"-> exit {rc} after {time.time() - t:.1f} s", flush=True)
    return rc
