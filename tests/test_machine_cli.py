"""`stewart machine`: the whole bring-up path against simulated drives over the virtual bus.

check -> enable -> record -> identify -> run with a push -> stop, then a run with a fault
injected into one drive (it stops, records the drive's code, does not re-enable), then the
operator's reset: every step as a user types it, on six simulated CiA 402 drives at 100 Hz (the
recording at 200 Hz), with real SDO, PDO, NMT and SYNC frames. No timing assertions.
"""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("canopen")
pytest.importorskip("can")

import stewart  # noqa: E402
from stewart.cli import main  # noqa: E402
from stewart.recording import read_recording  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
_channels = itertools.count()


def machine_file(tmp_path: Path) -> Path:
    """machines/sim.toml on its own virtual channel, with a CI machine's watchdogs."""
    text = (ROOT / "machines" / "sim.toml").read_text(encoding="utf-8")
    text = text.replace('channel = "stewart-sim"', f'channel = "cli-{next(_channels)}"')
    text = text.replace("watchdog_periods = 5", "watchdog_periods = 100")
    text = text.replace("max_missed_cycles = 2", "max_missed_cycles = 5")
    path = tmp_path / "machine.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """`stewart machine record` of machines/excitation.toml at 200 Hz: its folder and output.

    At 200 Hz: identify differences accelerations, and refuses 100 Hz (its residual is then
    above the noise).
    """
    import contextlib
    import io

    tmp = tmp_path_factory.mktemp("record")
    m = str(machine_file(tmp))
    rec = tmp / "rec"
    trajectory = str(ROOT / "machines" / "excitation.toml")
    argv = ["machine", "record", m, trajectory, "--out", str(rec), "--sim", "--period", "0.005"]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(argv) == 0
    return rec, out.getvalue()


def test_the_bring_up_path_from_check_to_a_push(
    tmp_path: Path, capsys, recorded: tuple[Path, str]
) -> None:
    m = str(machine_file(tmp_path))
    assert main(["machine", "check", m, "--sim"]) == 0
    out = capsys.readouterr().out
    assert "nothing moved; ready to enable" in out and "switch_on_disabled" in out
    assert out.count("product 0x53544557") == 6

    assert main(["machine", "enable", m, "--sim", "--duration", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "enabled   at" in out and "disabled  (disabled)" in out

    # record (the fixture's): position mode along the trajectory, then the controlled stop.
    rec, out = recorded
    trajectory = str(ROOT / "machines" / "excitation.toml")
    assert "enabled   position mode" in out and "stopped" in out
    recording = read_recording(rec / "recording.csv")
    assert recording.reference is not None and recording.leg_rates is not None
    # 0.5-10 s at 200 Hz: the settling and the stop are left out.
    assert len(recording.time) > 1850 and 0.5 <= recording.time[0] and recording.time[-1] < 10.0
    spread = np.ptp(recording.leg_lengths, axis=0)
    assert np.all(spread > 0.02), spread  # every leg moved
    record = json.loads((rec / "run.json").read_text())
    assert record["mode"] == "position" and record["fault"] is None

    # identify calibrates from it: the simulated machine's current offsets (+-0.05 A) found.
    cal = tmp_path / "calibrated.toml"
    assert main(["identify", str(rec / "recording.csv"), "--out", str(cal)]) == 0
    assert "[calibration]" in cal.read_text()
    offsets = stewart.load_platform(cal).parameters()["calibration"]["current_offset"]
    assert np.allclose(offsets, [0.05, -0.05, 0.05, -0.05, 0.05, -0.05], atol=0.02), offsets
    # and `stewart replay` reads it.
    replayed = tmp_path / "replayed.csv"
    argv = ["replay", str(rec / "recording.csv"), "--scenario", trajectory]
    assert main([*argv, "--out", str(replayed), "--platform", "reference"]) == 0
    capsys.readouterr()

    run = tmp_path / "run"
    push = str(ROOT / "machines" / "push.toml")
    assert main(["machine", "run", m, push, "--out", str(run), "--sim"]) == 0
    out = capsys.readouterr().out
    assert "stop_request -> stopping" in out and "stop_complete -> stopped" in out
    with open(run / "log.csv", newline="") as f:
        header = next(csv.reader(f))
    assert header[:2] == ["time_s [s]", "ref_x_m [m]"] and "est_fx_n [N]" in header
    log = np.loadtxt(run / "log.csv", delimiter=",", skiprows=1)
    names = [h.split(" ")[0] for h in header]
    sim_t, true_x = log[:, names.index("sim_time_s")], log[:, names.index("true_x_m")]
    k = int(np.flatnonzero(sim_t < 2.5 - 1e-9)[-1])
    assert true_x[k] > 0.15  # it yielded (the comparison with simulate: test_machine_loop)
    # The machine's run folder is one the view and the exports read (its platform from the
    # machine file, its orientations logged), as a simulation's is.
    pytest.importorskip("mcap")
    from mcap.reader import make_reader

    assert main(["export", str(run), "--mcap", str(tmp_path / "run.mcap")]) == 0
    with open(tmp_path / "run.mcap", "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert "/platform/wrench_estimated" in topics and "/tf" in topics
    # Its events and its stop are there; no applied wrench (a machine does not know it); its
    # machine file resolved, for a view from any folder.
    assert {"/supervisor/events", "/supervisor/state"} <= topics
    assert "/platform/wrench_applied" not in topics
    assert Path(json.loads((run / "run.json").read_text())["machine_file"]).is_absolute()


def test_a_fault_stops_the_run_records_the_code_and_a_reset_is_explicit(
    tmp_path: Path, capsys
) -> None:
    m = str(machine_file(tmp_path))
    run = tmp_path / "run"
    push = str(ROOT / "machines" / "push.toml")
    args = ["machine", "run", m, push, "--out", str(run), "--sim"]
    assert main([*args, "--sim-fault", "4:fault:0x7121@1.0"]) == 1
    out = capsys.readouterr().out
    assert "FAULT     leg 4: drive_fault, error code 0x7121" in out
    assert "drive_fault -> fault" in out
    record = json.loads((run / "run.json").read_text())
    assert record["fault"]["error_code"] == 0x7121 and record["fault"]["leg"] == 4
    assert 0.0 < record["stop_time_s"] <= 0.2
    # The log ends with every drive off and the supervisor in fault: nothing re-enabled.
    log = np.loadtxt(run / "log.csv", delimiter=",", skiprows=1)
    with open(run / "log.csv", newline="") as f:
        names = [h.split(" ")[0] for h in next(csv.reader(f))]
    assert log[-1, names.index("supervisor_state")] == 5  # fault
    # A new process finds the (new) simulated drives healthy: nothing to reset.
    assert main(["machine", "reset", m, "--sim"]) == 0
    assert "nothing to reset" in capsys.readouterr().out


def second_differences(time: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The legs' accelerations by second differences over the (uneven) sample times, m/s^2."""
    h1, h2 = np.diff(time)[:-1, None], np.diff(time)[1:, None]
    v1, v2 = np.diff(x, axis=0)[:-1] / h1, np.diff(x, axis=0)[1:] / h2
    return np.asarray(2 * (v2 - v1) / (h1 + h2))


def record_short(tmp_path: Path, seconds: float, *flags: str) -> Path:
    """`stewart machine record --sim` of machines/excitation.toml cut to ``seconds`` s at 200 Hz.

    ``flags`` are added to the command; it must succeed. Returns the run's folder.
    """
    text = (ROOT / "machines" / "excitation.toml").read_text(encoding="utf-8")
    trajectory = tmp_path / "excitation.toml"
    trajectory.write_text(text.replace("duration = 10.0", f"duration = {seconds}"), "utf-8")
    rec = tmp_path / "rec"
    argv = ["machine", "record", str(machine_file(tmp_path)), str(trajectory), "--sim"]
    assert main([*argv, "--out", str(rec), "--period", "0.005", *flags]) == 0
    return rec


def test_a_recording_with_late_drive_answers_holds_only_fresh_samples(
    tmp_path: Path, capsys
) -> None:
    # Issue 12: under load the simulated drives answered some SYNCs after the next one went
    # out, and those answers were recorded at the next SYNC's time (one period off: identify
    # refused the recording). Four drives answer late on purpose here: the recording holds
    # each sample at its SYNC's time, those cycles left out, and the log and run.json say so.
    late = ["2:late:3@1.0", "5:late:3@1.0", "1:late:2@1.6", "3:late:1@2.2", "6:late:2@2.5"]
    rec = record_short(tmp_path, 3.0, *(a for f in late for a in ("--sim-fault", f)))
    out = capsys.readouterr().out
    # Each sample at its SYNC's time: the legs' accelerations stay those of the trajectory (a
    # sample one period old at a later time is a spike of v / period, about 30 m/s^2).
    recording = read_recording(rec / "recording.csv")
    acc = second_differences(recording.time, recording.leg_lengths)
    assert np.max(np.abs(acc)) < 3.0, np.max(np.abs(acc))
    # The cycles without every drive's fresh answer are marked in the log and left out.
    log = np.loadtxt(rec / "log.csv", delimiter=",", skiprows=1)
    with open(rec / "log.csv", newline="") as f:
        names = [h.split(" ")[0] for h in next(csv.reader(f))]
    answered = log[:, names.index("drives_answered")]
    legs = log[:, [names.index(f"leg_length_{i}_m") for i in range(1, 7)]]
    assert np.array_equal(answered < 6, np.any(np.isnan(legs), axis=1))
    incomplete = log[answered < 6, names.index("time_s")]
    assert not np.any(np.isin(np.round(recording.time, 9), np.round(incomplete, 9)))
    tpdos = json.loads((rec / "run.json").read_text())["tpdos"]
    assert tpdos["stale_frames"] >= 3 * (3 + 3 + 2 + 1 + 2), tpdos  # three TPDOs a drive
    assert tpdos["cycles_incomplete"] >= 3 + 2 + 1 + 2, tpdos
    assert np.sum(log[:, names.index("stale_tpdos")]) == tpdos["stale_frames"]
    assert "late TPDOs dropped as stale); not in recording.csv" in out


def test_regression_a_late_answer_at_start_up_read_as_a_moment_and_stopped(
    tmp_path: Path, capsys
) -> None:
    # The platform, at rest, joins the excitation in its first tenths of a second; one drive
    # answering late at 0.005 s made the sample after the held one span two periods while the
    # drives' currents cover the last only, which in that acceleration read as over 100 N m:
    # moment_x_limit at 0.015 s (3 runs in 3). The estimators start their differences again
    # there and hold the last estimate meanwhile.
    rec = record_short(tmp_path, 1.0, "--settle", "0.2", "--sim-fault", "1:late:1@0.005")
    events = json.loads((rec / "run.json").read_text())["supervisor_events"]
    # (A drive at its current limit in the start's transient is recorded, since the master
    # passes statusword bit 11 on, and runs: not a stop.)
    limits = [e for e in events if e["cause"].endswith("_limit") and e["cause"] != "current_limit"]
    assert not limits, events
    assert [e["cause"] for e in events if e["state"] == "stopping"] == ["stop_request"], events
    capsys.readouterr()


MOVE = """
description = "one point-to-point move, 0.38 m/s of leg"
platform = "reference"
duration = 1.5
[controller]
period = 0.01
compliance = false
[[reference.moves]]
start = 0.2
duration = 0.8
to = [0.1, -0.05, 1.7, 0.0, 0.05, 0.0]
[impedance]
mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
damping = [300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
stiffness = [500.0, 500.0, 500.0, 500.0, 500.0, 500.0]
"""


def test_machine_run_checks_a_scenarios_moves_against_the_machine_files_limits(
    tmp_path: Path, capsys
) -> None:
    # The move passes the platform file's 0.5 m/s (the simulation runs it) and not
    # machines/sim.toml's 0.3 m/s: refused before the drives are enabled, naming the layer.
    m = machine_file(tmp_path)
    move = tmp_path / "move.toml"
    move.write_text(MOVE, encoding="utf-8")
    assert main(["simulate", str(move), "--out", str(tmp_path / "sim")]) == 0
    capsys.readouterr()
    assert main(["machine", "run", str(m), str(move), "--out", str(tmp_path / "run"), "--sim"]) == 2
    err = capsys.readouterr().err
    assert "reference.moves" in err and "machine file's limits.max_leg_speed" in err, err
    assert not (tmp_path / "run").exists()
    text = m.read_text(encoding="utf-8").replace("max_leg_speed = 0.3 ", "max_leg_speed = 0.45")
    m.write_text(text, encoding="utf-8")
    assert main(["machine", "run", str(m), str(move), "--out", str(tmp_path / "run"), "--sim"]) == 0


def test_a_drive_answering_late_for_longer_than_allowed_is_a_fault_in_run(
    tmp_path: Path, capsys
) -> None:
    # A late answer is stale, not this cycle's: the drive is missing, and after
    # `drives.max_missed_cycles` (5 in this file) the master reports it as not answering.
    m = str(machine_file(tmp_path))
    push = str(ROOT / "machines" / "push.toml")
    argv = ["machine", "run", m, push, "--out", str(tmp_path / "run"), "--sim"]
    assert main([*argv, "--sim-fault", "2:late:8@1.0"]) == 1
    out = capsys.readouterr().out
    assert "FAULT     leg 2: no_response, error code 0x8130" in out


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (
            ["machine", "check", "absent.toml", "--sim"],
            "MachineFileError: absent.toml: cannot read",
        ),
        (["machine", "enable", "M", "--sim", "--duration", "-1"], "--duration must be"),
        (["machine", "run", "M", "push", "--out", "o"], "controller.period"),
        (
            ["machine", "run", "M", "P", "--out", "o", "--sim-fault", "1:silent@0"],
            "only with --sim",
        ),
    ],
)
def test_bad_input_is_refused_naming_it(tmp_path: Path, capsys, argv, match) -> None:
    m = str(machine_file(tmp_path))
    argv = [
        m if a == "M" else str(ROOT / "machines" / "push.toml") if a == "P" else a for a in argv
    ]
    argv = [str(tmp_path / a) if a == "o" else a for a in argv]
    assert main(argv) == 2
    assert match in capsys.readouterr().err


def test_a_bad_sim_fault_is_a_usage_error(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit):
        main(["machine", "run", "m", "p", "--out", "o", "--sim-fault", "7:melt@1"])
    assert "LEG:KIND[:VALUE]@TIME" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["machine", "run", "m", "p", "--out", "o", "--sim-fault", "2:late:0@1"])
    assert "late takes 1-1000 SYNCs" in capsys.readouterr().err


def test_run_refuses_an_output_folder_holding_its_machine_file(tmp_path: Path, capsys) -> None:
    m = machine_file(tmp_path)
    push = str(ROOT / "machines" / "push.toml")
    assert main(["machine", "run", str(m), push, "--out", str(tmp_path), "--sim", "--force"]) == 2
    assert "OutputError" in capsys.readouterr().err
    assert m.is_file()


def test_regression_the_simulated_drives_left_out_the_scenario_s_stribeck_friction(
    tmp_path: Path,
) -> None:
    # `SimulatedCia402Drives` built the scenario's machine without its Stribeck rise: `stewart
    # machine record --sim` recorded the same currents at ratio 1 and 10 (found by a hostile
    # review). Now its plant takes it as the simulation's does (`Scenario::plant_stribeck`):
    # at ratio 3 and a Stribeck velocity far above the motion's (the whole Coulomb friction
    # raised), the recorded currents are larger along the motion.
    import contextlib
    import io

    text = (ROOT / "machines" / "excitation.toml").read_text(encoding="utf-8")
    text = text.replace("duration = 10.0", "duration = 2.0")
    currents = {}
    for ratio in (1.0, 3.0):
        trajectory = tmp_path / f"e{ratio}.toml"
        trajectory.write_text(
            text.replace(
                "[mismatch]", f"[mismatch]\nstribeck_ratio = {ratio}\nstribeck_velocity = 10.0"
            ),
            encoding="utf-8",
        )
        rec = tmp_path / f"rec{ratio}"
        argv = ["machine", "record", str(machine_file(tmp_path)), str(trajectory)]
        argv += ["--out", str(rec), "--sim", "--period", "0.005"]
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(argv) == 0
        currents[ratio] = read_recording(rec / "recording.csv")
    a, b = currents[1.0], currents[3.0]
    n = min(len(a.time), len(b.time))
    assert a.leg_rates is not None
    rates = a.leg_rates[:n]
    extra = b.currents[:n] - a.currents[:n]
    # Coulomb 30 N (the file's 20 x 1.5) times 3: 60 N more along the motion, 0.11 A at
    # 537 N/A over K_t 0.97; at least half of it where the legs move.
    moving = np.abs(rates) > 0.01
    assert moving.sum() > 100
    assert float(np.mean((extra * np.sign(rates))[moving])) > 0.05
