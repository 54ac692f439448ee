"""The compliance controller in a short closed loop on a MuJoCo plant with its own drives.

The plant (``stewart.validation.mujoco_loop``) is not the core's simulated machine: MuJoCo's
rigid bodies with dry friction on the slides, position-mode drives written from the platform
file's numbers, a payload the file does not know, 20 % more friction and K_t 2 % low. Held at
home, 1 kHz, the ``paper-1khz`` sections with a 0.3 s start tare (the payload); a 50 N push
along x from 1 to 3 s. Measured 2026-12-25: x 90.6 mm at the push's end (second-order
response 97.4 mm: -7.0 %, the unlearnt friction resisting the yield), 7.7 mm 2.5 s after it,
the fx estimate 3.4 N low over the push's second half; with compliance off x moves by less
than a micrometre. (benches/bench_mujoco_loop.py, case B, is the same with the push at 12 s.)
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from stewart.controller import load_controller  # noqa: E402
from stewart.scenario import load_scenario  # noqa: E402
from stewart.validation import mujoco_loop as ml  # noqa: E402

PUSH = ml.Push(1.0, 3.0, (50.0, 0.0, 0.0))
DURATION = 5.5  # s: the push and 2.5 s of return


def _run(platform, compliance: bool) -> tuple[ml.ClosedLoopRun, dict]:
    sc = load_scenario("paper-1khz").copy()
    sc.set("estimator.start_tare", 0.3)
    sc.set("controller.compliance", compliance)
    controller = load_controller(sc, platform)
    plant = ml.MujocoPlant(platform, seed=3)
    run = ml.run_closed_loop(
        platform, controller, DURATION, ml.hold_reference(platform), [PUSH], plant=plant
    )
    return run, ml.measure(run, PUSH, 20.0, 300.0, 500.0, after=0.5, settle_after=2.5)


def test_the_plant_is_the_machine_not_the_file(platform):
    plant = ml.MujocoPlant(platform)
    m = plant.mj.model
    dofs = plant.mj.drive_dofs
    assert np.allclose(m.dof_frictionloss[dofs], 24.0) and np.allclose(m.dof_damping[dofs], 240.0)
    assert np.allclose(m.dof_armature[dofs], platform.reflected_inertia)
    assert m.body_subtreemass[plant._body] == pytest.approx(130.0)
    assert plant.force_per_amp == pytest.approx(0.98 * platform.force_per_amp)


def test_on_a_mujoco_plant_the_platform_yields_to_a_push_as_the_admittance_says_and_returns(
    platform,
):
    run, m = _run(platform, compliance=True)
    assert not m["stopped"], m["events"]
    # 97.4 mm expected at 2 s (F/K = 100 mm); measured 90.6 mm.
    assert m["push_deviation_m"] == pytest.approx(m["second_order_m"], rel=0.15)
    assert m["push_deviation_m"] < 1.05 * m["static_m"]
    # The other axes hold during the push.
    during = (run.time >= PUSH.start) & (run.time < PUSH.end)
    assert np.abs(run.position[during, 1:] - run.reference[during, 1:]).max() < 5e-3
    # Back: within 15 % of the yield 2.5 s after the push.
    assert abs(m["returned_m"]) < 0.15 * m["push_deviation_m"]
    # The estimate reads the push (measured 3.4 N low).
    assert abs(m["estimate_error_mean_n"][0]) < 6.0


def test_on_a_mujoco_plant_with_compliance_off_the_platform_does_not_yield(platform):
    _, m = _run(platform, compliance=False)
    assert not m["stopped"], m["events"]
    assert abs(m["push_deviation_m"]) < 2e-3
    # The estimate is still computed and reads the push (measured 1.0 N high).
    assert abs(m["estimate_error_mean_n"][0]) < 6.0
