"""Calibration from free motion (``stewart identify``): the fit, its checks and its report.

The fit is the core's (``stewart._core.identify``): per-leg friction, current offset and
torque-constant factor (and on request its Stribeck friction) and the payload, by least
squares over the samples that show no contact (a leg-force residual beyond the robust noise
level), with the parameters the recording does not excite held at their nominal values.
Whatever the platform reader would refuse is refused before anything is returned, as a
:class:`stewart.StewartError`.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from stewart._core import InputError, Platform, StewartError
from stewart._core import identify as _core_identify
from stewart._core import identify_stribeck_grid as _core_identify_grid

DRIVE = ("coulomb_friction", "viscous_friction", "current_offset", "torque_constant_scale")

#: The Stribeck velocities (m/s) ``stribeck="auto"`` tries: 2 to 50 mm/s, the range of ball
#: screws and their seals (the shape's width is not linear in the fit; each is one fit).
STRIBECK_GRID_M_S = (0.002, 0.003, 0.005, 0.007, 0.01, 0.015, 0.02, 0.03, 0.05)

#: The currents' lag left uncorrected (in sample periods, either way) above which
#: :func:`report` warns: one period is the timing the fit's uncertainty already carries;
#: measured, 2 ms of latency at 1 kHz moved the payload by 2 kg (docs/estimation.md). By
#: default the fit corrects a lag beyond half a period (``lag_correction``), so this is seen
#: with ``lag_correction`` raised, or when a corrected refit was refused.
LAG_WARNING_SAMPLES = 1.5


def _check_stribeck_velocity(velocity: float, time: Any, leg_lengths: Any) -> None:
    """Refuse a Stribeck velocity above every leg speed of the recording.

    There the Stribeck term never falls below ``exp(-1)`` of its breakaway value, so the fit
    cannot tell it from the Coulomb level: ``--stribeck 10`` (mm/s typed as m/s) was taken
    and the fit then refused with a reason about the model (hostile review 20). Arrays that
    are not a recording's shapes are left to the core, which names them.
    """
    try:
        t = np.asarray(time, dtype=float)
        lengths = np.asarray(leg_lengths, dtype=float)
    except (TypeError, ValueError):
        return
    if t.ndim != 1 or t.size < 2 or lengths.shape != (t.size, 6):
        return
    with np.errstate(divide="ignore", invalid="ignore"):
        speeds = np.abs(np.diff(lengths, axis=0) / np.diff(t)[:, None])
    speeds = speeds[np.isfinite(speeds)]
    fastest = float(speeds.max()) if speeds.size else 0.0
    if fastest > 0.0 and velocity > fastest:
        raise InputError(
            f"identify: `stribeck_velocity` (--stribeck) = {velocity:g} m/s is above every leg "
            f"speed of the recording (at most {fastest:.3g} m/s): the Stribeck term would not "
            "fall below 37 % of its breakaway value anywhere in it, so it cannot be told from "
            "the Coulomb level; give it in m/s (10 mm/s is 0.01) or 'auto'"
        )


def identify_arrays(
    platform: Platform,
    time: Any,
    leg_lengths: Any,
    currents: Any,
    stribeck: float | str | None = None,
    **settings: float,
) -> dict[str, Any]:
    """Calibrate a platform from recorded arrays.

    Parameters
    ----------
    platform : Platform
        The nominal platform.
    time, leg_lengths, currents : array_like
        ``(n,)`` s, ``(n, 6)`` m and ``(n, 6)`` A, as in a recording.
    stribeck : float or "auto" or None
        Fit each leg's Stribeck friction (the breakaway excess over the Coulomb level,
        docs/model.md) with this Stribeck velocity, m/s; ``"auto"``: with each of
        :data:`STRIBECK_GRID_M_S` in turn, the one of the smallest RMS residual kept (the
        result's ``stribeck_search`` lists each velocity's residual, A, or the refusal);
        ``None`` (default): held at the platform file's value.
    **settings : float
        ``reject_sigmas``, ``window`` (s), ``margin`` (s), ``min_kept_fraction``, ``max_vif``,
        ``max_noise_ratio``, ``band_filter`` (s: the low-pass on regressors and currents alike
        that removes the differenced accelerations' noise, 0 for none), ``lag_correction``
        (sample periods, default 0.5: a lag of the currents behind the positions beyond it is
        corrected, the currents shifted by it and the fit repeated; ``inf``: never); see
        ``stewart._core.identify``.

    Returns
    -------
    dict
        The core's result (see ``stewart._core.identify``).

    Raises
    ------
    StewartError
        When the recording does not excite the parameters, shows contact in too much of it,
        or gives a result the platform reader would refuse; ``InputError`` for a
        ``stribeck`` that is neither a number, ``"auto"`` nor None.
    """
    # Any real number (numpy's float32 and int64 too: a hostile review), not a bool.
    if stribeck is None or isinstance(stribeck, numbers.Real) and not isinstance(stribeck, bool):
        velocity = None if stribeck is None else float(stribeck)
        if velocity is not None:
            _check_stribeck_velocity(velocity, time, leg_lengths)
        return dict(
            _core_identify(
                platform, time, leg_lengths, currents, stribeck_velocity=velocity, **settings
            )
        )
    if stribeck != "auto":
        raise InputError(
            f"identify: `stribeck` must be a Stribeck velocity in m/s, 'auto' or None, "
            f"got {stribeck!r}"
        )
    # One preparation of the recording for every velocity (the core's grid): each entry is
    # what `identify` returns for that velocity, or the error it would raise.
    fits = _core_identify_grid(
        platform, time, leg_lengths, currents, list(STRIBECK_GRID_M_S), **settings
    )
    best: dict[str, Any] | None = None
    search: list[tuple[float, float | str]] = []
    last_error: StewartError | None = None
    for v, fit in zip(STRIBECK_GRID_M_S, fits, strict=True):
        if isinstance(fit, StewartError):  # this velocity's fit is refused; the others may not be
            search.append((v, str(fit)))
            last_error = fit
            continue
        out = dict(fit)
        search.append((v, float(out["rms_residual"])))
        if best is None or out["rms_residual"] < best["rms_residual"]:
            best = out
    if best is None:
        assert last_error is not None
        raise last_error
    best["stribeck_search"] = search
    return best


def _spans(spans: list[tuple[float, float]]) -> str:
    return ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in spans) or "none"


def report(result: dict[str, Any]) -> str:
    """Format an identification for people: spans, parameters, held ones and the fit.

    Parameters
    ----------
    result : dict
        What :func:`identify_arrays` returns.

    Returns
    -------
    str
        Several lines, no trailing newline.
    """
    std, held, cal = result["std"], result["held"], result["calibration"]
    lines = [
        f"used      {_spans(result['used_spans'])}"
        f" ({result['samples']} of {result['samples_total']} samples)",
        f"rejected  {_spans(result['rejected_spans'])} (contact: a leg-force residual"
        " the friction model cannot explain)",
        "  leg  coulomb [N]        viscous [N s/m]     offset [A]          K_t scale",
    ]
    fmts = ("7.2f", "7.1f", "+.4f", ".4f")
    for i in range(6):
        cells = []
        for key, fmt in zip(DRIVE, fmts, strict=True):
            name = f"calibration.{key}[{i + 1}]"
            mark = "  held" if name in held else ""
            cells.append(f"{cal[key][i]:{fmt}} +- {std[name]:{fmt.lstrip('+')}}{mark}")
        lines.append(f"  {i + 1}    " + "  ".join(cells))
    if "stribeck_friction" in cal:
        lines.append(f"  Stribeck friction at v_st = {cal['stribeck_velocity'] * 1000:g} mm/s:")
        for i, value in enumerate(cal["stribeck_friction"]):
            name = f"calibration.stribeck_friction[{i + 1}]"
            mark = "  held" if name in held else ""
            lines.append(f"  {i + 1}    {value:7.2f} +- {std[name]:7.2f} N{mark}")
    for v, rms in result.get("stribeck_search", []):
        what = f"rms residual {rms:.5f} A" if isinstance(rms, float) else f"refused: {rms}"
        lines.append(f"  v_st {v * 1000:g} mm/s: {what}")
    com = ", ".join(f"{c:.3f}" for c in result["payload_com"])
    lines.append(
        f"payload   {result['payload_mass']:+.2f} +- {std['payload_mass']:.2f} kg"
        f" at ({com}) m (platform frame)"
    )
    for name, (value, why) in held.items():
        lines.append(f"held      {name} = {value:g}: {why}")
    lag, interval = result["current_lag"], result["sample_interval"]
    shift = result["current_shift"]
    timing = f"timing    currents {lag * 1e3:+.2f} ms against the positions (+: late)"
    if shift != 0.0:
        timing += f"; corrected: the fit took them {shift * 1e3:+.2f} ms shifted"
    lines.append(timing)
    left = lag - shift
    if abs(left) > LAG_WARNING_SAMPLES * interval:
        lines.append(
            f"WARNING   the currents {'lag' if left > 0 else 'lead'} the positions by about"
            f" {abs(left) / interval:.1f} samples, not corrected: a latency biases the payload"
            " and the K_t factors beyond their uncertainty; shift the currents by it (or lower"
            " --lag-correction) and identify again"
        )
    lines.append(
        f"fit       rms residual {result['rms_residual']:.4f} A (robust noise"
        f" {result['noise']:.4f} A), R^2 {result['r_squared']:.4f},"
        f" condition {result['condition']:.3g}, {result['iterations']} rejection rounds"
    )
    return "\n".join(lines)
