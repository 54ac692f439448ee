"""The controller driven from Python: the same commands as in the closed-loop simulation, the
supervisor's reactions, and bad input refused."""

from __future__ import annotations

import numpy as np
import pytest

import stewart
from stewart.controller import load_controller
from stewart.scenario import ScenarioError, load_scenario
from stewart.simulate import run

STATES = ["ready", "running", "holding", "stopping", "stopped", "fault"]


def _rotation(rotvec: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(rotvec))
    axis = rotvec / angle if angle > 0 else np.zeros(3)
    q = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    return stewart.quaternion_to_rotation(q)


@pytest.mark.parametrize("method", ["paper", "momentum"])
def test_replaying_a_simulation_through_the_python_controller_gives_its_commands(method):
    # Two paths to the same controller: inside the Rust simulation, and sample by sample from
    # Python on what the simulated drives reported (encoders, currents, velocities).
    sc = load_scenario("paper-1khz").set("duration", 8.5).set("estimator.method", method)
    sc.set("faults", [{"kind": "encoder_glitch", "leg": 2, "at": 3.0, "value": 1e-4}])
    res = run(sc)
    ctl = load_controller(sc)
    col = res.column
    lengths = np.column_stack([col(f"leg_length_{i}_m") for i in range(1, 7)])
    currents = np.column_stack([col(f"current_raw_{i}_a") for i in range(1, 7)])
    rates = np.column_stack([col(f"leg_rate_{i}_m_s") for i in range(1, 7)])
    commands = np.column_stack([col(f"leg_cmd_{i}_m") for i in range(1, 7)])
    ref_pos = np.column_stack([col(f"ref_{a}_m") for a in "xyz"])
    ref_rot = np.column_stack([col(f"ref_r{a}_rad") for a in "xyz"])
    worst = 0.0
    states = []
    for k, t in enumerate(col("time_s")):
        out = ctl.update(
            t,
            lengths[k],
            currents[k],
            rates[k],
            position=ref_pos[k],
            rotation=_rotation(ref_rot[k]),
        )
        worst = max(worst, float(np.abs(out["leg_position_cmd"] - commands[k]).max()))
        states.append(STATES.index(out["state"]))
    assert worst < 1e-9
    assert states == list(col("supervisor_state").astype(int))
    assert [c for _, c, _ in ctl.events()] == [c for _, c, _ in res.events]


def _at_home() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference platform at home, at rest: its home position, leg lengths and currents."""
    platform = stewart.load_platform("reference")
    home_p, home_r = platform.home_position, platform.home_rotation
    lengths = platform.inverse_kinematics(home_p, home_r)["lengths"]
    forces = platform.inverse_dynamics(home_p, home_r, np.zeros(6), np.zeros(6))
    currents = platform.motor_current(forces, np.zeros(6), np.zeros(6))
    return home_p, lengths, currents


def test_the_supervisor_reacts_to_what_python_passes():
    ctl = load_controller("paper-1khz")
    home_p, lengths, currents = _at_home()
    assert ctl.state == "ready" and ctl.period == pytest.approx(1e-3)
    out = ctl.update(0.0, lengths, currents)
    assert out["state"] == "running" and out["ran"]
    np.testing.assert_allclose(out["leg_position_cmd"], lengths, atol=1e-9)
    np.testing.assert_allclose(out["position_measured"], home_p, atol=1e-6)
    bad = currents.copy()
    bad[2] = np.nan
    held = ctl.update(0.001, lengths, bad)
    assert held["state"] == "holding" and not held["ran"] and "wrench_est" not in held
    ctl.request_stop(0.002)
    for k in range(2, 300):
        out = ctl.update(k * 1e-3, lengths, currents)
    assert out["state"] == "stopped"
    ctl.reset(0.3)
    assert ctl.update(0.301, lengths, currents)["state"] == "running"
    causes = [c for _, c, _ in ctl.events()]
    assert causes[:4] == ["reset", "non_finite_input", "stop_request", "stop_complete"]
    assert causes[-1] == "reset"


def test_bad_calls_are_refused_with_the_argument_named():
    ctl = load_controller("paper-1khz")
    z6 = np.zeros(6)
    with pytest.raises(stewart.InputError, match="`leg_lengths` must have shape"):
        ctl.update(0.0, np.zeros(5), z6)
    with pytest.raises(stewart.InputError, match="`rotation`"):
        ctl.update(0.0, np.full(6, 1.7), z6, rotation=np.eye(3) * 2.0)
    with pytest.raises(stewart.InputError, match="`position` must be finite"):
        ctl.update(0.0, np.full(6, 1.7), z6, position=[0.0, np.nan, 1.6])
    sc = load_scenario("paper-1khz").set("impedance.mass", [-1.0] * 6)
    with pytest.raises(stewart.ParameterError, match="impedance"):
        load_controller(sc)
    sc = load_scenario("paper-1khz").set("supervisor.stop_time", float("nan"))
    with pytest.raises(ScenarioError, match="supervisor.stop_time"):
        load_controller(sc)


def test_regression_a_missing_leg_rates_read_as_legs_at_rest_by_the_estimator():
    # With accelerations from the drives' velocities, leg_rates left out were zeros: every
    # motion read as a force, and an outside plant's loop stopped at the first sample.
    ctl = load_controller("paper")
    z6 = np.zeros(6)
    with pytest.raises(stewart.InputError, match="leg_rates: required"):
        ctl.update(0.0, np.full(6, 1.7), z6)
    # The paper's differenced positions do without them.
    load_controller("paper-1khz").update(0.0, np.full(6, 1.7), z6)


def test_the_sample_a_force_limit_stops_on_says_what_tripped_it():
    # The stopping sample's controller output is refused (`ran` false, no `wrench_est`): the
    # estimate that tripped the limit comes as `stop_wrench`.
    platform = stewart.load_platform("reference")
    hp, hr = platform.home_position, platform.home_rotation
    legs = platform.inverse_kinematics(hp, hr)["lengths"]
    z6 = np.zeros(6)
    held = platform.motor_current(platform.inverse_dynamics(hp, hr, z6, z6), z6, z6)
    ctl = load_controller("paper-1khz", platform)
    for k in range(300):
        pushed = held + (0.6 if k >= 100 else 0.0)  # a load well beyond the 140 N limit
        out = ctl.update(k * ctl.period, legs, pushed, z6, position=hp, rotation=hr)
        if out["state"] == "stopping":
            break
    assert out["state"] == "stopping" and not out["ran"] and "wrench_est" not in out
    assert np.linalg.norm(out["stop_wrench"][:3]) > 140.0
    assert [e for e in ctl.events() if e[2] == "stopping"][0][1] == "contact_force_limit"


def test_a_time_that_is_not_finite_is_refused_naming_it():
    ctl = load_controller("paper-1khz")
    with pytest.raises(stewart.InputError, match="`time` must be finite"):
        ctl.update(float("nan"), np.full(6, 1.7), np.zeros(6), np.zeros(6))


def test_stewart_replay_of_a_recording_gives_the_simulated_commands(tmp_path, capsys):
    # The simulation writes what its machine measured (recording.csv); replaying that file
    # through the controller gives what the controller in the loop commanded, up to the
    # file's 12 significant digits.
    from stewart.cli import main
    from stewart.simulate import write_outputs

    sc = load_scenario("paper-1khz").set("duration", 8.5)
    res = run(sc)
    write_outputs(res, tmp_path / "sim", plots=False)
    out = tmp_path / "replay.csv"
    rc = main(
        [
            "replay",
            str(tmp_path / "sim" / "recording.csv"),
            "--scenario",
            "paper-1khz",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    commands = np.column_stack([res.column(f"leg_cmd_{i}_m") for i in range(1, 7)])
    assert np.abs(data[:, 1:7] - commands).max() < 1e-7
    np.testing.assert_array_equal(data[:, -1], res.column("supervisor_state"))
    text = capsys.readouterr().out
    assert "8501 of 8501 samples running" in text and "largest command - measured" in text


def test_a_replay_at_the_wrong_period_is_refused(tmp_path):
    from stewart.recording import Recording
    from stewart.replay import replay

    t = np.arange(10) * 0.02
    rec = Recording(t, np.full((10, 6), 1.7), np.full((10, 6), 0.5))
    with pytest.raises(stewart.InputError, match="median interval is 0.02 s"):
        replay(load_controller("paper-1khz"), rec)


def test_a_replay_without_leg_rates_for_a_controller_that_needs_them_is_refused_naming_them():
    from stewart.recording import Recording
    from stewart.replay import replay

    t = np.arange(10) * 0.02
    rec = Recording(t, np.full((10, 6), 1.7), np.full((10, 6), 0.5))
    ctl = load_controller("paper")
    assert ctl.needs_leg_rates and not load_controller("paper-1khz").needs_leg_rates
    with pytest.raises(stewart.InputError, match="no leg_rate_1..6 columns"):
        replay(ctl, rec)


def test_a_drive_at_its_current_limit_is_reported_as_in_the_simulation():
    # The Python Controller's report_current_limit, as the simulation reports a saturated drive:
    # the event, the sample still runs, five in a row stop.
    ctl = load_controller("paper-1khz")
    _, lengths, currents = _at_home()
    ctl.update(0.0, lengths, currents)
    legs = [False, False, True, False, False, np.bool_(True)]
    ctl.report_current_limit(legs)
    assert ctl.update(0.001, lengths, currents)["ran"]
    assert ctl.events()[-1] == (pytest.approx(0.001), "current_limit", "running")
    for k in range(2, 7):
        ctl.report_current_limit(legs)
        out = ctl.update(k * 1e-3, lengths, currents)
    assert out["state"] in ("stopping", "stopped")  # at rest the stop is complete at once
    causes = [c for _, c, _ in ctl.events()]
    assert causes[causes.index("current_limit") :][:2] == ["current_limit", "persistent_fault"]


@pytest.mark.parametrize(
    "legs, error, says",
    [
        ([True] * 5, stewart.InputError, "`legs` must be six True or False"),
        ([True] * 7, stewart.InputError, "`legs` must be six True or False"),
        ([1, 0, 0, 0, 0, 0], stewart.ArgumentTypeError, r"`legs\[0\]` must be True or False"),
        ("TTTTTT", stewart.ArgumentTypeError, "`legs` must be six True or False"),
        (3, stewart.ArgumentTypeError, "`legs` must be six True or False"),
        ({1: True}, stewart.ArgumentTypeError, "`legs` must be six True or False.*got dict"),
    ],
)
def test_report_current_limit_refuses_what_is_not_six_flags(legs, error, says):
    with pytest.raises(error, match=says):
        load_controller("paper-1khz").report_current_limit(legs)
