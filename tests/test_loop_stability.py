"""The closed loop's stability on machines built here, unlike the shipped scenarios and the
bench machines (``benches/machines/``): two causes of instability found on the bench
(docs/estimation.md, "Defaults that follow the machine"), each pinned on a machine of its own.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from stewart.scenario import load_scenario
from stewart.simulate import run

ROOT = Path(__file__).resolve().parents[1]


def _machine(tmp: Path, **changes: str) -> Path:
    """The reference platform file with the first line of each key changed (a machine the
    defaults were not written for)."""
    text = (ROOT / "presets" / "reference.toml").read_text()
    for key, value in changes.items():
        text, n = re.subn(rf"(?m)^{key}\s*=\s*[^#\n]*", f"{key} = {value} ", text, count=1)
        assert n == 1, key
    path = tmp / "machine.toml"
    path.write_text(text)
    return path


def _run(
    tmp: Path,
    platform: Path,
    *,
    period: float,
    method: str,
    mass: tuple[float, float],
    stiffness: tuple[float, float],
    push: list[float],
    estimator: str = "",
    mismatch: str = "friction_scale = 1.05",
) -> Any:
    """A z sine and a push at 4 s for 2 s; the impedance (translation, rotation) at a damping
    ratio of 1.5; the contact force limit three times the push."""
    (m, mr), (k, kr) = mass, stiffness
    b, br = 3.0 * math.sqrt(m * k), 3.0 * math.sqrt(mr * kr)
    limit = 3.0 * max(abs(v) for v in push[:3])
    text = f"""
platform = "{platform}"
duration = 9.0
[controller]
period = {period}
[plant]
step = 1.0e-4
seed = 3
[reference]
z = {{ kind = "sine", offset = 1.6, amplitude = 0.1, frequency_hz = 0.125 }}
[impedance]
mass = {[m] * 3 + [mr] * 3}
damping = {[b] * 3 + [br] * 3}
stiffness = {[k] * 3 + [kr] * 3}
[estimator]
method = "{method}"
{estimator}
[supervisor]
contact_force_limit = {limit}
[[wrench]]
start = 4.0
end = 6.0
value = {push}
[mismatch]
{mismatch}
"""
    path = tmp / "scenario.toml"
    path.write_text(text)
    return run(load_scenario(str(path)))


def _stops(res: Any) -> list[str]:
    return [e["cause"] for e in res.summary["supervisor_events"] if e["state"] == "stopping"]


@pytest.mark.parametrize("method", ["momentum", "kalman"])
def test_viscous_friction_over_a_period_is_taken_at_the_legs_mean_rate(
    tmp_path: Path, method: str
) -> None:
    """Regression: the momentum-type observers took the viscous friction over a period at the
    mean of the two ends' leg rates; the legs' true mean rate is their travel over the period,
    and within a 50 Hz period the drives' velocity is no ramp. Where the viscous friction is
    large against the legs' inertia (here 1500 N s/m on a 20 kg platform) the difference,
    through the estimate and a light impedance (5 kg, 20 rad/s), kept the legs oscillating at
    the Nyquist rate once a push opened the gate: the estimate swung by tens of newtons a
    sample and the contact limit stopped the platform. The interval's viscous friction is now
    `b (l_k - l_k-1) / T`, exact whatever the motion within it."""
    platform = _machine(tmp_path, mass="20.0", viscous_friction="1500.0", current_noise_std="0.005")
    res = _run(
        tmp_path,
        platform,
        period=0.02,
        method=method,
        mass=(5.0, 5.0),
        stiffness=(2000.0, 2000.0),
        push=[120.0, 0.0, -60.0, 0.0, 0.0, 0.0],
    )
    assert not _stops(res)
    col = res.column
    t = col("time_s")
    during = (t > 4.5) & (t < 6.0)
    error = col("est_fz_n")[during] - col("applied_fz_n")[during]
    assert float(np.sqrt(np.mean(error**2))) < 10.0
    push = res.summary["pushes"][0]
    for axis, bound in (("x", 5.0), ("z", 20.0)):
        off = 100.0 * (push[f"{axis}_deviation_m"] / push[f"{axis}_expected_m"] - 1.0)
        assert abs(off) < bound, (axis, off)


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_a_tared_payload_above_the_platform_origin_does_not_tip_the_platform(
    tmp_path: Path, method: str
) -> None:
    """Regression: the start tare held a payload's weight as a constant wrench, but the
    weight's moment about the platform origin turns with the platform: a load of mass m at
    height h above it, tilted by theta, read as an external moment m g h theta along the tilt,
    a negative rotational stiffness added to the impedance's. Here 30 kg at 0.6 m (177 N m/rad)
    against 100 N m/rad: the tilt a 5 N m push asks for (0.05 rad) ran to 0.3 rad (and on the
    bench's 1.2 t simulator, 706 N m/rad against 250, to a stop). The tare's weight now acts at
    a platform point (`controller::tare_weight`)."""
    platform = _machine(tmp_path, com="[0.0, 0.0, 0.6]")
    res = _run(
        tmp_path,
        platform,
        period=0.001,
        method=method,
        mass=(20.0, 20.0),
        stiffness=(500.0, 100.0),
        push=[100.0, 0.0, -50.0, 0.0, 5.0, 0.0],
        estimator="start_tare = 0.3",
        mismatch="payload_mass = 30.0",
    )
    assert not _stops(res)
    col = res.column
    t = col("time_s")
    tilt = np.hypot(col("true_rx_rad"), col("true_ry_rad"))
    # 5 N m on 100 N m/rad is 0.05 rad (no overshoot at a damping ratio of 1.5), and 2 s after
    # the push the slow pole (1.2 s) has brought it back below 0.03 rad.
    assert float(tilt.max()) < 0.08, float(tilt.max())
    assert float(tilt[t > 8.0].max()) < 0.03
