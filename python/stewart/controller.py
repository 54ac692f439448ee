"""The supervised compliance controller for a machine driven from Python.

A scenario tuned in simulation configures the machine unchanged: :func:`load_controller` takes
its ``controller``, ``impedance``, ``estimator`` and ``supervisor`` sections (from a scenario
or a TOML file holding just those) and builds :class:`stewart._core.Controller`. Each call of
``update`` is one sample: the encoders, the drives' currents and velocities in, the leg
commands and the supervisor's state out. The same code runs in the Rust real-time runner; from
Python it suits prototypes, replays of recordings, and loops up to about 1 kHz
(docs/realtime.md has an example).
"""

from __future__ import annotations

import os

from stewart._core import ArgumentTypeError, Controller, Platform, StewartError
from stewart.scenario import Scenario, describe_error, load_scenario

#: The sections of a scenario that configure the controller.
SECTIONS = ("controller", "impedance", "estimator", "supervisor")


def controller_config(scenario: Scenario) -> str:
    """Return the controller's sections of a scenario as the JSON the core reads.

    Through the scenario's own conversion (:meth:`Scenario.to_json`): ``inf`` as the largest
    float, NaN refused naming the field.
    """
    return scenario.to_json(sections=SECTIONS)


def load_controller(
    source: str | os.PathLike[str] | Scenario, platform: Platform | None = None
) -> Controller:
    """Build the supervised controller from a scenario (its file, shipped name, or object).

    Parameters
    ----------
    source : str, path or Scenario
        A scenario file or shipped name (``"paper-1khz"``), or a loaded :class:`Scenario`.
    platform : Platform, optional
        The controller's nominal platform (default: the scenario's).

    Returns
    -------
    Controller
        Ready: its first ``update`` starts from the measured legs.

    Raises
    ------
    ScenarioError
        If a section is missing, a field has the wrong type or shape, or a value breaks a rule
        (the message names the scenario file and the field).
    PlatformFileError
        If ``source`` is a name without a suffix that is neither a file nor shipped (as
        :func:`stewart.scenario.load_scenario`; the message lists the shipped scenarios).
    ArgumentTypeError
        If ``source`` is not a str, path or Scenario, or ``platform`` is not a Platform.
    """
    if platform is not None and not isinstance(platform, Platform):
        raise ArgumentTypeError(
            f"`platform` must be a Platform or None, got {type(platform).__name__}"
        )
    scenario = source if isinstance(source, Scenario) else load_scenario(source)
    if platform is None:
        platform = scenario.platform()
    try:
        return Controller(platform, controller_config(scenario))
    except StewartError as exc:
        raise describe_error(scenario, exc) from None
