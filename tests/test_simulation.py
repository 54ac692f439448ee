"""The closed loop: the paper's scenario at 1 kHz reproduced within stated tolerances.

Tolerances (docs/paper-scenario.md): the machine has 5 % more friction than the controller's
model, drive dynamics, encoder quantization and current noise, so the estimate is not its own
equations. Seeds differ from the shipped scenario's.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import stewart
from stewart.scenario import ScenarioError, load_scenario
from stewart.simulate import format_summary, run, write_outputs


@pytest.fixture(scope="module")
def paper_1khz():
    sc = load_scenario("paper-1khz").set("plant.seed", 11)
    return run(sc)


def test_x_yields_along_the_push_as_the_admittance_says(paper_1khz):
    push = paper_1khz.summary["pushes"][0]
    assert push["x_expected_m"] == pytest.approx(0.195, abs=1e-3)
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], abs=0.01)


def test_z_yields_down_within_the_friction_mismatch(paper_1khz):
    push = paper_1khz.summary["pushes"][0]
    assert push["z_expected_m"] == pytest.approx(-0.097, abs=1e-3)
    # 5 % unmodelled friction biases fz by ~10 N while z moves: 0.035 m allowed.
    assert push["z_deviation_m"] == pytest.approx(push["z_expected_m"], abs=0.035)


def test_platform_returns_after_release(paper_1khz):
    r = paper_1khz.summary["return"]
    assert abs(r["x_final_deviation_m"]) < 0.005
    assert abs(r["z_final_deviation_m"]) < 0.03


def test_estimate_tracks_the_applied_wrench(paper_1khz):
    e = paper_1khz.summary["estimate_during_contact"]
    assert e["fx_rms_n"] < 15.0 and abs(e["fx_bias_n"]) < 6.0
    assert e["fz_rms_n"] < 20.0 and abs(e["fz_bias_n"]) < 10.0


def test_position_tracking_outside_contact_is_sub_millimetre(paper_1khz):
    o = paper_1khz.summary["outside_contact"]
    for a in "xz":
        assert o["servo_tracking_rms_m"][a] < 1e-4
        assert o["servo_tracking_max_m"][a] < 5e-4


def test_no_leg_limit_and_no_controller_failure(paper_1khz):
    legs = paper_1khz.summary["legs"]
    assert not legs["limit_reached"]
    assert legs["clamped_samples"] == 0 and legs["controller_failures"] == 0


@pytest.mark.parametrize("method", ["momentum", "kalman"])
def test_the_observers_run_in_the_loop_and_yield_as_the_paper_estimator(method):
    # The observers need no differentiated accelerations; in the loop they yield as the paper's
    # estimator does (same friction mismatch, same noise) and the platform returns.
    sc = load_scenario("paper-1khz").set("plant.seed", 11).set("estimator.method", method)
    res = run(sc)
    push = res.summary["pushes"][0]
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], abs=0.01)
    assert abs(res.summary["return"]["x_final_deviation_m"]) < 0.005
    assert res.summary["estimate_during_contact"]["fx_rms_n"] < 15.0
    assert np.isnan(res.column("current_filtered_1_a")).all()  # the paper estimator's own outputs
    assert set(np.unique(res.column("supervisor_state"))) == {1}


@pytest.mark.parametrize("method, bound", [("paper", 30.0), ("momentum", 30.0), ("kalman", 60.0)])
def test_regression_the_estimate_starts_without_a_spike_at_8khz(method, bound):
    # The paper filter's residual started with the gain of a fresh filter (about 1/2): at
    # 8 kHz the first samples' current noise read as 130 N and tripped the 140 N contact limit.
    # The Kalman filter's 1000 N prior did the same (270 N); with the unloaded prior it was 74 N,
    # and with the momentum variance measured instead of 1e-6, 27 N. With the contact gate
    # (the admittance no longer moved by the first samples' noise) the Kalman start reads 46 N
    # at sample 9: the bound keeps the 74 N and 270 N failures out.
    sc = load_scenario("paper-1khz").set("controller.period", 1.25e-4).set("plant.step", 6.25e-5)
    sc.set("estimator.accelerations", "drive_velocities").set("estimator.method", method)
    res = run(sc.set("duration", 0.1))
    force = np.linalg.norm(
        np.column_stack([res.column(f"est_{a}_n") for a in ("fx", "fy", "fz")]), axis=1
    )
    assert np.nanmax(force) < bound
    assert set(np.unique(res.column("supervisor_state"))) == {1}


def test_pure_position_mode_does_not_yield():
    sc = load_scenario("paper-1khz").set("controller.compliance", False).set("duration", 9.0)
    res = run(sc)
    assert abs(res.summary["pushes"][0]["x_deviation_m"]) < 1e-3


def test_paper_50hz_as_shipped_yields_and_returns():
    # The paper's own period, with accelerations from the drives' velocities (scenario comment).
    res = run(load_scenario("paper").set("plant.seed", 5))
    push = res.summary["pushes"][0]
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], abs=0.02)
    assert push["z_deviation_m"] == pytest.approx(push["z_expected_m"], abs=0.035)
    assert abs(res.summary["return"]["x_final_deviation_m"]) < 0.005
    assert res.summary["outside_contact"]["servo_tracking_max_m"]["z"] < 5e-4
    assert not res.summary["legs"]["limit_reached"]


def test_positions_at_50hz_with_m20_oscillates_but_m100_does_not():
    # Pins the finding of docs/paper-scenario.md: second differences of positions at 50 Hz
    # misread the drives' own dynamics by more than the 20 kg virtual mass. The loop is
    # unstable; with the gate open (no deadband) it oscillates from the start.
    sc = load_scenario("paper").set("estimator.accelerations", "positions").set("duration", 5.0)
    sc.set("estimator.noise_sigmas", 0.0).set("estimator.wrench_deadband", [0.0] * 6)
    unstable = run(sc)
    # It stops on the contact limit within 0.2 s (the summary's free-motion figures leave out
    # the samples from the stop on, so the oscillation shows as the stop).
    stops = [(t, c) for t, c, state in unstable.events if state == "stopping"]
    assert stops and stops[0][0] < 0.5 and stops[0][1].endswith("_limit"), unstable.events
    stable = run(sc.copy().set("impedance.mass", [100.0] * 6))
    assert stable.summary["outside_contact"]["servo_tracking_max_m"]["z"] < 1e-3


def test_the_gate_hides_the_50hz_positions_instability_only_until_a_push():
    # With the gate at its defaults the unstable loop is quiet in free motion (the gate passes
    # nothing below three sigma, so the oscillation does not start), but the push opens the
    # gate and it oscillates until the contact limit stops it: the gate is no cure.
    sc = load_scenario("paper").set("estimator.accelerations", "positions")
    quiet = run(sc.copy().set("duration", 5.0))
    assert quiet.summary["outside_contact"]["servo_tracking_max_m"]["z"] < 1e-3
    pushed = run(sc)
    causes = [e["cause"] for e in pushed.summary["supervisor_events"]]
    assert "contact_force_limit" in causes


def test_quarter_millisecond_period_yields_as_at_1khz():
    sc = (
        load_scenario("paper-1khz")
        .set("controller.period", 0.00025)
        .set("plant.step", 0.000025)
        .set("duration", 8.5)
        .set("plant.seed", 3)
    )
    res = run(sc)
    push = res.summary["pushes"][0]
    assert push["x_deviation_m"] == pytest.approx(push["x_expected_m"], abs=0.01)
    assert res.summary["outside_contact"]["servo_tracking_max_m"]["x"] < 5e-4


def test_a_wall_stops_the_compliant_platform():
    # A desired wrench of -60 N presses the platform onto a floor 5 cm below home. It stops at
    # the floor; at rest the impedance balances: wall force = |F_d| - K (z_d - z); and the
    # estimate reads the wall's reaction.
    sc = (
        load_scenario("paper-1khz")
        .set("reference.z", {"kind": "constant", "value": 1.6})
        .set("wrench", [])
        .set("impedance.wrench_desired", [0.0, 0.0, -60.0, 0.0, 0.0, 0.0])
        .set(
            "walls",
            [{"point": [0, 0, 1.55], "normal": [0, 0, 1], "stiffness": 2e4, "damping": 2e3}],
        )
        .set("duration", 5.0)
    )
    res = run(sc)
    z = res.column("true_z_m")
    assert z.min() > 1.54
    assert z[-1] == pytest.approx(1.55, abs=0.005)
    wall = res.column("applied_fz_n")[-1000:].mean()
    assert wall == pytest.approx(60.0 - 500.0 * (1.6 - z[-1000:].mean()), abs=5.0)
    assert res.column("est_fz_n")[-1000:].mean() == pytest.approx(wall, abs=5.0)


def test_csv_reference_is_followed(tmp_path):
    t = np.linspace(0.0, 2.0, 201)
    rows = np.column_stack([t, 0.05 * t, 0 * t, 1.6 + 0 * t, 0 * t, 0 * t, 0 * t])
    csv = tmp_path / "ref.csv"
    np.savetxt(csv, rows, delimiter=",", header="time [s],x [m],y,z,phi,theta,psi", comments="")
    sc = load_scenario("paper-1khz").set("reference", {"csv": str(csv)})
    sc.set("wrench", []).set("duration", 2.0)
    res = run(sc)
    assert res.column("ref_x_m")[-1] == pytest.approx(0.1, abs=1e-9)
    # Within the few mm the unmodelled friction lets the admittance drift while moving.
    assert res.column("true_x_m")[-1] == pytest.approx(0.1, abs=5e-3)


def test_outputs_are_written_with_units(tmp_path):
    sc = load_scenario("paper-1khz").set("duration", 0.5)
    res = run(sc)
    files = write_outputs(res, tmp_path)
    names = {p.name for p in files}
    assert {
        "log.csv",
        "run.json",
        "fig5_current.png",
        "fig7_z.png",
        "fig8_displacement.png",
    } <= names
    header = (tmp_path / "log.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s [s]" and "est_fx_n [N]" in header and "contact [1]" in header
    data = np.loadtxt(tmp_path / "log.csv", delimiter=",", skiprows=1)
    assert data.shape == res.data.shape
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["summary"]["samples"] == res.data.shape[0]
    assert record["scenario"]["controller"]["period"] == 0.001


def test_log_columns_as_arrays_and_pandas():
    res = run(load_scenario("paper-1khz").set("duration", 0.2))
    assert res.column("time_s")[-1] == pytest.approx(0.2)
    with pytest.raises(KeyError):
        res.column("nope")
    pd = pytest.importorskip("pandas")
    assert isinstance(res.to_pandas(), pd.DataFrame)


def test_the_log_moved_out_chunk_by_chunk_is_the_log_of_one_advance():
    # The binding moves the core's rows into one array after each advance (the core then
    # writes one chunk's worth of its buffer, not the whole log's pages): uneven chunks, a
    # chunk without a sample, and the log read in between must give the rows of one advance.
    from stewart._core import Simulation, simulation_log_columns

    sc = load_scenario("paper-1khz").set("duration", 0.5).set("plant.seed", 5)
    whole = Simulation(sc.platform(), sc.to_json())
    whole.advance(1.0)
    expected = whole.log()
    assert expected.shape == (501, len(simulation_log_columns()))
    chunked = Simulation(sc.platform(), sc.to_json())
    assert chunked.log().shape == (0, expected.shape[1])
    for until in (0.0, 0.0004, 0.0004, 0.1234, 0.3, 0.3001, 2.0):
        chunked.advance(until)
        part = chunked.log()
        assert part.shape[0] == chunked.progress[0]
        assert np.array_equal(part, expected[: part.shape[0]], equal_nan=True)
    first = chunked.log()
    assert np.array_equal(first, expected, equal_nan=True)
    first[:] = 0.0  # each call gives its own array
    assert np.array_equal(chunked.log(), expected, equal_nan=True)
    # take_log hands the whole log over once the run is done, and leaves none behind.
    taken = chunked.take_log()
    assert np.array_equal(taken, expected, equal_nan=True)
    assert chunked.log().shape == (0, expected.shape[1])
    unfinished = Simulation(sc.platform(), sc.to_json())
    unfinished.advance(0.1)
    with pytest.raises(stewart.InputError, match="not done"):
        unfinished.take_log()


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("duration", -1.0, "duration"),
        ("controller.period", 0.00015, "controller.period"),
        ("impedance.mass", [0.0] * 6, r"impedance\.mass\[x\]"),
        ("impedance.damping", [300.0] * 5, "impedance.damping"),
        ("plant.step", "fast", "plant.step"),
        ("estimator.contact_threshold", -1.0, "estimator.contact_threshold"),
        ("mismatch.friction_scale", -1.0, "mismatch.friction_scale"),
        ("reference.z", {"kind": "wobble"}, "reference.z"),
        ("plant.integrator", "rk45", "plant.integrator"),
        ("plant.integrator", 1, "plant.integrator"),
        ("plant.body_step", 3e-4, "plant.body_step"),
    ],
)
def test_bad_scenarios_name_the_field(field, value, match):
    sc = load_scenario("paper-1khz").set(field, value)
    with pytest.raises(stewart.StewartError, match=match) as info:
        run(sc)
    assert "paper-1khz.toml" in str(info.value)


def test_the_fast_plant_follows_the_fine_one_through_the_python_front_end():
    # Issue 15: "fast" is the default; against "fine" (the reference) on 9 s of paper-1khz with
    # its push, the same seed. With the shipped sensors' quantization the runs part by what a
    # reading one current step (1 mA) or one encoder count apart does (docs/model.md,
    # "Integrators"): millimetres and newtons at most; tests/plant_integrators.rs checks 1e-5 m
    # and 0.1 N with the quantization off.
    sc = load_scenario("paper-1khz").set("duration", 9.0)
    assert "integrator" not in sc.fields.get("plant", {})
    fast, fine = run(sc), run(sc.copy().set("plant.integrator", "fine"))
    pos = ["true_x_m", "true_y_m", "true_z_m"]
    est = ["est_fx_n", "est_fy_n", "est_fz_n"]
    dp = max(float(np.abs(fast.column(c) - fine.column(c)).max()) for c in pos)
    de = max(float(np.nanmax(np.abs(fast.column(c) - fine.column(c)))) for c in est)
    assert dp < 1e-3
    assert de < 1.0
    assert fast.summary["pushes"][0]["x_deviation_m"] == pytest.approx(
        fine.summary["pushes"][0]["x_deviation_m"], abs=1e-3
    )


def test_unknown_scenario_field_is_refused():
    sc = load_scenario("paper-1khz").set("controller.perod", 0.001)
    with pytest.raises(ScenarioError, match="perod"):
        run(sc)


def test_impedance_helpers_round_trip_equation_41():
    wn, xi, z = stewart.impedance_to_second_order(20.0, 300.0, 500.0)
    assert (wn, xi, z) == pytest.approx((5.0, 1.5, 0.002))
    assert stewart.impedance_from_second_order(wn, xi, z) == pytest.approx((20.0, 300.0, 500.0))
    with pytest.raises(stewart.ParameterError, match="natural_frequency"):
        stewart.impedance_from_second_order(0.0, 1.0, 0.002)
    with pytest.raises(stewart.ParameterError, match="impedance.mass"):
        stewart.impedance_to_second_order(-1.0, 300.0, 500.0)


def test_a_sustained_push_to_the_edge_holds_at_the_soft_limit_and_leaves_it_at_once():
    # 400 N down would ask for 0.8 m of compliance; the legs' soft limit (min + 10 mm) stops it
    # at about 0.58 m. With anti-windup the admittance does not integrate past the limit, so the
    # platform starts back the moment the push ends, without oscillating against the limit.
    sc = load_scenario("paper-1khz").set("reference.z", {"kind": "constant", "value": 1.6})
    sc.set("wrench", [{"start": 1.0, "end": 4.0, "value": [0.0, 0.0, -400.0, 0.0, 0.0, 0.0]}])
    sc.set("supervisor.contact_force_limit", 1000.0)  # the default 140 N would stop it first
    res = run(sc.set("duration", 6.0))
    t = res.column("time_s")
    dz = res.column("true_z_m") - res.column("ref_z_m")
    legs = np.column_stack([res.column(f"leg_length_{i}_m") for i in range(1, 7)])
    assert legs.min() > 1.2 + 0.01 - 1e-3  # never past the soft limit (1 mm of servo error)
    assert res.column("clamped")[(t > 2.5) & (t < 4.0)].all()
    k = np.searchsorted(t, [4.0, 4.1, 5.0])
    assert dz[k[1]] > dz[k[0]] + 0.01  # back by more than 1 cm within 0.1 s of the release
    after = dz[k[0] : k[2]]
    assert np.all(np.diff(after) > -2e-4)  # a monotone return: no oscillation


def test_closed_loop_push_above_the_contact_limit_stops_the_platform_in_time():
    sc = load_scenario("paper-1khz").set("reference.z", {"kind": "constant", "value": 1.6})
    sc.set("wrench", [{"start": 1.0, "end": 4.0, "value": [0.0, 0.0, -400.0, 0.0, 0.0, 0.0]}])
    res = run(sc.set("duration", 3.0))
    t = res.column("time_s")
    state = res.column("supervisor_state")
    first_stop = t[np.argmax(state == 3)]  # Stopping
    assert 1.0 < first_stop < 1.05  # the estimate crosses 140 N within 50 ms
    stopped = t[np.argmax(state == 4)]
    assert stopped - first_stop <= 0.2 + 0.002  # speed ramps to zero within the stop time
    legs = np.column_stack([res.column(f"leg_cmd_{i}_m") for i in range(1, 7)])
    assert np.ptp(legs[t > stopped + 0.01], axis=0).max() < 1e-9  # and the commands stay put
    assert res.data.shape[0] == 3001  # the log is complete to the end
    # The supervisor's record names the cause and the state, with its time.
    causes = [(cause, state) for _, cause, state in res.events]
    assert ("contact_force_limit", "stopping") in causes
    assert causes[-1] == ("stop_complete", "stopped")
    assert res.summary["supervisor_events"][-1]["time_s"] == pytest.approx(stopped, abs=0.002)


def test_a_wrench_step_ten_times_the_paper_push_stops_the_platform_within_the_limits():
    # 1000 N along x at once (the paper pushes with 100 N): the contact limit trips as the
    # estimate crosses 140 N, the stop completes in time, and the commands never exceed the
    # rate limits on the way.
    sc = load_scenario("paper-1khz").set("reference.z", {"kind": "constant", "value": 1.6})
    sc.set("wrench", [{"start": 1.0, "end": 3.0, "value": [1000.0, 0.0, 0.0, 0.0, 0.0, 0.0]}])
    res = run(sc.set("duration", 2.0))
    t = res.column("time_s")
    state = res.column("supervisor_state")
    first_stop = t[np.argmax(state == 3)]
    assert 1.0 < first_stop < 1.03
    assert t[np.argmax(state == 4)] - first_stop <= 0.2 + 0.002
    legs = np.column_stack([res.column(f"leg_cmd_{i}_m") for i in range(1, 7)])
    v = np.diff(legs, axis=0) / 1e-3
    assert np.abs(v).max() <= 0.5 * (1 + 1e-9)
    assert np.abs(np.diff(v, axis=0) / 1e-3).max() <= 20.0 * (1 + 1e-6) + 1e-6
    assert ("contact_force_limit", "stopping") in [(c, s) for _, c, s in res.events]


def test_a_jerk_limit_smooths_the_commands_and_the_push_yields_as_without():
    # 50 m/s^3 with 5 m/s^2: a 200-sample average, 99.5 ms of delay at 1 kHz. (It was 100 m/s^3
    # until the momentum observer's current window halved its noise, 2026-12-24: the free run's
    # commands then had jerks of 182 m/s^3, no longer twice the limit.)
    sc = load_scenario("paper-1khz").set("reference.z", {"kind": "constant", "value": 1.6})
    sc.set("supervisor.acceleration_limit", 5.0).set("estimator.method", "momentum")
    # The stop time must cover V / A and the average's length: 0.1 + 0.199 s.
    sc.set("supervisor.jerk_limit", 50.0).set("supervisor.stop_time", 0.3).set("duration", 9.0)
    res = run(sc)
    t = res.column("time_s")
    legs = np.column_stack([res.column(f"leg_cmd_{i}_m") for i in range(1, 7)])
    dt = t[1] - t[0]
    jerk = np.diff(legs, n=3, axis=0) / dt**3
    # Free of the jerk stage the same run has commands with jerks far above the limit.
    free = run(sc.set("supervisor.jerk_limit", None))
    free_legs = np.column_stack([free.column(f"leg_cmd_{i}_m") for i in range(1, 7)])
    assert np.abs(np.diff(free_legs, n=3, axis=0) / dt**3).max() > 2 * 50.0
    assert np.abs(jerk).max() <= 50.0 * (1 + 1e-6) + 1e-3
    # The 100 ms delay does not change where the 100 N push takes the platform.
    k = np.searchsorted(t, 7.999)
    dx = res.column("true_x_m")[k] - res.column("ref_x_m")[k]
    assert dx == pytest.approx(0.1949, abs=0.01)
    assert set(np.unique(res.column("supervisor_state"))) == {1}


def test_scenario_infinities_mean_no_limit_and_nan_is_named():
    sc = load_scenario("paper-1khz").set("duration", 0.2)
    res = run(sc.copy().set("supervisor.jerk_limit", float("inf")))
    assert res.data.shape[0] == 201
    with pytest.raises(ScenarioError, match=r"`supervisor\.jerk_limit`: NaN"):
        run(sc.copy().set("supervisor.jerk_limit", float("nan")))
    with pytest.raises(ScenarioError, match=r"`impedance\.mass\[2\]`: NaN"):
        run(sc.copy().set("impedance.mass", [20.0, 20.0, float("nan"), 20.0, 20.0, 20.0]))


def test_without_the_plausibility_check_an_encoder_glitch_stops_the_platform_safely():
    sc = load_scenario("paper-1khz").set("wrench", []).set("duration", 2.0)
    sc.set("faults", [{"kind": "encoder_glitch", "leg": 4, "at": 1.0, "value": 1e-4}])
    res = run(sc.set("supervisor.measurement_acceleration_limit", float("inf")))
    assert ("contact_force_limit", "stopping") in [(c, s) for _, c, s in res.events]
    glitch = run(sc.set("supervisor.measurement_acceleration_limit", 50.0))
    assert [c for _, c, _ in glitch.events] == ["reset", "implausible_measurement", "reset"]


@pytest.mark.parametrize(
    "fault, state",
    [
        ({"kind": "nan_current", "leg": 3, "start": 1.0, "end": 1.002}, {1, 2}),
        ({"kind": "nan_current", "leg": 3, "start": 1.0, "end": 2.0}, {3, 4}),
        ({"kind": "stuck_current", "leg": 2, "start": 1.0, "end": 2.0}, {1}),
        ({"kind": "current_spike", "leg": 1, "at": 1.0, "value": 5.0}, {1}),
        # One 0.1 mm glitch (100 m/s^2 at 1 kHz) is held back as implausible; the commands
        # coast through it and the platform runs on. (It used to read, twice differenced, as
        # ~10 kN of contact and stop the platform.)
        ({"kind": "encoder_glitch", "leg": 4, "at": 1.0, "value": 1e-4}, {1, 2}),
        ({"kind": "dropout", "start": 1.0, "end": 1.02}, {3, 4}),
        ({"kind": "overrun", "start": 1.0, "end": 1.0015}, {1}),
        ({"kind": "overrun", "start": 1.0, "end": 1.05}, {3, 4}),
        ({"kind": "drive_fault", "at": 1.0}, {5}),
        ({"kind": "stop_request", "at": 1.0}, {3, 4}),
    ],
)
def test_injected_faults_give_their_reaction(fault, state):
    sc = load_scenario("paper-1khz").set("wrench", []).set("duration", 2.5).set("faults", [fault])
    res = run(sc)
    t = res.column("time_s")
    states = set(res.column("supervisor_state")[(t > 1.0) & (t < 2.5)].astype(int))
    assert state & states, (fault, states)
    if 5 in state or 3 in state:
        # Once stopped or faulted it stays so: no automatic re-enable.
        final = int(res.column("supervisor_state")[-1])
        assert final in (4, 5)
    legs = np.column_stack([res.column(f"leg_cmd_{i}_m") for i in range(1, 7)])
    speed = np.abs(np.diff(legs, axis=0)) / 0.001
    assert speed.max() <= 0.5 + 1e-6  # never beyond the rate limit
    assert res.data.shape[0] == 2501


def test_an_unreachable_reference_is_clamped_and_the_platform_stays_inside():
    # A reference 1 m above home: no pose has such legs. Commands stay inside the stroke.
    sc = load_scenario("paper-1khz").set("wrench", []).set("duration", 2.0)
    sc.set("reference.z", {"kind": "ramps", "points": [[0.0, 1.6], [1.0, 2.6]]})
    res = run(sc)
    legs = np.column_stack([res.column(f"leg_cmd_{i}_m") for i in range(1, 7)])
    assert legs.max() <= 2.2 - 0.01 + 1e-12
    assert res.column("clamped")[-500:].all()
    assert res.data.shape[0] == 2001


def test_a_near_singular_pose_stops_the_platform():
    # With the condition limit set below the home pose's (3.5), the pose counts as near-singular.
    sc = load_scenario("paper-1khz").set("wrench", []).set("duration", 1.0)
    res = run(sc.set("supervisor.condition_limit", 3.0))
    state = res.column("supervisor_state")
    assert int(state[-1]) == 4 and 3 in set(state.astype(int))


def test_a_long_run_without_load_keeps_the_estimate_and_the_platform_still():
    # 60 s at rest on the reference platform with its noise: the estimate does not drift and
    # the compliant platform does not wander (stated bound: 5 N mean, 1 cm; measured 6 mm).
    sc = load_scenario("paper-1khz").set("wrench", []).set("duration", 60.0)
    sc.set("reference.z", {"kind": "constant", "value": 1.6}).set("mismatch", {})
    res = run(sc)
    t = res.column("time_s")
    est = np.column_stack([res.column(f"est_{c}_n") for c in ("fx", "fy", "fz")])
    late = t > 50.0
    assert np.abs(est[late].mean(axis=0)).max() < 5.0
    for a in "xyz":
        dev = res.column(f"true_{a}_m") - res.column(f"ref_{a}_m")
        assert np.abs(dev).max() < 1e-2
    assert set(res.column("supervisor_state").astype(int)) == {1}


def test_the_workspace_box_holds_the_compliant_platform_and_releases_it():
    # +100 N along x would yield 0.195 m; a box edge at x = 0.1 m holds it there, and it comes
    # back as soon as the push ends.
    sc = load_scenario("paper-1khz").set("reference.z", {"kind": "constant", "value": 1.6})
    sc.set("controller.workspace_max", [0.1, 1.0, 2.0]).set("duration", 10.0)
    res = run(sc)
    t = res.column("time_s")
    x = res.column("true_x_m")
    assert res.column("comp_x_m").max() <= 0.1 + 1e-9  # the compliant pose never leaves the box
    assert x.max() < 0.1 + 2e-3  # the servo overshoots the sudden stop by ~1.4 mm
    held = (t > 7.0) & (t < 8.0)
    assert np.all(np.abs(x[held] - 0.1) < 2e-3)
    k = np.searchsorted(t, [8.0, 8.1, 8.5])
    assert x[k[1]] < x[k[0]] - 0.002  # leaves the edge at once (the estimate lags ~50 ms)
    assert x[k[2]] < 0.07
    assert abs(x[-1]) < 5e-3


def test_a_tilt_limit_holds_the_platform_under_a_moment():
    sc = load_scenario("paper-1khz").set("reference.z", {"kind": "constant", "value": 1.6})
    sc.set("wrench", [{"start": 1.0, "end": 3.0, "value": [0.0, 0.0, 0.0, 150.0, 0.0, 0.0]}])
    sc.set("controller.max_tilt", 0.1).set("supervisor.contact_force_limit", 1e3)
    # The 150 N m moment is above the default 100 N m moment limit, which would stop it first.
    sc.set("supervisor.wrench_limit", [1e3, 1e3, 1e3, 1e3, 1e3, 1e3])
    res = run(sc.set("duration", 4.0))
    tilt = np.hypot(res.column("true_rx_rad"), res.column("true_ry_rad"))
    assert tilt.max() < 0.1 + 2e-3
    assert tilt.max() > 0.09  # it did reach the limit (150 N m / 500 N m/rad = 0.3 rad)


def test_regression_a_push_the_run_does_not_hold_or_that_overlaps_another_was_compared() -> None:
    # A hostile review: paper-1khz cut to 0.5 s (its push at 6 s, the docs/sweep.md example)
    # reported the last sample's deviation against an expected 0; a push of no length an
    # expected 0 and a settling of 0 s; two overlapping pushes (segments add up) the first's
    # step response alone, a 32 mm "error".
    def pushes(duration: float, wrench: list[dict[str, object]]) -> list[dict[str, object]]:
        sc = load_scenario("paper-1khz").set("duration", duration).set("wrench", wrench)
        return run(sc).summary["pushes"]

    def run_summary_of(duration: float) -> dict[str, object]:
        return run(load_scenario("paper-1khz").set("duration", duration)).summary

    def push(start: float, end: float, fx: float = 50.0) -> dict[str, object]:
        return {"start": start, "end": end, "value": [fx, 0, 0, 0, 0, 0]}

    cut = pushes(0.5, [push(6.0, 8.0)])
    assert cut == [{"start_s": 6.0, "end_s": 8.0, "not_compared": "not in the run"}]
    assert "push 6-8 s: not in the run" in format_summary({**run_summary_of(0.5), "pushes": cut})
    assert pushes(3.0, [push(1.0, 1.0)])[0]["not_compared"] == "of no length"
    assert pushes(3.0, [push(1.0, 5.0)])[0]["not_compared"] == "ends after the run"
    both = pushes(4.0, [push(1.0, 2.0), push(1.5, 2.5)])
    assert [p["not_compared"] for p in both] == ["overlaps another push"] * 2
    assert all("x_expected_m" not in p for p in both)
    # Back to back: the second starts while the platform still yields to the first.
    follow = pushes(4.0, [push(1.0, 2.0), push(2.0, 3.0, 20.0)])
    assert "not_compared" not in follow[0] and follow[1]["not_compared"] == "overlaps another push"
    # Far enough apart (the admittance's slowest time constant is 0.52 s): both compared.
    apart = pushes(8.0, [push(1.0, 2.0), push(5.0, 6.0, 20.0)])
    for p in apart:
        assert "not_compared" not in p
        assert abs(p["x_deviation_m"] - p["x_expected_m"]) < 0.05 * abs(p["x_expected_m"])


def test_regression_the_summary_said_the_push_is_overlaps_another_push() -> None:
    # A hostile review: `stewart simulate tool-push` printed "(no second-order comparison: the
    # push is overlaps another push)"; the reasons that are not an adjective of the push read
    # as sentences of their own now, the others as before.
    summary = run(load_scenario("paper-1khz").set("duration", 0.5)).summary
    reasons = {
        "overlaps another push": "the push overlaps another push",
        "impedance not at the origin on base axes, every axis compliant": (
            "the impedance is not at the origin on base axes, every axis compliant"
        ),
        "ramped": "the push is ramped",
        "applied away from the platform origin": (
            "the push is applied away from the platform origin"
        ),
    }
    for reason, said in reasons.items():
        pushes = [{"start_s": 0.1, "end_s": 0.2, "at_s": 0.199, "not_compared": reason}]
        text = format_summary({**summary, "pushes": pushes})
        assert f"(no second-order comparison: {said})" in text
        assert "is overlaps" not in text and "is impedance" not in text
