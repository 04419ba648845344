"""Type stubs of the Rust extension module ``mactrack._core``."""

from typing import Self, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "MAX_ORDER",
    "MacController",
    "SolveReport",
    "__version__",
    "exact_step",
    "plant_step",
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
        T: float = 0.1,
        order: int = 3,
        epsilon: float = 0.5,
        output: str = "point",
        c: float = 0.1,
        pose_weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
        reference: str = "tracking",
        prediction: str = "measured",
        crab: bool = True,
        lateral_time_constant: float | None = None,
        skid: str = "ignore",
        skid_rate: str = "extrapolate",
        delay_steps: int = 0,
        v_max: float = 1.0,
        w_max: float = 3.0,
        wheel_radius: float = 0.05,
        axle_length: float = 0.3,
        wheel_speed_max: float | None = None,
        accel_max: float | None = None,
        angular_accel_max: float | None = None,
        max_iterations: int = 50,
        step_tolerance: float = 1e-10,
        position_noise: float = 1e-6,
        heading_noise: float = 1.7453292519943295e-6,
        eta_noise: float = 0.001,
        eta_rate_noise: float = 0.003,
        eta_jerk_noise: float = 0.01,
        position_process_noise: float = 0.0001,
        heading_process_noise: float = 0.0001,
        rho: float = 0.2,
    ) -> Self: ...
    def step(
        self,
        pose: ArrayLike,
        reference_now: ArrayLike,
        reference_next: ArrayLike,
        eta: float | None = None,
        odometry: ArrayLike | None = None,
        has_position: bool = True,
    ) -> tuple[float, float]: ...
    def reset(self) -> None: ...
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
    def last_filtered_pose(self) -> tuple[float, float, float] | None: ...
