"""Pure pursuit (Coulter 1992, "Implementation of the pure pursuit path tracking algorithm",
CMU-RI-TR-92-01) with a timed look-ahead and a speed law that keeps the robot on the timed
reference.

Look-ahead: the goal is the point the reference reaches ``look_ahead_s`` seconds after the
sample, ``g = p_r(kT + look_ahead_s)`` (a timed look-ahead, not a distance one). With ``g`` in
the robot frame, ``(x_g, y_g)`` at distance ``L``, the arc through the goal has curvature
``kappa = 2 y_g / L^2``.

Speed law: ``v = v_r(kT) + K_v e_x``, ``e_x`` the along-heading error of the reference point
``p_r(kT)`` in the robot frame, forward only (``v >= 0``); then ``w = v kappa``. When ``w``
would exceed ``w_max``, ``v`` is lowered so that the arc's curvature is kept.

The law assumes rolling without skid and is not told eta. When the plant delays its input by
``d`` samples the law is applied to the pose predicted ``d`` periods ahead (seed eq. 6 through
the pending commands) and the reference at ``(k + d) T``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mactrack.config import Config, RobotConfig
from mactrack.paths import path_from_config
from mactrack.peers.checks import non_negative, positive
from mactrack.peers.kinematic import KinematicPeer
from mactrack.peers.prediction import DelayLine
from mactrack.peers.reference import ReferenceTable
from mactrack.tracking import FloatArray

# Chosen by benches/tune_peers.py over look_ahead_s in {0.1, 0.15, 0.2, 0.3, 0.5, 0.7, 1} x
# speed_gain in {0.3, 1, 2, 3, 5, 10}, then fine grids of each x {0.5, 0.7, 1, 1.4, 2} around
# the winner: rms_pos_settled averaged over fig8-noslip and fig8-skid (0.19 mm and 5.0 mm), at
# most 1 % of commands at a limit. A look-ahead of about one period T aims at where the
# reference will be when the next command starts: nearly dead-beat, and sensitive to noise.
DEFAULT_LOOK_AHEAD_S = 0.105  # [s]
DEFAULT_SPEED_GAIN = 10.0  # [1/s]

#: Below this goal distance [m] the arc is undefined; the reference's turn rate is used.
_MIN_GOAL_DISTANCE = 1e-6


@dataclass(frozen=True)
class PursuitGains:
    """The look-ahead time [s] (> 0) and the speed gain K_v [1/s] (>= 0)."""

    look_ahead_s: float = DEFAULT_LOOK_AHEAD_S
    speed_gain: float = DEFAULT_SPEED_GAIN

    def __post_init__(self) -> None:
        positive("look_ahead_s", self.look_ahead_s)
        non_negative("speed_gain", self.speed_gain)


class PurePursuitTracker(KinematicPeer):
    """Pure pursuit of the timed reference, inside the robot's limits."""

    def __init__(
        self,
        reference: ReferenceTable,
        goal: ReferenceTable,
        robot: RobotConfig,
        delay: DelayLine,
        gains: PursuitGains,
        label: str = "pure-pursuit",
    ) -> None:
        super().__init__(robot, delay, label)
        self.reference = reference
        self.goal = goal
        self.gains = gains

    @classmethod
    def from_config(
        cls,
        config: Config,
        *,
        look_ahead_s: float = DEFAULT_LOOK_AHEAD_S,
        speed_gain: float = DEFAULT_SPEED_GAIN,
        label: str = "pure-pursuit",
    ) -> PurePursuitTracker:
        """Pure pursuit on the path of ``config`` with its robot limits, ``controller.T`` and
        ``controller.delay_steps``."""
        gains = PursuitGains(look_ahead_s, speed_gain)
        T, d = config.controller.T, config.controller.delay_steps
        path = path_from_config(config)
        samples = config.steps + d + 1
        return cls(
            ReferenceTable(path, T, samples),
            ReferenceTable(path, T, samples, offset_s=gains.look_ahead_s),
            config.robot,
            DelayLine(d, T),
            gains,
            label,
        )

    def command(
        self,
        k: int,
        pose: FloatArray,
        eta: float | None,
        odometry: tuple[float, float] | None = None,
        imu: tuple[float, float, float] | None = None,
    ) -> tuple[float, float]:
        x, y, theta, j = self.predicted(k, pose)
        x_r, y_r, _ = self.reference.pose(j)
        v_r, w_r = self.reference.speeds(j)
        x_g, y_g, _ = self.goal.pose(j)
        cos_th, sin_th = math.cos(theta), math.sin(theta)
        e_x = cos_th * (x_r - x) + sin_th * (y_r - y)
        goal_x = cos_th * (x_g - x) + sin_th * (y_g - y)
        goal_y = -sin_th * (x_g - x) + cos_th * (y_g - y)
        distance2 = goal_x * goal_x + goal_y * goal_y
        v = min(max(v_r + self.gains.speed_gain * e_x, 0.0), self.robot.v_max)
        if distance2 < _MIN_GOAL_DISTANCE**2:
            w = w_r
        else:
            kappa = 2.0 * goal_y / distance2
            if abs(v * kappa) > self.robot.w_max:
                v = self.robot.w_max / abs(kappa)
            w = v * kappa
        return self.issue(v, w)
