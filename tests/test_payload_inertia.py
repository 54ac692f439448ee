"""A payload the platform file does not know: its weight is in the start tare, its inertia
(``controller::load_inertia::LoadInertia``, a mass per base axis fitted in free motion) joins
the estimate. On the 1.2 t simulator of ``benches/bench_unseen_machines.py`` (the scenarios
imported, not copied), and without a start tare on ``scenarios/paper-1khz.toml``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import load_bench

from stewart.scenario import load_scenario
from stewart.simulate import column_unit, run

ROOT = Path(__file__).resolve().parents[1]


BENCH = load_bench("bench_unseen_machines")
ONLY_PAYLOAD = {
    "mismatch.friction_scale": 1.0,
    "mismatch.torque_constant_scale": 1.0,
    "mismatch.current_offset": [0.0] * 6,
}


def _measure(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, method: str, sets: dict[str, Any]
) -> dict[str, Any]:
    """The simulator's harder case at 1 kHz with `sets` on its scenario."""
    load = BENCH.load_scenario

    def patched(path: str) -> Any:
        sc = load(path)
        for key, value in sets.items():
            sc.set(key, value)
        return sc

    monkeypatch.setattr(BENCH, "load_scenario", patched)
    return BENCH.measure("simulator", 1e-3, method, True, False, tmp_path)


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_regression_an_unknown_payload_stopped_the_heavy_machine_at_its_push(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, method: str
) -> None:
    """Regression: 180 kg on the 1.2 t simulator (its file knows none of it), the start tare
    taking its weight, and a 600 N push: the estimate read the payload's inertia as a push
    against every acceleration, a virtual mass nearly the impedance's 200 kg; the push loop
    rang at 20 Hz until the contact force limit stopped the machine."""
    new = _measure(monkeypatch, tmp_path, method, ONLY_PAYLOAD)
    # The bug's setting: no inertia, and the learnt friction applied at every speed (with the
    # fade beyond the learnt speeds, `adaptation.speed_range`, the Kalman method's run no
    # longer stops even without the inertia: measured, no stop, push x +1.8 %, z +12.9 %).
    old = _measure(
        monkeypatch,
        tmp_path,
        method,
        {
            **ONLY_PAYLOAD,
            "estimator.tare_inertia": False,
            "estimator.adaptation.speed_range": 0.0,
        },
    )
    assert "contact_force_limit" in old["stops"], old
    assert not new["stops"], new
    assert abs(new["x"]) < 5.0 and abs(new["z"]) < 5.0, new
    assert new["free_z"] < 10.0 and new["false"] < 5.0, new


def test_the_harder_heavy_machine_follows_its_push_with_the_payloads_inertia(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The whole harder machine (friction x1.5, the payload, K_t -3 %, current offsets): the
    push's z end was 17.6 % beyond its second-order response, the payload's inertia slowing
    the response to the push."""
    new = _measure(monkeypatch, tmp_path, "paper", {})
    old = _measure(monkeypatch, tmp_path, "paper", {"estimator.tare_inertia": False})
    assert not new["stops"] and not old["stops"]
    assert abs(new["z"]) < 5.0 and abs(new["x"]) < 5.0, new
    assert old["z"] > 15.0, old


def test_the_fitted_inertia_is_the_payloads_along_the_axis_the_motion_excites(
    tmp_path: Path,
) -> None:
    """On the z sine only z is excited: its mass is fitted to the 180 kg payload (the fit
    shrinks it towards none by its prior), x and y take that mass too, and none is more than
    the tare's weight says. Logged per axis."""
    path = tmp_path / "s.toml"
    path.write_text(BENCH.scenario_text("simulator", 1e-3, "paper", True))
    sc = load_scenario(str(path))
    for key, value in ONLY_PAYLOAD.items():
        sc.set(key, value)
    res = run(sc)
    t = res.column("time_s")
    at = int(np.searchsorted(t, 11.9))
    mass = [float(res.column(f"adapt_load_mass_{a}_kg")[at]) for a in "xyz"]
    assert 0.7 * 180.0 < mass[2] <= 1.02 * 180.0, mass
    assert abs(mass[0] - mass[2]) < 0.4 * mass[2] and abs(mass[1] - mass[2]) < 0.4 * mass[2], mass
    # The same at the end of the run as the adaptation's dict, as Controller.adaptation.
    assert np.array_equal(
        res.adaptation()["load_mass"],
        [res.column(f"adapt_load_mass_{a}_kg")[-1] for a in "xyz"],
    )
    # In kilograms in the CSV header (a suffix the unit table did not know read as "1").
    assert column_unit("adapt_load_mass_z_kg") == "kg"
    # Before the warm-up's end nothing is fitted.
    assert float(res.column("adapt_load_mass_z_kg")[int(np.searchsorted(t, 4.0))]) == 0.0


def test_without_a_start_tare_there_is_no_load_inertia() -> None:
    """No tare, no weight found: the columns stay zero and the run is the same with the
    setting on or off."""
    sc = load_scenario(str(ROOT / "scenarios" / "paper-1khz.toml")).set("duration", 3.0)
    on = run(sc)
    off = run(sc.set("estimator.tare_inertia", False))
    for a in "xyz":
        assert np.all(on.column(f"adapt_load_mass_{a}_kg") == 0.0)
    assert np.array_equal(on.column("est_fx_n"), off.column("est_fx_n"))
