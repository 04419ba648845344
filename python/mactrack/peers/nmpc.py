"""Nonlinear model predictive control with CasADi and IPOPT.

At each sample the controller minimises, over the next ``N`` commands ``u_i = (v_i, w_i)``,

    J = sum_{i=1..N} |p_i - p_r,i|^2 + q_heading 2 (1 - cos(theta_i - theta_r,i))
        + sum_{i=0..N-1} r_v (v_i - v_r,i)^2 + r_w (w_i - w_r,i)^2     [m^2]

(``q_heading`` [m^2/rad^2], ``r_v`` [s^2], ``r_w`` [m^2 s^2/rad^2]; the solver sees ``J`` in
cm^2, a scaling only), where the poses ``x_{i+1} = RK4(x_i, u_i, eta)`` follow seed eq. 6 by
one RK4 step per period ``T``, from the measured pose (run through the commands still pending
when the plant delays its input). ``|v_i| <= v_max`` and ``|w_i| <= w_max`` are bounds of the
decision variables; with ``wheel_speed_max`` set, ``|v_i +- w_i l / 2| <= r wheel_speed_max``
are linear constraints. The first command is applied.

The problem is built once (single shooting, parameters for the pose, the skid and the
reference window) and solved every step from the previous solution shifted by one sample
(commands and multipliers, the last repeated). ``oracle=True`` is told ``eta(k)`` and holds it
over the horizon; otherwise the model has ``eta = 0``. Any IPOPT return status other than
``Solve_Succeeded`` is reported by :attr:`NmpcTracker.last_status` as is; the command is then
the solver's last iterate if finite, else the previous plan, always inside the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from mactrack.config import Config, RobotConfig
from mactrack.errors import ConfigError
from mactrack.kinematics import limit_command, rim_speeds
from mactrack.paths import path_from_config
from mactrack.peers.checks import checked_pose, non_negative
from mactrack.peers.prediction import DelayLine
from mactrack.peers.reference import ReferenceTable
from mactrack.tracking import FloatArray

DEFAULT_HORIZON = 10
DEFAULT_MAX_ITERATIONS = 100

#: The solver sees the objective in cm^2 so that sub-millimetre errors still move it.
_COST_SCALE = 1e4
#: IPOPT's initial barrier parameter: small, since every solve starts near the solution.
_WARM_MU_INIT = 1e-4
#: IPOPT's status of a solve that met its tolerances.
_SUCCESS = "Solve_Succeeded"


@dataclass(frozen=True)
class NmpcWeights:
    """The weights of the objective next to the position term (all >= 0): ``q_heading``
    [m^2/rad^2], ``r_v`` [s^2], ``r_w`` [m^2 s^2/rad^2]."""

    q_heading: float
    r_v: float
    r_w: float

    def __post_init__(self) -> None:
        for name in ("q_heading", "r_v", "r_w"):
            non_negative(name, getattr(self, name))


# Chosen by benches/tune_peers.py over q_heading in {0, 1e-4, 1e-3, 1e-2} x r_v = r_w in
# {1e-6, 1e-5, 1e-4, 1e-3}, then three fine grids of each weight x {1/3, 1, 3} around the
# winner: rms_pos_settled averaged over fig8-noslip and fig8-skid, zero solver failures, at
# most 1 % of commands at a limit, the smoothest within 5 % of the best. Both variants want
# (nearly) no input weight: told nothing, 0.00 mm and 6.4 mm; told eta, 0.00 mm and 0.11 mm.
#: The tuned weights, by whether the controller is told eta.
TUNED_WEIGHTS = {
    False: NmpcWeights(q_heading=0.0, r_v=1e-6 / 27, r_w=1e-6 / 3),
    True: NmpcWeights(q_heading=0.0, r_v=1e-6 / 27, r_w=1e-6 / 27),
}


def _eq6(x: Any, u: Any, eta: Any) -> Any:
    """Seed eq. 6: the skidding unicycle's rate ``[xdot, ydot, thdot]``, as a CasADi
    expression for the NLP (the numeric eq. 6 and its RK4 step are the Rust core's,
    :func:`mactrack.plant_step`)."""
    cos_th, sin_th = ca.cos(x[2]), ca.sin(x[2])
    return ca.vertcat(u[0] * cos_th + eta * sin_th, u[0] * sin_th - eta * cos_th, u[1])


def _rk4(x: Any, u: Any, eta: Any, T: float) -> Any:
    """One classical Runge-Kutta step of seed eq. 6 over ``T`` [s]."""
    k1 = _eq6(x, u, eta)
    k2 = _eq6(x + 0.5 * T * k1, u, eta)
    k3 = _eq6(x + 0.5 * T * k2, u, eta)
    k4 = _eq6(x + T * k3, u, eta)
    return x + T / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


class NmpcProblem:
    """The parametric NLP of one NMPC step, built once: decision ``U`` (``2 N``, column
    ``i`` is ``u_i``), parameters ``[x0 (3), eta, reference poses (3 N), reference speeds
    (2 N)]``."""

    def __init__(
        self, T: float, horizon: int, weights: NmpcWeights, robot: RobotConfig, max_iterations: int
    ) -> None:
        self.horizon = horizon
        controls = ca.SX.sym("U", 2, horizon)
        start = ca.SX.sym("x0", 3)
        eta = ca.SX.sym("eta")
        poses = ca.SX.sym("Xr", 3, horizon)
        speeds = ca.SX.sym("Ur", 2, horizon)
        x = start
        cost = 0
        for i in range(horizon):
            u = controls[:, i]
            x = _rk4(x, u, eta, T)
            error = x[:2] - poses[:2, i]
            cost += ca.dot(error, error)
            cost += weights.q_heading * 2 * (1 - ca.cos(x[2] - poses[2, i]))
            cost += weights.r_v * (u[0] - speeds[0, i]) ** 2
            cost += weights.r_w * (u[1] - speeds[1, i]) ** 2
        constraints = []
        if robot.wheel_speed_max is not None:
            for i in range(horizon):
                left, right = rim_speeds(controls[0, i], controls[1, i], robot.axle_length)
                constraints += [right, left]
        nlp: dict[str, Any] = {
            "x": ca.vec(controls),
            "p": ca.vertcat(start, eta, ca.vec(poses), ca.vec(speeds)),
            "f": _COST_SCALE * cost,
            "g": ca.vertcat(*constraints),
        }
        options: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": max_iterations,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": _WARM_MU_INIT,
        }
        self.solver = ca.nlpsol("nmpc", "ipopt", nlp, options)
        self.lower_u = np.tile([-robot.v_max, -robot.w_max], horizon)
        self.upper_u = -self.lower_u
        rim = robot.wheel_radius * robot.wheel_speed_max if robot.wheel_speed_max else 0.0
        self.lower_g = np.full(len(constraints), -rim)
        self.upper_g = np.full(len(constraints), rim)

    def solve(
        self, parameters: FloatArray, guess: FloatArray, lam_u: FloatArray, lam_g: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, str]:
        """The plan ``U`` (flat, ``2 N``), its bound and constraint multipliers, and IPOPT's
        return status."""
        result = self.solver(
            x0=guess,
            p=parameters,
            lbx=self.lower_u,
            ubx=self.upper_u,
            lbg=self.lower_g,
            ubg=self.upper_g,
            lam_x0=lam_u,
            lam_g0=lam_g,
        )
        status = str(self.solver.stats()["return_status"])
        return (
            np.asarray(result["x"]).ravel(),
            np.asarray(result["lam_x"]).ravel(),
            np.asarray(result["lam_g"]).ravel(),
            status,
        )


def _shifted(per_step: FloatArray) -> FloatArray:
    """Values of two per step (commands, their multipliers) one step on, the last repeated."""
    if len(per_step) == 0:
        return per_step
    return np.concatenate([per_step[2:], per_step[-2:]])


class NmpcTracker:
    """NMPC on a tabulated reference; ``oracle`` controllers are told ``eta(k)``."""

    def __init__(
        self,
        problem: NmpcProblem,
        reference: ReferenceTable,
        robot: RobotConfig,
        delay: DelayLine,
        oracle: bool,
        label: str,
    ) -> None:
        self.problem = problem
        self.reference = reference
        self.robot = robot
        self.delay = delay
        self.wants_eta = oracle
        self.label = label
        self.reset()

    @classmethod
    def from_config(
        cls,
        config: Config,
        *,
        oracle: bool = False,
        horizon: int = DEFAULT_HORIZON,
        q_heading: float | None = None,
        r_v: float | None = None,
        r_w: float | None = None,
        max_iterations: int = DEFAULT_MAX_ITERATIONS,
        label: str = "nmpc",
    ) -> NmpcTracker:
        """NMPC on the path of ``config`` with its robot limits, ``controller.T`` and
        ``controller.delay_steps``; a weight left out is the tuned one of the variant
        (:data:`TUNED_WEIGHTS`)."""
        for name, value in (("horizon", horizon), ("max_iterations", max_iterations)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"{name} = {value!r}: expected an integer >= 1")
        tuned = TUNED_WEIGHTS[oracle]
        weights = NmpcWeights(
            tuned.q_heading if q_heading is None else q_heading,
            tuned.r_v if r_v is None else r_v,
            tuned.r_w if r_w is None else r_w,
        )
        T, d = config.controller.T, config.controller.delay_steps
        problem = NmpcProblem(T, horizon, weights, config.robot, max_iterations)
        reference = ReferenceTable(path_from_config(config), T, config.steps + d + horizon + 1)
        return cls(problem, reference, config.robot, DelayLine(d, T), oracle, label)

    def reset(self) -> None:
        self.delay.reset()
        self._plan: FloatArray | None = None
        self._lam_u = np.zeros(2 * self.problem.horizon)
        self._lam_g = np.zeros(len(self.problem.lower_g))
        self._status = _SUCCESS
        self._eta = 0.0
        self._iterations = 0

    def command(
        self,
        k: int,
        pose: FloatArray,
        eta: float | None,
        odometry: tuple[float, float] | None = None,
        imu: tuple[float, float, float] | None = None,
    ) -> tuple[float, float]:
        self._eta = float(eta) if self.wants_eta and eta is not None else 0.0
        if not math.isfinite(self._eta):
            raise ConfigError(f"eta = {eta}: expected a finite number [m/s]")
        start = self.delay.predict(checked_pose(pose), self._eta)
        n = self.problem.horizon
        j = k + self.delay.delay_steps
        poses, _ = self.reference.window(j + 1, n)
        _, speeds = self.reference.window(j, n)
        parameters = np.concatenate([start, [self._eta], poses.ravel(), speeds.ravel()])
        if self._plan is None:
            guess = np.clip(speeds.ravel(), self.problem.lower_u, self.problem.upper_u)
        else:
            guess = _shifted(self._plan)
        plan, lam_u, lam_g, self._status = self.problem.solve(
            parameters, guess, _shifted(self._lam_u), _shifted(self._lam_g)
        )
        self._iterations = int(self.problem.solver.stats()["iter_count"])
        if np.all(np.isfinite(plan)) and np.all(np.isfinite(lam_u)) and np.all(np.isfinite(lam_g)):
            self._plan, self._lam_u, self._lam_g = plan, lam_u, lam_g
        else:
            self._plan = guess
        command = limit_command(self.robot, float(self._plan[0]), float(self._plan[1]))
        self.delay.push(command)
        return command

    @property
    def last_status(self) -> str:
        return "converged" if self._status == _SUCCESS else self._status

    @property
    def last_eta(self) -> float:
        return self._eta

    @property
    def last_eta_rate(self) -> float:
        return 0.0

    @property
    def last_solve(self) -> tuple[int, float]:
        """IPOPT's iterations; an NLP has no residual of eq. 24 (NaN)."""
        return self._iterations, math.nan
