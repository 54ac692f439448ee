"""Regressions of the ninth hostile review (2026-12-25: `stewart machine` against drives of a
vendor the master was not written against, `cia402_emulator.py`, written from CiA 301/402).

Each test is one finding: drives left powered after a quick stop or a failed enable, a late
TPDO taken as the next SYNC's answer, bit 12 ignored, a transmit error ending a recording
with a traceback, optional objects required, a wrap of 0x6064 told as a jump, a period without
bound, padded TPDOs dropped without a word.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("canopen")
pytest.importorskip("can")

import cia402_emulator as emu  # noqa: E402

from stewart.cli import main  # noqa: E402

_channels = itertools.count()

HOLD = """
platform = "reference"
duration = 1.0
[controller]
period = 0.01
compliance = false
[supervisor]
contact_force_limit = 1.0e5
watchdog_periods = 50
[impedance]
mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
damping = [300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
stiffness = [500.0, 500.0, 500.0, 500.0, 500.0, 500.0]
"""

# Pure heave from home: all six legs equal at every SYNC, so a leg that differs is stale.
HEAVE = HOLD.replace("duration = 1.0", "duration = 2.0") + (
    '[reference]\nz = { kind = "sine", offset = 1.6, amplitude = 0.05, frequency_hz = 0.5 }\n'
)


@pytest.fixture
def machine(tmp_path):
    """Start emulated drives with quirks; yields (emulator, machine file, scenario paths)."""
    started = []

    def make(quirks=None, extra_drives="", period=0.01):
        channel = f"h9-test-{next(_channels)}"
        e = emu.start(channel, period=period, quirks=quirks)
        started.append(e)
        mf = emu.machine_file(
            str(tmp_path / f"{channel}.toml"), channel, period=period, extra_drives=extra_drives
        )
        (tmp_path / "hold.toml").write_text(HOLD)
        (tmp_path / "heave.toml").write_text(HEAVE)
        return e, mf

    yield make
    for e in started:
        e.close()


def _all(quirk) -> dict[int, emu.Quirks]:
    return {n: quirk() for n in range(1, 7)}


def _powered(e) -> list[int]:
    return [n for n, s in e.states().items() if s in ("operation_enabled", "quick_stop_active")]


def test_regression_quick_stop_option_6_with_velocity_jitter_left_the_drives_powered(machine):
    # Before: disable voltage only at 0x606C == 0; +-2 counts/s at rest left all six in
    # Quick stop active after `enable`, which printed "disabled", exit 0.
    e, mf = machine(_all(lambda: emu.Quirks(quick_stop_option=6, velocity_noise=2)))
    assert main(["machine", "enable", mf, "--duration", "0.3"]) == 0
    assert _powered(e) == []
    assert set(e.states().values()) == {"switch_on_disabled"}


@pytest.mark.parametrize(
    "quirk",
    [
        emu.Quirks(enable_cycles=300),  # drive 6 needs 3 s to enable (the timeout is 2 s)
        emu.Quirks(enable_cycles=15, drop_to="fault", drop_at=0.0, drop_error=0x7121),
    ],
)
def test_regression_a_failed_enable_left_the_other_drives_in_operation_enabled(machine, quirk):
    e, mf = machine({6: quirk})
    assert main(["machine", "enable", mf, "--duration", "0.3"]) == 2
    assert _powered(e) == []


def test_regression_a_late_tpdo_was_taken_as_the_next_syncs_answer(machine, tmp_path):
    # Drive 3 answers 3 ms after SYNC, every 7th 12 ms late (its queue FIFO): before, 45
    # cycles marked complete held leg 3 one period old, and 42 rows of recording.csv. (At twice
    # the review's period, the delays with it: the emulator runs on the wall clock, and on a
    # loaded machine 10 ms cycles gathered enough jitter for 8 late SYNCs in a row, a
    # no_response fault, where the late answers are what is tested.)
    quirk = emu.Quirks(tpdo_delay=0.024, tpdo_delay_every=7, tpdo_delay_base=0.006)
    e, mf = machine({3: quirk}, period=0.02)
    assert "period = 0.01\n" in HEAVE
    (tmp_path / "heave50.toml").write_text(HEAVE.replace("period = 0.01\n", "period = 0.02\n"))
    out = tmp_path / "out"
    args = ["machine", "record", mf, str(tmp_path / "heave50.toml"), "--out", str(out)]
    assert main([*args, "--settle", "0"]) == 0
    rows = np.genfromtxt(out / "log.csv", delimiter=",", names=True)
    names = rows.dtype.names
    leg = {i: rows[next(n for n in names if n.startswith(f"leg_length_{i}_m"))] for i in (1, 3)}
    answered = rows[next(n for n in names if n.startswith("drives_answered"))]
    complete = answered == 6
    assert np.all(np.abs(leg[3][complete] - leg[1][complete]) < 1e-5)
    assert np.sum(~complete) >= 10  # the late ones are missing, not used
    rec = np.genfromtxt(out / "recording.csv", delimiter=",", names=True)
    rnames = rec.dtype.names
    l1 = rec[next(n for n in rnames if n.startswith("leg_length_1"))]
    l3 = rec[next(n for n in rnames if n.startswith("leg_length_3"))]
    assert np.all(np.abs(l3 - l1) < 1e-5)


def test_regression_a_drive_not_following_yet_got_a_step_beyond_max_step(machine, tmp_path):
    # The drives ignore the target for 30 cycles after Operation enabled (bit 12 clear, a
    # brake releasing): before, a 35.8 mm step when they began (max_step 6 mm).
    e, mf = machine(_all(lambda: emu.Quirks(follow_delay_cycles=30)))
    out = tmp_path / "out"
    assert main(["machine", "record", mf, str(tmp_path / "heave.toml"), "--out", str(out)]) == 0
    log = e.nodes[1].log
    counts_per_m = 1048576 / 0.01
    steps = [abs(log[k][3] - log[k - 1][3]) / counts_per_m for k in range(1, len(log))]
    assert max(steps) < 6e-3


def test_regression_a_transmit_error_ended_record_with_a_traceback_and_nothing_written(
    machine, tmp_path, monkeypatch
):
    # 20 ms of "No buffer space available" (SocketCAN's full transmit queue) 0.5 s into the
    # run: before, a traceback out of `main` and no folder. Now lost frames, counted.
    import threading
    import time

    import can
    from can.interfaces import virtual

    e, mf = machine()
    send = virtual.VirtualBus.send
    failing = {"from": None}

    def flaky(self, msg, timeout=None):
        t0 = failing["from"]
        if self is not e.bus and t0 is not None and 0 <= time.time() - t0 < 0.02:
            raise can.CanOperationError("Failed to transmit: [Errno 105] No buffer space")
        return send(self, msg, timeout)

    monkeypatch.setattr(virtual.VirtualBus, "send", flaky)
    timer = threading.Timer(2.5, lambda: failing.update({"from": time.time()}))
    timer.start()
    out = tmp_path / "out"
    try:
        code = main(["machine", "record", mf, str(tmp_path / "heave.toml"), "--out", str(out)])
    finally:
        timer.cancel()
    assert code in (0, 1)
    run = json.loads((out / "run.json").read_text())
    assert run["tpdos"]["tx_errors"] > 0
    assert _powered(e) == []


@pytest.mark.parametrize(
    ("quirk", "extra"),
    [
        (lambda: emu.Quirks(nonexistent={0x6075}), "rated_current = 8.0"),
        (lambda: emu.Quirks(nonexistent={0x1402, 0x1403, 0x1602, 0x1603, 0x1803, 0x1A03}), ""),
        (lambda: emu.Quirks(sdo_aborts={(0x1018, 4): 0x06090011}), ""),
    ],
    ids=["no 0x6075 but rated_current given", "fewer PDOs", "no serial number"],
)
def test_regression_optional_objects_were_required(machine, quirk, extra, capsys):
    e, mf = machine(_all(quirk), extra_drives=extra)
    assert main(["machine", "check", mf]) == 0
    assert "ready to enable" in capsys.readouterr().out


def test_regression_a_mode_shown_only_once_enabled_ended_in_an_enable_timeout(machine):
    e, mf = machine(_all(lambda: emu.Quirks(modes_display_only_enabled=True)))
    assert main(["machine", "enable", mf, "--duration", "0.3"]) == 0
    assert _powered(e) == []


def test_regression_a_wrap_of_0x6064_inside_the_stroke_was_told_as_a_target_jump(
    machine, tmp_path, capsys
):
    # A multi-turn encoder's count 0.5 mm below 2^31 at home: before, `check` said ready and
    # `record` faulted `target_jump` at the first move. Now both name the 32-bit counts.
    counts_per_m = 1048576 / 0.01
    top = 2**31 - 1 - int(0.5e-3 * counts_per_m)
    offset = 1.2 + emu.HOME / counts_per_m - top / counts_per_m
    offsets = "offsets = [" + ", ".join([f"{offset!r}"] * 6) + "]"
    e, mf = machine(_all(lambda: emu.Quirks(position0=top)), extra_drives=offsets)
    assert main(["machine", "check", mf]) == 1
    printed = capsys.readouterr().out
    assert "32-bit position counts" in printed and "NOT ready" in printed
    out = tmp_path / "out"
    assert main(["machine", "record", mf, str(tmp_path / "heave.toml"), "--out", str(out)]) == 2
    assert "32-bit position counts" in capsys.readouterr().err
    assert _powered(e) == []


def test_regression_a_period_of_1e300_ended_in_an_overflow(tmp_path, capsys):
    path = Path(emu.machine_file(str(tmp_path / "m.toml"), "h9-none", period=1e300))
    assert main(["machine", "check", str(path)]) == 2
    assert "`period` must be at most 1 s" in capsys.readouterr().err


def test_regression_padded_tpdos_were_dropped_without_a_word(machine, capsys):
    e, mf = machine({6: emu.Quirks(tpdo_pad_to_8=True)})
    assert main(["machine", "check", mf]) == 2
    err = capsys.readouterr().err
    assert "leg 6's TPDO" in err and "came with 8 bytes" in err
