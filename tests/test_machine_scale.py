"""Defaults that follow the machine (``controller::machine_scale``), on machines unlike the
reference platform: the platform files of ``benches/machines/`` in the closed loop of
``benches/bench_unseen_machines.py`` (the same scenarios, imported, not copied)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import load_bench

ROOT = Path(__file__).resolve().parents[1]


BENCH = load_bench("bench_unseen_machines")


def test_a_small_machines_push_is_felt_and_not_learnt_as_an_offset(tmp_path: Path) -> None:
    """Regression: on a 3 kg hexapod a 10 N push never reached the reference platform's 30 N
    freeze level, so the adaptation learnt it as an offset while it lasted: the platform gave
    way by 43 % of the push's travel and read -5 N once it ended (1 kHz, paper method)."""
    new = BENCH.measure("micro", 1e-3, "paper", False, False, tmp_path)
    old = BENCH.measure("micro", 1e-3, "paper", False, True, tmp_path)
    assert not new["stops"]
    assert abs(new["x"]) < 5.0 and abs(new["z"]) < 10.0, new
    assert new["false"] < 2.0
    assert old["x"] < -30.0, old


def test_a_heavy_machines_free_motion_is_not_read_as_contact(tmp_path: Path) -> None:
    """Regression: on a 1.2 t simulator the reference platform's 10 N contact level and 30 N
    freeze level sat inside the estimate's model error in free motion: contact was flagged in
    most of it and the adaptation hardly ran."""
    new = BENCH.measure("simulator", 1e-3, "paper", False, False, tmp_path)
    old = BENCH.measure("simulator", 1e-3, "paper", False, True, tmp_path)
    assert not new["stops"]
    assert new["false"] < 2.0 and new["free_z"] < 5.0, new
    assert abs(new["x"]) < 5.0 and abs(new["z"]) < 5.0, new
    assert old["false"] > 20.0, old


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_a_push_is_felt_along_its_whole_direction_on_the_half_size_reference(
    tmp_path: Path, method: str
) -> None:
    """Regression: at 50 Hz on the reference layout at half size the push's z share (-25 N)
    stayed below the z axis' deadband (three sigmas, 35 N: the legs are steep, fz is four
    times noisier than fx) while x opened: z moved 87-100 % less than the push's second-order
    response with the paper and Kalman methods. One contact now opens every axis."""
    new = BENCH.measure("half", 0.02, method, False, False, tmp_path)
    assert not new["stops"]
    assert abs(new["z"]) < 15.0 and abs(new["x"]) < 10.0, new


def test_the_machine_scale_and_its_defaults_are_shown_and_recorded(tmp_path: Path) -> None:
    """The scales and the defaults on them, as the core resolves them (a hostile reviewer
    could check them only by behaviour): ``Platform.machine_scale``, ``stewart info`` and the
    run's ``run.json``."""
    import json

    import stewart
    from stewart.cli import main

    ref = stewart.load_platform("reference").machine_scale()
    assert (ref["force_n"], ref["contact_threshold_n"], ref["freeze_force_n"]) == (20.0, 10.0, 30.0)
    assert ref["contact_force_limit_n"] == 140.0 and abs(ref["moment_limit_n_m"] - 100.0) < 1e-9
    micro = stewart.load_platform(ROOT / "benches" / "machines" / "micro.toml").machine_scale()
    assert micro["force_n"] == 5.0 and micro["speed_m_s"] == 0.02
    assert micro["contact_threshold_n"] == 2.5 and micro["min_speed_m_s"] == 0.01 * 0.02
    out = tmp_path / "run"
    sc = tmp_path / "s.toml"
    sc.write_text(
        (ROOT / "scenarios" / "paper-1khz.toml")
        .read_text()
        .replace(
            'platform = "../presets/reference.toml"',
            f'platform = "{ROOT / "benches" / "machines" / "micro.toml"}"',
        )
        .replace("duration = 15.0", "duration = 0.05")
        .replace("offset = 1.6, amplitude = 0.2", "offset = 0.2, amplitude = 0.01")
    )
    assert main(["simulate", str(sc), "--out", str(out), "--no-plots", "--quiet"]) == 0
    assert json.loads((out / "run.json").read_text())["machine_scale"] == micro
