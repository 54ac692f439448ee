"""The three estimators inside the closed loop, side by side, on the paper scenario at 1 kHz.

Run: python benches/bench_loop_estimators.py    (prints a markdown table; about 5 s)

Each run is ``scenarios/paper-1khz.toml`` (5 % friction mismatch, noise, drive dynamics) with
``estimator.method`` and ``estimator.accelerations`` set; every figure comes from the run's
summary (docs/paper-scenario.md defines them).
"""

from __future__ import annotations

from stewart.scenario import load_scenario
from stewart.simulate import run


def main() -> None:
    """Run the six cases and print the table."""
    print(
        "| method | accelerations | x at 8 s (expected) m | z at 8 s (expected) m "
        "| rms error in contact fx / fz N | rms outside contact fx / fz N | false contact |"
    )
    print("|---|---|---|---|---|---|---|")
    for method in ("paper", "momentum", "kalman"):
        for acc in ("positions", "drive_velocities"):
            sc = load_scenario("paper-1khz").set("estimator.method", method)
            res = run(sc.set("estimator.accelerations", acc))
            p = res.summary["pushes"][0]
            e = res.summary["estimate_during_contact"]
            o = res.summary["outside_contact"]
            print(
                f"| {method} | {acc} | {p['x_deviation_m']:.4f} ({p['x_expected_m']:.4f}) "
                f"| {p['z_deviation_m']:.4f} ({p['z_expected_m']:.4f}) "
                f"| {e['fx_rms_n']:.1f} / {e['fz_rms_n']:.1f} "
                f"| {o['estimate_rms_n']['fx']:.1f} / {o['estimate_rms_n']['fz']:.1f} "
                f"| {o['false_contact_fraction']:.0%} |"
            )


if __name__ == "__main__":
    main()
