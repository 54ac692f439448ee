"""The loop on machines its defaults were not written for (docs/estimation.md).

Run: python benches/bench_unseen_machines.py [--old] [--machines micro,simulator,half]
[--set KEY=VALUE ...] (markdown table; about 5 minutes; ``--set`` overrides a scenario key of
every run, the value parsed as TOML, e.g. ``--set plant.seed=2``)

Three platform files in ``benches/machines/``: a 3 kg positioning hexapod (``micro``), a 1.2 t
motion simulator (``simulator``) and the reference layout at half size (``half``). On each,
a z sine of its own size and a push along x and z of its own size at 6 s (12 s for the harder
machine), at 1 kHz and 50 Hz, with every method and the estimator's and supervisor's
defaults; only what a user must choose for a machine is set: the impedance (damping ratio
1.5), the supervisor's force limits (three times the push) and the drives' velocity-loop gains
(the reference's bandwidth on this machine's inertia) and current limit (the reference's 20 A
scaled as the velocity gain). Two machines: "new", 5 % more friction
than its file (as ``scenarios/paper.toml``); "hard", friction x1.5, a payload of 15 % of the
platform's mass, K_t -3 %, current offsets of the current noise's size, with a 5 s warm-up and
a 0.3 s start tare (as ``scenarios/paper-mismatch.toml``).

``--old`` sets the force and speed defaults the controller had before they followed the
machine (``controller::machine_scale``): the reference platform's constants (contact 10 N,
deadband 3 N / 0.5 N m, freeze 30 N / 10 N m, 0.05 / 0.005 m/s, bounds 100 N, 1000 N s/m,
200 N, the filters' 1e-3 A^2/s and 3e3 N^2/s), and the gate with each axis on its own.

Figures: stops (the supervisor's causes); the largest |true - reference| outside contact in x
and z (after the first second or the warm-up, and from 4 s after the push), in percent of
the push's expected x displacement; the fraction of samples outside contact flagged as
contact; the push's end against the second-order response in x and z.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from stewart.scenario import load_scenario
from stewart.simulate import run

HERE = Path(__file__).parent / "machines"
# What a user chooses for each machine: the sine's amplitude (m), the push [fx, fz] (N), the
# impedance's mass (kg) and stiffness (N/m), the drives' velocity-loop gains (A s/m, A/m); the
# drives' current limit is the reference's 20 A scaled as the velocity gain (the same kick at
# a command step stays inside it).
SETUP: dict[str, dict[str, Any]] = {
    "micro": {
        "z0": 0.20,
        "amp": 0.015,
        "push": (10.0, -5.0),
        "imp": (5.0, 2000.0),
        "drive": (61.0, 4793.0),
        "mass": 3.0,
        "noise": 0.005,
    },
    "simulator": {
        "z0": 2.7,
        "amp": 0.3,
        "push": (600.0, -300.0),
        "imp": (200.0, 5000.0),
        "drive": (173.6, 13642.0),
        "mass": 1200.0,
        "noise": 0.05,
    },
    "half": {
        "z0": 0.8,
        "amp": 0.1,
        "push": (50.0, -25.0),
        "imp": (10.0, 500.0),
        "drive": (50.2, 3946.0),
        "mass": 30.0,
        "noise": 0.02,
    },
}
OLD: dict[str, Any] = {
    "estimator.contact_threshold": 10.0,
    "estimator.wrench_deadband": [3.0, 3.0, 3.0, 0.5, 0.5, 0.5],
    "estimator.current_process_noise": 1e-3,
    "estimator.gate_join": math.inf,
    "estimator.adaptation.freeze_force": 30.0,
    "estimator.adaptation.freeze_moment": 10.0,
    "estimator.adaptation.reference_speed": 0.05,
    "estimator.adaptation.min_speed": 0.005,
    "estimator.adaptation.max_coulomb": 100.0,
    "estimator.adaptation.max_viscous": 1000.0,
    "estimator.adaptation.max_offset": 200.0,
}


def scenario_text(name: str, period: float, method: str, hard: bool) -> str:
    """Return the scenario of one run (TOML)."""
    s = SETUP[name]
    m, k = s["imp"]
    b = 3.0 * math.sqrt(m * k)
    fx, fz = s["push"]
    lim = 3.0 * max(abs(fx), abs(fz))
    start = 12.0 if hard else 6.0
    text = f"""
platform = "{HERE / (name + ".toml")}"
duration = {start + 8.0}
[controller]
period = {period}
[plant]
step = 1.0e-4
seed = 1
drive = {{ velocity_gain = {s["drive"][0]}, velocity_integral_gain = {s["drive"][1]}, \
current_limit = {20.0 * s["drive"][0] / 56.0} }}
[reference]
z = {{ kind = "sine", offset = {s["z0"]}, amplitude = {s["amp"]}, frequency_hz = 0.125 }}
[impedance]
mass = {[m] * 3 + [0.05 * m] * 3}
damping = {[b] * 3 + [0.05 * b] * 3}
stiffness = {[k] * 3 + [0.05 * k] * 3}
[estimator]
method = "{method}"
{"adaptation = { warmup = 5.0 }" if hard else ""}
{"start_tare = 0.3" if hard else ""}
[supervisor]
contact_force_limit = {lim}
wrench_limit = [{lim}, {lim}, {lim}, {lim}, {lim}, {lim}]
[[wrench]]
start = {start}
end = {start + 2.0}
value = [{fx}, 0.0, {fz}, 0.0, 0.0, 0.0]
[mismatch]
"""
    if hard:
        text += (
            f"friction_scale = 1.5\npayload_mass = {0.15 * s['mass']}\n"
            f"torque_constant_scale = 0.97\ncurrent_offset = {[s['noise']] * 6}\n"
        )
    else:
        text += "friction_scale = 1.05\n"
    return text


def measure(
    name: str,
    period: float,
    method: str,
    hard: bool,
    old: bool,
    tmp: Path,
    sets: tuple[tuple[str, Any], ...] = (),
) -> dict:
    """Run one scenario and return its figures."""
    path = tmp / f"{name}.toml"
    path.write_text(scenario_text(name, period, method, hard))
    sc = load_scenario(str(path))
    if old:
        force_noise = 3e3 * min(1e-3 / period, 1.0)
        for key, value in {**OLD, "estimator.force_noise": force_noise}.items():
            sc.set(key, value)
    for key, value in sets:
        sc.set(key, value)
    res = run(sc)
    col = res.column
    t = col("time_s")
    s = SETUP[name]
    start = 12.0 if hard else 6.0
    free = (t > (5.0 if hard else 1.0)) & ((t < start) | (t > start + 6.0))
    scale = abs(s["push"][0]) / s["imp"][1]
    out: dict[str, Any] = {
        "stops": [e["cause"] for e in res.summary["supervisor_events"] if e["state"] == "stopping"],
        "free_x": 100 * float(np.abs(col("true_x_m") - col("ref_x_m"))[free].max()) / scale,
        "free_z": 100 * float(np.abs(col("true_z_m") - col("ref_z_m"))[free].max()) / scale,
        "false": 100 * float(np.mean(col("contact")[free] > 0)),
    }
    push = res.summary["pushes"][0] if res.summary["pushes"] else {}
    for a in ("x", "z"):
        if f"{a}_expected_m" in push:
            out[a] = 100 * (push[f"{a}_deviation_m"] / push[f"{a}_expected_m"] - 1)
    return out


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", action="store_true", help="the reference's constants")
    ap.add_argument("--machines", default=",".join(SETUP))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    sets = tuple(
        (k, tomllib.loads(f"v = {v}")["v"]) for k, v in (kv.split("=", 1) for kv in args.set)
    )
    print(
        "| machine | rate | case | method | stops | free x / z % | false contact % | push x / z % |"
    )
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        for name in args.machines.split(","):
            for period in (0.001, 0.02):
                for hard in (False, True):
                    for method in ("paper", "momentum", "kalman"):
                        r = measure(name, period, method, hard, args.old, Path(d), sets)
                        nan = float("nan")
                        print(
                            f"| {name} | {1 / period:.0f} Hz | {'hard' if hard else 'new'} "
                            f"| {method} | {', '.join(r['stops']) or '-'} "
                            f"| {r['free_x']:.1f} / {r['free_z']:.1f} | {r['false']:.1f} "
                            f"| {r.get('x', nan):+.1f} / {r.get('z', nan):+.1f} |",
                            flush=True,
                        )


if __name__ == "__main__":
    main()
