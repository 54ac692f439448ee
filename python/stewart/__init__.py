"""stewart: sensorless compliance control of Stewart platforms.

The model (kinematics, dynamics with leg inertia, the servo drive) lives in the compiled core
``stewart._core``; this package adds files, the command line and validation tools. All
quantities are SI; poses are a position (m) of the platform origin in the base frame and a
rotation matrix from the platform frame to the base frame; twists ``[v, omega]`` and wrenches
``[force, moment about the platform origin]`` are in the base frame.
"""

from stewart._core import (
    ArgumentTypeError,
    Controller,
    ConvergenceError,
    InputError,
    ParameterError,
    Platform,
    PlatformFileError,
    SingularityError,
    StewartError,
    __version__,
    admittance_step_response,
    angular_velocity_to_euler_zxz_rates,
    euler_zxz_rates_to_angular_velocity,
    euler_zxz_to_rotation,
    impedance_from_second_order,
    impedance_to_second_order,
    quaternion_to_rotation,
    rotation_to_euler_zxz,
    rotation_to_quaternion,
    rotation_to_vector,
)
from stewart.extras import MissingDependencyError
from stewart.outputs import OutputError
from stewart.platform import load_platform, preset_path
from stewart.scenario import Scenario, ScenarioError, load_scenario
from stewart.simulate import SimulationResult, run

__all__ = [
    "ArgumentTypeError",
    "Controller",
    "ConvergenceError",
    "InputError",
    "MissingDependencyError",
    "OutputError",
    "ParameterError",
    "Platform",
    "PlatformFileError",
    "SingularityError",
    "StewartError",
    "Scenario",
    "ScenarioError",
    "SimulationResult",
    "__version__",
    "admittance_step_response",
    "angular_velocity_to_euler_zxz_rates",
    "euler_zxz_rates_to_angular_velocity",
    "euler_zxz_to_rotation",
    "impedance_from_second_order",
    "impedance_to_second_order",
    "load_platform",
    "load_scenario",
    "preset_path",
    "quaternion_to_rotation",
    "rotation_to_euler_zxz",
    "rotation_to_quaternion",
    "rotation_to_vector",
    "run",
]
