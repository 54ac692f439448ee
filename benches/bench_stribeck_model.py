"""The Stribeck term in the model: known from the platform file, and fitted by ``identify``.

Run: python benches/bench_stribeck_model.py [--part loop,identify] [--seeds 0,1,2]
[--methods paper,momentum,kalman] (markdown tables)

``loop``: the 20 mm, 0.2 Hz x sine at z = 1.6 m with a 40 N z push at 10-13 s (the legs at
10 mm/s at most; ``benches/bench_stribeck.py``'s x-sine, 14 s) on the reference platform at
1 kHz, the machine's breakaway excess ``E`` times its Coulomb friction (over 10 mm/s), the
platform file's own term ``f`` times it: the machine's rise comes from the file's term and the
mismatch's (``stribeck_ratio = 1 + E - f``), so the machine is the same whatever the file says.
Per method, ``E`` and ``f``, over the seeds: the largest |true - reference| between 5 s and the
push (mm) and the push's end against the second-order response (%).

``identify``: the identify scenario's machine (friction x1.5, offsets, K_t x0.97, 24 kg) with
a breakaway ratio ``r`` over ``v_st``, calibrated from its 20 s excitation with the breakaway
held (the file has none) and fitted (``stribeck="auto"``); then a slow x sine in position mode
on the same machine (another seed), estimated offline (momentum) with each file: the RMS of
the estimate's slow part (0.25 s means, 2-9.5 s), the phantom force the model error leaves.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import stewart
from stewart.recording import estimate, identify
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run

PRESET = Path(__file__).resolve().parents[1] / "presets" / "reference.toml"
SMOOTHING = "friction_smoothing_velocity = 1.0e-3"
SINE = {"kind": "sine", "offset": 0.0, "amplitude": 0.02, "frequency_hz": 0.2}


def _file(folder: Path, stribeck_n: float) -> Path | None:
    if stribeck_n == 0.0:
        return None
    path = folder / f"stribeck-{stribeck_n:g}.toml"
    text = PRESET.read_text().replace(SMOOTHING, f"stribeck_friction = {stribeck_n}\n{SMOOTHING}")
    path.write_text(text)
    return path


def _loop(folder: Path, method: str, excess: float, known: float, seed: int):
    fc = stewart.Platform.from_toml(PRESET.read_text()).parameters()["actuator"]["coulomb_friction"]
    sc = (
        load_scenario("scenarios/paper-1khz.toml")
        .set("duration", 14.0)
        .set("plant.seed", seed)
        .set("estimator.method", method)
        .set("reference.x", SINE)
        .set("reference.z", {"kind": "constant", "value": 1.6})
        .set("wrench", [{"start": 10.0, "end": 13.0, "value": [0.0, 0.0, 40.0, 0.0, 0.0, 0.0]}])
        .set("mismatch.stribeck_ratio", 1.0 + excess - known)
    )
    file = _file(folder, known * fc)
    if file is not None:
        sc.set("platform", str(file))
    res = run(sc)
    t = res.column("time_s")
    free = (t > 5.0) & (t < 10.0)
    dev = max(
        float(np.abs(res.column(f"true_{a}_m") - res.column(f"ref_{a}_m"))[free].max())
        for a in "xyz"
    )
    push = res.summary["pushes"][0]
    return 1000.0 * dev, 100.0 * (push["z_deviation_m"] / push["z_expected_m"] - 1.0)


def _span(values: list[float], fmt: str) -> str:
    return f"{min(values):{fmt}}..{max(values):{fmt}}"


def loop(seeds: list[int], methods: list[str]) -> None:
    """Print the closed-loop table: free deviation and push error per method and file term."""
    print("| method | machine E | file f | free dev, mm | push, % |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for method in methods:
            for excess in (0.0, 0.3, 0.5, 1.0):
                for known in (0.0, 0.3, 0.5):
                    runs = [_loop(Path(tmp), method, excess, known, s) for s in seeds]
                    dev = _span([r[0] for r in runs], ".1f")
                    push = _span([r[1] for r in runs], "+.1f")
                    print(f"| {method} | {excess:g} | {known:g} | {dev} | {push} |", flush=True)


def _slow_rms(platform: stewart.Platform, rec) -> float:
    w = np.nan_to_num(estimate(platform, rec, method="momentum").wrench)
    k = np.ones(250) / 250
    slow = np.column_stack([np.convolve(w[:, j], k, mode="same") for j in range(3)])
    keep = (rec.time > 2.0) & (rec.time < 9.5)
    return float(np.sqrt(np.mean(slow[keep] ** 2)))


def _identify(seed: int, ratio: float, v_st: float) -> str:
    plain = stewart.Platform.from_toml(PRESET.read_text())
    machine = {"mismatch.stribeck_ratio": ratio, "mismatch.stribeck_velocity": v_st}
    sc = load_scenario("identify").set("plant.seed", seed)
    sine = (
        load_scenario("identify")
        .set("plant.seed", seed + 100)
        .set("controller.compliance", False)
        .set("duration", 10.0)
        .set("reference", {"x": SINE, "z": {"kind": "constant", "value": 1.6}})
    )
    for key, value in machine.items():
        sc.set(key, value)
        sine.set(key, value)
    rec = recording_from_result(run(sc))
    check = recording_from_result(run(sine))
    cells = []
    for stribeck in (None, "auto"):
        try:
            out = identify(plain, rec, stribeck=stribeck)
        except stewart.StewartError as e:
            cells += ["refused: " + str(e).split(":")[-1].strip()[:40], "", "", ""]
            continue
        cal = out["calibration"]
        fc = np.asarray(cal["coulomb_friction"]) / 30.0 - 1.0
        b = np.asarray(cal["viscous_friction"]) / 300.0 - 1.0
        err = 100.0 * max(np.abs(fc).max(), np.abs(b).max())
        fst = cal.get("stribeck_friction")
        fitted = (
            f"{min(fst):.1f}..{max(fst):.1f} N at {1000 * cal['stribeck_velocity']:g} mm/s"
            if fst is not None
            else "-"
        )
        slow = _slow_rms(stewart.Platform.from_toml(out["platform_toml"]), check)
        cells += [f"{err:.1f}", fitted, f"{out['rms_residual']:.4f}", f"{slow:.2f}"]
    return " | ".join(cells)


def identify_part(seeds: list[int]) -> None:
    """Print the identification table: held versus fitted Stribeck term, per seed."""
    print(
        "| seed | r | v_st, mm/s | held: F_c, b worst err % | F_st | rms residual, A"
        " | slow phantom, N"
        " | auto: F_c, b worst err % | F_st | rms residual, A | slow phantom, N |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        for ratio, v_st in ((1.0, 0.01), (1.3, 0.01), (1.5, 0.01), (1.5, 0.02), (2.0, 0.01)):
            row = _identify(seed, ratio, v_st)
            print(f"| {seed} | {ratio:g} | {1000 * v_st:g} | {row} |", flush=True)


def main() -> None:
    """Run the parts named by --part over the seeds named by --seeds."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", default="loop,identify")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--methods", default="paper,momentum,kalman")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    parts = args.part.split(",")
    if "loop" in parts:
        loop(seeds, args.methods.split(","))
    if "identify" in parts:
        identify_part([s + 17 for s in seeds])


if __name__ == "__main__":
    main()
