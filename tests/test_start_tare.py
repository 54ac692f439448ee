"""The start tare takes a static load whole at every rate (controller::tare_rise)."""

from __future__ import annotations

import numpy as np
import pytest

from stewart import load_scenario, run


def _held(
    name: str, method: str, payload_kg: float, tare_s: float = 0.3
) -> tuple[float, float, bool]:
    """Held at home with an unknown payload: when the estimate comes (s), its mean fz after
    (N), and whether the supervisor stopped."""
    sc = load_scenario(name)
    sc.set("estimator.start_tare", tare_s)
    sc.set("estimator.method", method)
    sc.set("mismatch", {"payload_mass": payload_kg})
    sc.set("reference", {"z": {"kind": "constant", "value": 1.6}})
    sc.set("wrench", [])
    sc.set("duration", 3.0)
    r = run(sc)
    t, fz = r.column("time_s"), r.column("est_fz_n")
    start = t[np.argmax(fz != 0.0)]
    stopped = any(state in ("stopping", "fault") for _, _, state in r.events)
    return float(start), float(fz[t > start + 0.3].mean()), stopped


@pytest.mark.parametrize("method", ["paper", "momentum", "kalman"])
def test_regression_at_50_hz_the_start_tare_took_part_of_an_unknown_payload(method):
    # The filters start at zero and a 30 kg payload the model does not know (294 N) is a step
    # through them; the 0.3 s tare averaged its second half, before the 50 Hz filters (about
    # 0.13 s) had risen: before, 42 N (paper method) of fz left, the platform 96 mm down, and
    # with `paper-1khz`'s settings at 50 Hz -93 N and the supervisor stopped on the contact
    # limit. Now the tare waits for the rise (ending at about 1.1 s) and what is left does not
    # depend on the payload (the estimate's own noise is what differs from zero).
    start_0, left_0, stopped_0 = _held("paper", method, 0.0)
    start_30, left_30, stopped_30 = _held("paper", method, 30.0)
    assert abs(left_30 - left_0) < 1.0, (left_0, left_30)
    assert not (stopped_0 or stopped_30)
    assert start_0 == start_30 and start_30 > 0.6


def test_at_1_khz_the_paper_methods_tare_waits_its_filters_rise_only():
    # The residual filter (about 30 ms) has not risen to 1e-3 at 0.15 s: the tare ends a few
    # tens of ms later, and the payload's share left is gone (before: 0.4 N less fz per 30 kg).
    start, left_30, stopped = _held("paper-1khz", "paper", 30.0)
    _, left_0, _ = _held("paper-1khz", "paper", 0.0)
    assert abs(left_30 - left_0) < 0.1, (left_0, left_30)
    assert not stopped
    assert 0.3 < start < 0.5
