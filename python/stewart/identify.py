"""Calibration from free motion (``stewart identify``): the fit, its checks and its report.

The fit is the core's (``stewart._core.identify``): per-leg friction, current offset and
torque-constant factor and the payload, by least squares over the samples that show no contact
(a leg-force residual beyond the robust noise level), with the parameters the recording does
not excite held at their nominal values. Whatever the platform reader would refuse is refused
before anything is returned, as a :class:`stewart.StewartError`.
"""

from __future__ import annotations

from typing import Any

from stewart._core import Platform
from stewart._core import identify as _core_identify

DRIVE = ("coulomb_friction", "viscous_friction", "current_offset", "torque_constant_scale")


def identify_arrays(
    platform: Platform, time: Any, leg_lengths: Any, currents: Any, **settings: float
) -> dict[str, Any]:
    """Calibrate a platform from recorded arrays.

    Parameters
    ----------
    platform : Platform
        The nominal platform.
    time, leg_lengths, currents : array_like
        ``(n,)`` s, ``(n, 6)`` m and ``(n, 6)`` A, as in a recording.
    **settings : float
        ``reject_sigmas``, ``window`` (s), ``margin`` (s), ``min_kept_fraction``, ``max_vif``,
        ``max_noise_ratio``, ``band_filter`` (s: the low-pass on regressors and currents alike
        that removes the differenced accelerations' noise, 0 for none; see
        ``stewart._core.identify``).

    Returns
    -------
    dict
        The core's result (see ``stewart._core.identify``).

    Raises
    ------
    StewartError
        When the recording does not excite the parameters, shows contact in too much of it,
        or gives a result the platform reader would refuse.
    """
    return dict(_core_identify(platform, time, leg_lengths, currents, **settings))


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
    com = ", ".join(f"{c:.3f}" for c in result["payload_com"])
    lines.append(
        f"payload   {result['payload_mass']:+.2f} +- {std['payload_mass']:.2f} kg"
        f" at ({com}) m (platform frame)"
    )
    for name, (value, why) in held.items():
        lines.append(f"held      {name} = {value:g}: {why}")
    lines.append(
        f"fit       rms residual {result['rms_residual']:.4f} A (robust noise"
        f" {result['noise']:.4f} A), R^2 {result['r_squared']:.4f},"
        f" condition {result['condition']:.3g}, {result['iterations']} rejection rounds"
    )
    return "\n".join(lines)
