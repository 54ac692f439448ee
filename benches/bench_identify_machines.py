"""``stewart identify`` on machines unlike the reference: the error against the stated sigma.

Run: python benches/bench_identify_machines.py [--machines ident40,ident2kg] [--seeds 1,2,3,4]
[--band 0.01] (markdown table; about 10 s per run); ``--shipped``: instead, one line per
recording of docs/estimation.md's calibration table (the shipped scenarios).

Platform files in ``benches/machines/``: ``ident40`` (40 kg, 5 mm lead, 2^17-count encoder) and
``ident2kg`` (2 kg, 2 mm lead, 2^16-count encoder). On each, the excitation of
``scenarios/identify.toml`` with its amplitudes scaled to the machine's stroke (the reference's
is 1 m), its frequencies by the machine's speed scale over the stroke (at most the
reference's), its rotations by ``ROTATION`` (a small platform's joints), in position mode, on a
machine with friction x1.5, a payload of 20 % of the platform, K_t x0.97 and current offsets
of 2.5 current-noise sigmas (+-); the drives' velocity-loop gains and current limit are the
reference's scaled by the mass per leg (reflected + platform / 6 + leg) and the force per
ampere, as docs/formats.md says under ``plant.drive``. ``--band`` is ``identify``'s
``band_filter`` (s; 0: none, the fit before 2026-12-24).

Printed per machine and seed: the torque-constant factors (range over the legs fitted) and
the largest |error| / sigma among them, the payload with its sigma and |error| / sigma, the
parameters held, and the RMS residual against the sensor's noise; or the refusal.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from stewart import Platform, StewartError
from stewart.recording import identify
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run

HERE = Path(__file__).parent / "machines"
ROTATION = {"ident40": 1.0, "ident2kg": 0.4}
REFERENCE_LEG = (71.06 + 120.0 / 6 + 12.0, 537.2)  # kg per leg, N/A


def scenario_text(platform: Path, seed: int, rotation: float = 1.0) -> str:
    """Return the excitation scenario of one run on a platform file (TOML)."""
    p = Platform.from_toml(platform.read_text())
    par = p.parameters()
    stroke = p.max_length - p.min_length
    mass_leg = (
        p.reflected_inertia
        + par["platform"]["mass"] / 6
        + par["legs"]["rod"]["mass"]
        + par["legs"]["cylinder"]["mass"]
    )
    k = mass_leg / REFERENCE_LEG[0] * REFERENCE_LEG[1] / p.force_per_amp
    fs = min(1.0, p.machine_scale()["speed_m_s"] / 0.5 / stroke)
    r = rotation
    z0 = float(p.home_position[2])
    noise = par["sensing"]["current_noise_std"]
    off = [2.5 * noise * (1 if i % 2 == 0 else -1) for i in range(6)]
    return f"""
platform = "{platform}"
duration = {20.0 / fs}
[controller]
period = 0.001
compliance = false
[plant]
step = 1.0e-4
seed = {seed}
drive = {{ velocity_gain = {56.0 * k}, velocity_integral_gain = {4400.0 * k}, \
current_limit = {20.0 * k} }}
[reference]
x = {{ kind = "sine", offset = 0.0, amplitude = {0.08 * stroke}, frequency_hz = {0.31 * fs} }}
y = {{ kind = "sine", offset = 0.0, amplitude = {0.08 * stroke}, frequency_hz = {0.23 * fs}, \
phase = 1.0 }}
z = {{ kind = "sine", offset = {z0 + 0.05 * stroke}, amplitude = {0.15 * stroke}, \
frequency_hz = {0.17 * fs}, phase = 0.5 }}
phi = {{ kind = "sine", offset = 0.0, amplitude = {r}, frequency_hz = {0.13 * fs} }}
theta = {{ kind = "sine", offset = {0.06 * r}, amplitude = {0.04 * r}, frequency_hz = {0.41 * fs} }}
psi = {{ kind = "sine", offset = 0.0, amplitude = {-r}, frequency_hz = {0.13 * fs}, phase = 0.2 }}
[impedance]
mass = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
damping = [300.0, 300.0, 300.0, 300.0, 300.0, 300.0]
stiffness = [500.0, 500.0, 500.0, 500.0, 500.0, 500.0]
[mismatch]
payload_mass = {0.2 * par["platform"]["mass"]}
friction_scale = 1.5
torque_constant_scale = 0.97
current_offset = {off}
[supervisor]
contact_force_limit = 1.0e9
wrench_limit = [1e9, 1e9, 1e9, 1e9, 1e9, 1e9]
"""


def shipped(band: float) -> None:
    """Print identify's result on each recording of docs/estimation.md's calibration table."""
    push = [{"start": 8.0, "end": 11.0, "value": [120.0, -40.0, -60.0, 0.0, 0.0, 15.0]}]
    x_only = {
        "x": {"kind": "sine", "offset": 0.0, "amplitude": 0.08, "frequency_hz": 0.31},
        "z": {"kind": "constant", "value": 1.65},
        "theta": {"kind": "constant", "value": 0.06},
    }
    cases = [
        ("identify seed 3", load_scenario("identify").set("plant.seed", 3)),
        ("identify seed 17", load_scenario("identify").set("plant.seed", 17)),
        ("identify, push 8-11 s, seed 11", load_scenario("identify").set("plant.seed", 11)),
        ("paper-1khz seed 1", load_scenario("paper-1khz").set("plant.seed", 1)),
        ("push", load_scenario("push")),
        ("paper (50 Hz)", load_scenario("paper")),
        *(
            (
                f"paper-1khz without the push, seed {s}",
                load_scenario("paper-1khz").set("plant.seed", s).set("wrench", []),
            )
            for s in (1, 2, 3, 4, 5, 6, 7, 8, 41)
        ),
        (
            "x only, seed 47",
            load_scenario("identify")
            .set("duration", 8.0)
            .set("plant.seed", 47)
            .set("reference", x_only),
        ),
    ]
    cases[2][1].set("wrench", push)
    for label, sc in cases:
        try:
            out = identify(sc.platform(), recording_from_result(run(sc)), band_filter=band)
        except StewartError as e:
            print(f"{label}: refused: {str(e)[:160]}", flush=True)
            continue
        c, s, held = out["calibration"], out["std"], out["held"]
        names = [f"calibration.torque_constant_scale[{i + 1}]" for i in range(6)]
        kt = [k for k, n in zip(c["torque_constant_scale"], names, strict=True) if n not in held]
        sk = max((s[n] for n in names if n not in held), default=float("nan"))
        rej = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in out["rejected_spans"]) or "none"
        kts = f"{min(kt):.3f}-{max(kt):.3f} +- {sk:.3f}" if kt else "held"
        print(
            f"{label}: rejected {rej}; {len(held)} held; K_t {kts}; payload"
            f" {out['payload_mass']:.2f} +- {s['payload_mass']:.2f} kg at z"
            f" {out['payload_com'][2]:.3f} m; Coulomb {min(c['coulomb_friction']):.1f}-"
            f"{max(c['coulomb_friction']):.1f} N; viscous {min(c['viscous_friction']):.0f}-"
            f"{max(c['viscous_friction']):.0f} N s/m; rms {out['rms_residual']:.4f} A",
            flush=True,
        )


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machines", default=",".join(ROTATION))
    ap.add_argument("--seeds", default="1,2,3,4")
    ap.add_argument("--band", type=float, default=0.01)
    ap.add_argument("--shipped", action="store_true", help="the shipped scenarios instead")
    args = ap.parse_args()
    if args.shipped:
        shipped(args.band)
        return
    print(
        "| machine | seed | K_t (0.97) | max K_t err/sigma | payload [kg] | err/sigma | held "
        "| rms / noise |"
    )
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        for name in args.machines.split(","):
            for seed in (int(s) for s in args.seeds.split(",")):
                path = Path(d) / f"{name}-{seed}.toml"
                path.write_text(scenario_text(HERE / f"{name}.toml", seed, ROTATION[name]))
                sc = load_scenario(str(path))
                res = run(sc)
                stops = [
                    e["cause"] for e in res.summary["supervisor_events"] if e["state"] != "running"
                ]
                truth = 0.2 * sc.platform().parameters()["platform"]["mass"]
                try:
                    out = identify(sc.platform(), recording_from_result(res), band_filter=args.band)
                except StewartError as e:
                    print(f"| {name} | {seed} | refused: {str(e)[:90]} {stops or ''} |||||")
                    continue
                std, held, cal = out["std"], out["held"], out["calibration"]
                kt = [
                    (k, std[f"calibration.torque_constant_scale[{i + 1}]"])
                    for i, k in enumerate(cal["torque_constant_scale"])
                    if f"calibration.torque_constant_scale[{i + 1}]" not in held
                ]
                zk = max((abs(k - 0.97) / s for k, s in kt), default=float("nan"))
                ks = [k for k, _ in kt] or [float("nan")]
                sk = max((s for _, s in kt), default=float("nan"))
                zp = (
                    abs(out["payload_mass"] - truth) / std["payload_mass"]
                    if "payload_mass" not in held
                    else float("nan")
                )
                noise = sc.platform().parameters()["sensing"]["current_noise_std"]
                print(
                    f"| {name} | {seed} | {min(ks):.3f}-{max(ks):.3f} +- {sk:.3f} | {zk:.1f} "
                    f"| {out['payload_mass']:.2f} +- {std['payload_mass']:.2f} ({truth:g}) "
                    f"| {zp:.1f} | {len(held)} | {out['rms_residual'] / noise:.2f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
