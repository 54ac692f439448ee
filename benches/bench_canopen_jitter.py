"""CANopen cycle timing over python-can's virtual bus: six simulated CiA 402 drives, 50-250 Hz.

The master (``stewart.drives.canopen.CanopenDrives``) and six simulated drives
(``stewart.drives.sim``, each a ``canopen.LocalNode``) in one process, on python-can's
``virtual`` interface: real SDO configuration, NMT, then the cycle: SYNC, the 18 TPDOs
answering it, the supervised controller (``stewart.machine.session``'s loop, holding the home
pose), the 12 RPDOs. The cycle is real time here (``receive_window`` 0.7, as on a bus: it does
not wait for late answers), so late TPDOs show as missing cycles.

Reported per rate, over ``--seconds`` s enabled: the quantiles of the SYNC period error (the
interval between two SYNCs minus the period; positive: late), a histogram of it, each TPDO's
arrival after its SYNC, and the cycles in which a drive's TPDOs were
missing (the supervisor holds those samples).

Run: python benches/bench_canopen_jitter.py [--seconds 10] [--rates 50 100 250]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from stewart.controller import load_controller
from stewart.machine import load_machine
from stewart.machine.session import MachineSession, reference_of
from stewart.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
QUANTILES = (0.001, 0.01, 0.5, 0.99, 0.999)
EDGES_US = (-1e9, -1000, -100, -10, 10, 100, 1000, 10_000, 1e9)


def measure(rate: float, seconds: float) -> dict[str, object]:
    """Run the loop at ``rate`` Hz for ``seconds`` s; return the timing figures."""
    machine = load_machine(ROOT / "machines" / "sim.toml")
    period = 1.0 / rate
    machine = dataclasses.replace(
        machine,
        period=period,
        sim_receive_window=0.7,  # real time: late answers are missing, not waited for
        sim_channel=f"jitter-{rate:g}",
        master={**machine.master, "watchdog_periods": 1e6, "max_missed_cycles": 1_000_000},
    )
    scenario = load_scenario(ROOT / "machines" / "push.toml")
    scenario.set("controller.period", period).set("duration", seconds)
    scenario.set("wrench", []).set("supervisor.watchdog_periods", 1_000_000)
    syncs: list[float] = []
    latency: list[float] = []
    missing = [0]
    with MachineSession(machine, sim=True, scenario=scenario) as s:
        s.configure()
        s.enable()
        drives = s.drives
        original = drives._on_tpdo

        def on_tpdo(k: int, p: int, size: int):  # type: ignore[no-untyped-def]
            cb = original(k, p, size)

            def timed(can_id: int, data: bytes, ts: float) -> None:
                latency.append(time.perf_counter() - drives._last_sync)
                cb(can_id, data, ts)

            return timed

        # Re-subscribe the TPDO handlers with a timestamp (the bench's only instrument).
        for cob_id, cb in drives._subscribed:
            drives.network.unsubscribe(cob_id, cb)
        drives._subscribed.clear()
        drives._on_tpdo = on_tpdo  # type: ignore[method-assign]
        drives._subscribe()

        def on_cycle(t: float, session: MachineSession) -> None:
            syncs.append(drives._last_sync)
            missing[0] += not all(drives.answered)

        controller = load_controller(machine.controller_scenario(scenario), s.platform)
        s.follow(controller, reference_of(scenario, s.platform), seconds, on_cycle=on_cycle)
    t = np.array(syncs)
    err_us = (np.diff(t) - period) * 1e6
    lat = np.array(latency) * 1e3
    hist, _ = np.histogram(err_us, bins=EDGES_US)
    return {
        "rate": rate,
        "cycles": int(err_us.size + 1),
        "quantiles_us": [float(np.quantile(err_us, q)) for q in QUANTILES],
        "max_us": float(err_us.max()),
        "histogram": hist.tolist(),
        "latency_ms": [float(np.quantile(lat, q)) for q in (0.5, 0.99)] + [float(lat.max())],
        "missing": missing[0],
    }


def main() -> None:
    """Measure each rate and print the tables (Markdown)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="seconds per rate")
    parser.add_argument("--rates", type=float, nargs="+", default=[50.0, 100.0, 250.0])
    args = parser.parse_args()
    rows = [measure(r, args.seconds) for r in args.rates]
    names = " / ".join(f"p{100 * q:g}" for q in QUANTILES)
    print(
        f"| rate | cycles | SYNC period error {names} (us) | max (us) | "
        "TPDO after SYNC p50 / p99 / max (ms) | cycles missing a drive |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        q = " / ".join(f"{v:+.0f}" for v in r["quantiles_us"])  # type: ignore[attr-defined]
        lat = " / ".join(f"{v:.2f}" for v in r["latency_ms"])  # type: ignore[attr-defined]
        print(
            f"| {r['rate']:g} Hz | {r['cycles']} | {q} | {r['max_us']:+.0f} | {lat} | "
            f"{r['missing']} ({r['missing'] / r['cycles']:.1%}) |"  # type: ignore[operator]
        )
    print()
    bins = ["< -1 ms", "-1 ms..-100 us", "-100..-10 us", "+-10 us", "10..100 us", "0.1..1 ms"]
    bins += ["1..10 ms", "> 10 ms"]
    print("| rate | " + " | ".join(bins) + " |")
    print("|---|" + "---|" * len(bins))
    for r in rows:
        counts = " | ".join(str(n) for n in r["histogram"])  # type: ignore[attr-defined]
        print(f"| {r['rate']:g} Hz | {counts} |")


if __name__ == "__main__":
    main()
