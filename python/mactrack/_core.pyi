"""Type stubs of the Rust extension module ``mactrack._core``."""

from typing import Any, Literal, Self, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "MAX_ORDER",
    "MacController",
    "SolveReport",
    "__version__",
    "closed_loop",
    "closed_loop_batch",
    "exact_step",
    "lagged_plant_step",
    "plant_step",
    "sensor_noise",
    "settings_problem",
    "settings_schema",
    "taylor_step",
]
__version__: str
MAX_ORDER: int

def taylor_step(
    state: ArrayLike, control: ArrayLike, eta: float, T: float, order: int
) -> NDArray[np.float64]:
    """Phi_T^M of seed eq. 6 (eq. 8-11): the state after one period T [s]."""

def exact_step(state: ArrayLike, control: ArrayLike, eta: float, T: float) -> NDArray[np.float64]:
    """The exact solution of seed eq. 6 over T [s] with u and eta constant."""

def plant_step(
    state: ArrayLike, control: ArrayLike, eta_samples: ArrayLike, T: float
) -> NDArray[np.float64]:
    """One period of the simulated robot: RK4 over n substeps, eta at every half substep."""

def sensor_noise(seed: int, samples: int, scale: tuple[float, float, float]) -> NDArray[np.float64]:
    """samples x 3 standard normal draws (ChaCha8 seeded with seed) times scale."""

def closed_loop(
    settings: dict[str, Any], spec: dict[str, Any], record: bool = True, timed: bool = True
) -> dict[str, Any]:
    """One run of the built-in closed loop: metrics and, with record, the time series."""

def closed_loop_batch(
    runs: list[tuple[dict[str, Any], dict[str, Any]]],
    threads: int | None = None,
    record: bool = False,
    timed: bool = False,
) -> list[dict[str, Any]]:
    """Many runs on a rayon pool, the GIL released; one dict per run, in order."""

def settings_schema() -> list[dict[str, Any]]:
    """Every controller setting: name, section, kind, choices, default, unit, expected, doc."""

def settings_problem(settings: dict[str, Any]) -> tuple[str, str] | None:
    """The first problem with a set of settings as (key, message), or None when valid."""

def lagged_plant_step(
    state: ArrayLike,
    wheels: ArrayLike,
    control: ArrayLike,
    eta_samples: ArrayLike,
    T: float,
    wheel_time_constant: float,
) -> tuple[NDArray[np.float64], tuple[float, float], tuple[float, float]]:
    """One period of a simulated robot whose wheels lag: (state, wheels, odometry)."""

@final
class SolveReport:
    """How one solve of eq. 22-24 ended."""

    @property
    def status(self) -> str: ...
    @property
    def iterations(self) -> int: ...
    @property
    def residual(self) -> float: ...
    @property
    def converged(self) -> bool: ...

class MacController:
    """The MAC path-tracking controller (seed §4) for the skidding unicycle of eq. 6."""

    def __new__(
        cls,
        *,
        wheel_radius: float = 0.05,  # [m]
        axle_length: float = 0.3,  # [m]
        c: float = 0.1,  # [m]
        v_max: float = 1.0,  # [m/s]
        w_max: float = 3.0,  # [rad/s]
        wheel_speed_max: float | None = None,  # [rad/s]
        accel_max: float | None = None,  # [m/s^2]
        angular_accel_max: float | None = None,  # [rad/s^2]
        wheel_time_constant: float | None = None,  # [s]
        friction: float | None = None,
        T: float = 0.1,  # [s]
        order: int = 3,
        epsilon: float | None = None,
        output: Literal["point", "pose"] = "point",
        pose_weights: tuple[float, float, float] = (1.0, 1.0, 1.0),  # [1/m, 1/m, 1/rad]
        reference: Literal["tracking", "setpoint"] = "tracking",
        prediction: Literal["measured", "open-loop"] = "measured",
        crab: bool = True,
        lateral_time_constant: float | None = None,  # [s]
        skid: Literal["ignore", "known", "estimate"] = "estimate",
        skid_rate: Literal["extrapolate", "hold"] = "extrapolate",
        delay_steps: int = 0,  # [samples]
        rho: float = 0.2,  # [m/s]
        max_iterations: int = 50,
        step_tolerance: float = 1e-10,
        position_noise: float | None = None,  # [m]
        heading_noise_deg: float | None = None,  # [deg]
        eta_noise: float = 0.001,  # [m/s/sqrt(s)]
        eta_rate_noise: float = 0.003,  # [m/s^2/sqrt(s)]
        eta_jerk_noise: float = 0.01,  # [m/s^3/sqrt(s)]
        position_process_noise: float = 0.0001,  # [m/sqrt(s)]
        heading_process_noise: float = 0.0001,  # [rad/sqrt(s)]
        use_imu: bool = True,
        gyro_noise: float | None = None,  # [rad/s]
        accel_noise: float | None = None,  # [m/s^2]
        gyro_bias_walk: float = 0.0002,  # [rad/s/sqrt(s)]
        accel_bias_walk: float = 0.002,  # [m/s^2/sqrt(s)]
        eta_jerk_noise_with_imu: float = 0.1,  # [m/s^3/sqrt(s)]
        grip_hold_time: float = 4.0,  # [s]
        wheel_bias_time_constant: float = 6.0,  # [s]
    ) -> Self: ...
    def step(
        self,
        pose: ArrayLike,
        reference_now: ArrayLike,
        reference_next: ArrayLike,
        eta: float | None = None,
        odometry: ArrayLike | None = None,
        has_position: bool = True,
        imu: ArrayLike | None = None,
    ) -> tuple[float, float]: ...
    def reset(self) -> None: ...
    @property
    def settings(self) -> dict[str, Any]: ...
    @property
    def sigma(self) -> int: ...
    @property
    def T(self) -> float: ...
    @property
    def order(self) -> int: ...
    @property
    def epsilon(self) -> float: ...
    @property
    def output(self) -> str: ...
    @property
    def skid(self) -> str: ...
    @property
    def lateral_time_constant(self) -> float: ...
    @property
    def delay_steps(self) -> int: ...
    @property
    def last_report(self) -> SolveReport | None: ...
    @property
    def last_applied(self) -> tuple[float, float] | None: ...
    @property
    def last_skid(self) -> tuple[float, float] | None: ...
    @property
    def last_estimate(self) -> dict[str, float] | None: ...
    @property
    def last_filtered_pose(self) -> tuple[float, float, float] | None: ...
