"""Type stubs of the compiled core ``stewart._core`` (checked by ``mypy.stubtest``)."""

from collections.abc import Mapping, Sequence
from typing import Any, TypedDict, final, type_check_only

import numpy as np
from numpy.typing import ArrayLike, NDArray

_F = NDArray[np.float64]

__all__ = [
    "Cia402Master",
    "SimulatedCia402Drives",
    "ScenarioReference",
    "StewartError",
    "ParameterError",
    "PlatformFileError",
    "InputError",
    "SingularityError",
    "ConvergenceError",
    "ArgumentTypeError",
    "euler_zxz_to_rotation",
    "rotation_to_euler_zxz",
    "quaternion_to_rotation",
    "rotation_to_quaternion",
    "rotation_to_vector",
    "euler_zxz_rates_to_angular_velocity",
    "angular_velocity_to_euler_zxz_rates",
    "Platform",
    "Simulation",
    "Batch",
    "Controller",
    "simulate_servo_mechanism",
    "simulation_log_columns",
    "admittance_step_response",
    "admittance_time_constant",
    "impedance_to_second_order",
    "impedance_from_second_order",
    "estimate_wrench",
    "identify",
    "identify_stribeck_grid",
    "adapted_platform_toml",
    "check_poses",
    "validate_move",
    "max_travel",
    "__version__",
]

__version__: str

class StewartError(Exception): ...
class ParameterError(StewartError): ...
class PlatformFileError(ParameterError): ...
class InputError(StewartError): ...
class SingularityError(StewartError): ...
class ConvergenceError(StewartError): ...
class ArgumentTypeError(InputError, TypeError): ...

@type_check_only
class IkResult(TypedDict):
    lengths: _F
    leg_vectors: _F
    unit_vectors: _F
    limits: NDArray[np.int8]

def euler_zxz_to_rotation(euler: ArrayLike) -> _F: ...
def rotation_to_euler_zxz(rotation: ArrayLike) -> _F: ...
def quaternion_to_rotation(quaternion: ArrayLike) -> _F: ...
def rotation_to_quaternion(rotation: ArrayLike) -> _F: ...
def rotation_to_vector(rotation: ArrayLike) -> _F: ...
def euler_zxz_rates_to_angular_velocity(euler: ArrayLike, rates: ArrayLike) -> _F: ...
def angular_velocity_to_euler_zxz_rates(
    euler: ArrayLike, angular_velocity: ArrayLike, min_sin_theta: float = 1e-6
) -> _F: ...

@final
class Platform:
    @staticmethod
    def from_toml(text: str) -> Platform: ...
    @property
    def home_position(self) -> _F: ...
    @property
    def home_rotation(self) -> _F: ...
    @property
    def base_joints(self) -> _F: ...
    @property
    def platform_joints(self) -> _F: ...
    @property
    def min_length(self) -> float: ...
    @property
    def max_length(self) -> float: ...
    @property
    def reflected_inertia(self) -> float: ...
    @property
    def force_per_amp(self) -> float: ...
    def machine_scale(self) -> dict[str, Any]: ...
    def parameters(self) -> dict[str, Any]: ...
    def inverse_kinematics(self, position: ArrayLike, rotation: ArrayLike) -> IkResult: ...
    def forward_kinematics(
        self,
        lengths: ArrayLike,
        guess_position: ArrayLike | None = None,
        guess_rotation: ArrayLike | None = None,
        tolerance: float = 1e-10,
        max_iterations: int = 30,
        condition_limit: float = 1e4,
    ) -> tuple[_F, _F, _F]: ...
    def jacobian(self, position: ArrayLike, rotation: ArrayLike) -> _F: ...
    def condition_number(self, position: ArrayLike, rotation: ArrayLike) -> _F: ...
    def leg_rates(self, position: ArrayLike, rotation: ArrayLike, twist: ArrayLike) -> _F: ...
    def leg_accelerations(
        self, position: ArrayLike, rotation: ArrayLike, twist: ArrayLike, twist_rate: ArrayLike
    ) -> _F: ...
    def leg_forces_to_wrench(
        self, position: ArrayLike, rotation: ArrayLike, leg_forces: ArrayLike
    ) -> _F: ...
    def wrench_to_leg_forces(
        self, position: ArrayLike, rotation: ArrayLike, wrench: ArrayLike
    ) -> _F: ...
    def inverse_dynamics(
        self,
        position: ArrayLike,
        rotation: ArrayLike,
        twist: ArrayLike,
        twist_rate: ArrayLike,
        wrench_ext: ArrayLike | None = None,
    ) -> _F: ...
    def forward_dynamics(
        self,
        position: ArrayLike,
        rotation: ArrayLike,
        twist: ArrayLike,
        leg_forces: ArrayLike,
        wrench_ext: ArrayLike | None = None,
        reflected_inertia: ArrayLike | None = None,
    ) -> _F: ...
    def joint_space_terms(
        self, position: ArrayLike, rotation: ArrayLike, twist: ArrayLike
    ) -> tuple[_F, _F, _F]: ...
    def energy(
        self, position: ArrayLike, rotation: ArrayLike, twist: ArrayLike
    ) -> tuple[_F, _F]: ...
    def leg_force_to_motor_torque(self, leg_force: ArrayLike) -> _F: ...
    def motor_torque_to_leg_force(self, torque: ArrayLike) -> _F: ...
    def motor_torque_to_current(self, torque: ArrayLike) -> _F: ...
    def current_to_motor_torque(self, current: ArrayLike) -> _F: ...
    def leg_length_to_motor_angle(self, length: ArrayLike) -> _F: ...
    def motor_angle_to_leg_length(self, angle: ArrayLike) -> _F: ...
    def friction_force(self, leg_rate: ArrayLike) -> _F: ...
    def motor_current(
        self, leg_force: ArrayLike, leg_rate: ArrayLike, leg_acceleration: ArrayLike
    ) -> _F: ...

@final
class Simulation:
    def __new__(
        cls, platform: Platform, scenario_json: str, plant_platform: Platform | None = None
    ) -> Simulation: ...
    def advance(self, until: float) -> None: ...
    @property
    def time(self) -> float: ...
    @property
    def done(self) -> bool: ...
    @property
    def progress(self) -> tuple[int, int]: ...
    def events(self) -> list[tuple[float, str, str]]: ...
    def log(self) -> _F: ...
    def take_log(self) -> _F: ...

@final
class Batch:
    def __new__(
        cls,
        platforms: list[Platform],
        scenario_jsons: list[str],
        threads: int = 0,
        plant_platforms: list[Platform | None] | None = None,
    ) -> Batch: ...
    @property
    def total(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @property
    def finished(self) -> int: ...
    def wait(self, timeout: float) -> int: ...
    def take(self, i: int) -> tuple[_F, list[tuple[float, str, str]]] | None: ...
    def take_next(
        self, timeout: float
    ) -> tuple[int, tuple[_F, list[tuple[float, str, str]]] | None, str | None] | None: ...
    def cancel(self) -> None: ...
    def close(self) -> None: ...

def simulate_servo_mechanism(
    platform: Platform,
    position: ArrayLike,
    rotation: ArrayLike,
    twist: ArrayLike,
    dt: float,
    leg_lengths: ArrayLike,
    leg_rates: ArrayLike,
    leg_forces: ArrayLike,
    wrench: ArrayLike,
    kp: float,
    kd: float,
    reflected_inertia: ArrayLike,
) -> tuple[_F, _F]: ...

@final
class Controller:
    def __new__(cls, platform: Platform, config_json: str) -> Controller: ...
    def update(
        self,
        time: float,
        leg_lengths: ArrayLike,
        motor_currents: ArrayLike,
        leg_rates: ArrayLike | None = None,
        position: ArrayLike | None = None,
        rotation: ArrayLike | None = None,
        twist: ArrayLike | None = None,
        twist_rate: ArrayLike | None = None,
        drive_fault: bool = False,
    ) -> dict[str, Any]: ...
    @property
    def state(self) -> str: ...
    @property
    def period(self) -> float: ...
    @property
    def needs_leg_rates(self) -> bool: ...
    @property
    def overrun_count(self) -> int: ...
    @property
    def command_bounds(self) -> dict[str, float]: ...
    @property
    def adaptation(self) -> dict[str, _F]: ...
    @property
    def velocity_lag(self) -> dict[str, float]: ...
    @property
    def limit_counts(self) -> dict[str, int]: ...
    def events(self) -> list[tuple[float, str, str]]: ...
    def request_stop(self, time: float) -> None: ...
    def report_current_limit(self, legs: Sequence[bool]) -> None: ...
    def report_overrun(self, time: float) -> None: ...
    def reset(self, time: float) -> None: ...

def simulation_log_columns() -> list[str]: ...
def check_poses(
    platform: Platform,
    position: ArrayLike,
    rotation: ArrayLike,
    limits: dict[str, float | None] | None = None,
    *,
    machine_limits: dict[str, float | None] | None = None,
    frame: str | None = None,
    tool: bool | None = None,
) -> dict[str, Any]: ...
def validate_move(
    platform: Platform,
    from_position: ArrayLike,
    from_rotation: ArrayLike,
    to_position: ArrayLike,
    to_rotation: ArrayLike,
    duration: float,
    step: float = 1e-3,
    limits: dict[str, float | None] | None = None,
    *,
    machine_limits: dict[str, float | None] | None = None,
    frame: str | None = None,
    tool: bool | None = None,
) -> dict[str, Any]: ...
def max_travel(
    platform: Platform,
    position: ArrayLike,
    rotation: ArrayLike,
    direction: ArrayLike,
    max_travel: float = 2.0,
    limits: dict[str, float | None] | None = None,
    *,
    machine_limits: dict[str, float | None] | None = None,
    frame: str | None = None,
    tool: bool | None = None,
) -> float: ...
def admittance_step_response(
    mass: float, damping: float, stiffness: float, force: float, t: float
) -> float: ...
def admittance_time_constant(mass: float, damping: float, stiffness: float) -> float: ...
def impedance_to_second_order(
    mass: float, damping: float, stiffness: float
) -> tuple[float, float, float]: ...
def impedance_from_second_order(
    natural_frequency: float, damping_ratio: float, compliance: float
) -> tuple[float, float, float]: ...
def estimate_wrench(
    platform: Platform,
    time: ArrayLike,
    leg_lengths: ArrayLike,
    currents: ArrayLike,
    method: str = "momentum",
    leg_rates: ArrayLike | None = None,
    bandwidth: float | None = None,
    process_noise: float | None = None,
    force_noise: float | None = None,
    current_noise_std: float | None = None,
    contact_on: float | None = None,
    contact_off: float | None = None,
    contact_filter: float = 0.02,
    condition_limit: float = 1e3,
    gap_factor: float = 5.0,
    tare_at: float | None = None,
    tare_window: float = 0.2,
    adapt: bool | None = None,
    warmup: float | None = None,
    noise_sigmas: float | None = None,
    adaptation: Mapping[str, float | bool] | None = None,
    reference: ArrayLike | None = None,
    current_lag: float = 0.0,
) -> dict[str, Any]: ...
def identify(
    platform: Platform,
    time: ArrayLike,
    leg_lengths: ArrayLike,
    currents: ArrayLike,
    reject_sigmas: float = 5.0,
    window: float = 0.1,
    margin: float = 0.2,
    min_kept_fraction: float = 0.5,
    max_vif: float = 1e4,
    max_noise_ratio: float = 1.5,
    band_filter: float = 0.01,
    lag_correction: float = 0.5,
    stribeck_velocity: float | None = None,
) -> dict[str, Any]: ...
def identify_stribeck_grid(
    platform: Platform,
    time: ArrayLike,
    leg_lengths: ArrayLike,
    currents: ArrayLike,
    velocities: ArrayLike,
    reject_sigmas: float = 5.0,
    window: float = 0.1,
    margin: float = 0.2,
    min_kept_fraction: float = 0.5,
    max_vif: float = 1e4,
    max_noise_ratio: float = 1.5,
    band_filter: float = 0.01,
    lag_correction: float = 0.5,
) -> list[dict[str, Any] | StewartError]: ...
def adapted_platform_toml(
    platform: Platform,
    coulomb: ArrayLike,
    viscous: ArrayLike,
    offset: ArrayLike,
    stribeck: ArrayLike | None = None,
) -> str: ...

@final
class Cia402Master:
    RX_BYTES: int
    MAX_PERIOD: float
    TX_BYTES: int
    def __new__(
        cls,
        platform: Platform,
        period: float,
        *,
        rated_current: float | None = None,
        offsets: ArrayLike | None = None,
        following_error_limit: float | None = None,
        max_missed_cycles: int | None = None,
        enable_timeout: float | None = None,
        max_step: float | None = None,
        watchdog_periods: float | None = None,
        standstill_velocity: float | None = None,
        quick_stop_timeout: float | None = None,
    ) -> Cia402Master: ...
    @staticmethod
    def rx_mapping() -> list[tuple[int, int, int]]: ...
    @staticmethod
    def tx_mapping() -> list[tuple[int, int, int]]: ...
    def receive(self, time: float, tx_images: Sequence[bytes | None]) -> tuple[_F, _F, _F]: ...
    def send(
        self, leg_positions: ArrayLike | None = None, leg_velocities: ArrayLike | None = None
    ) -> list[bytes]: ...
    def enable(self) -> None: ...
    def fault_reset(self) -> None: ...
    def quick_stop(self) -> None: ...
    def follow_supervisor(self, state: str) -> None: ...
    def disable(self) -> None: ...
    @property
    def state(self) -> str: ...
    @property
    def fault(self) -> tuple[int, str, int, float] | None: ...
    @property
    def drive_reports(self) -> list[tuple[int, int] | None]: ...
    def stroke_in_range(self, min_length: float, max_length: float) -> list[bool]: ...
    @property
    def drive_states(self) -> list[str | None]: ...
    @property
    def current_limited(self) -> list[bool]: ...
    @property
    def targets(self) -> _F: ...

@final
class SimulatedCia402Drives:
    def __new__(
        cls,
        platform: Platform,
        period: float,
        *,
        seed: int | None = None,
        step: float | None = None,
        rated_current: float | None = None,
        offsets: ArrayLike | None = None,
        scenario: str | None = None,
        plant_platform: Platform | None = None,
    ) -> SimulatedCia402Drives: ...
    def step(
        self, rx_images: Sequence[bytes | None], time: float | None = None
    ) -> list[bytes | None]: ...
    def inject_fault(self, leg: int, error_code: int) -> None: ...
    def inject_following_error(self, leg: int, counts: int) -> None: ...
    def silence(self, leg: int) -> None: ...
    def clear(self, leg: int) -> None: ...
    @property
    def drive_states(self) -> list[str]: ...
    @property
    def error_codes(self) -> list[int]: ...
    @property
    def position(self) -> _F: ...
    @property
    def time(self) -> float: ...

@final
class ScenarioReference:
    def __new__(cls, platform: Platform, scenario_json: str) -> ScenarioReference: ...
    def at(self, time: float) -> tuple[_F, _F, _F, _F]: ...
