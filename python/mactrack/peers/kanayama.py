"""The tracking law of Kanayama, Kimura, Miyazaki and Noguchi (1990), "A stable tracking
control method for an autonomous mobile robot", ICRA 1990.

With the error of the reference pose in the robot frame,
``e_x = cos th (x_r - x) + sin th (y_r - y)``, ``e_y = -sin th (x_r - x) + cos th (y_r - y)``,
``e_th = theta_r - theta``, the command is

    v = v_r cos e_th + Kx e_x
    w = w_r + v_r (Ky e_y + Kth sin e_th)

with the reference pose and speeds of the path at the sample time. The law assumes rolling
without skid and is not told eta. When the plant delays its input by ``d`` samples the law is
applied to the pose predicted ``d`` periods ahead (seed eq. 6 through the pending commands) and
the reference at ``(k + d) T``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mactrack.config import Config, RobotConfig
from mactrack.paths import path_from_config
from mactrack.peers.checks import positive
from mactrack.peers.kinematic import KinematicPeer
from mactrack.peers.prediction import DelayLine
from mactrack.peers.reference import ReferenceTable
from mactrack.tracking import FloatArray

# Chosen by benches/tune_peers.py over Kx in {0.3, 1, 3, 10} x Ky in {10, 30, 100, 200, 300,
# 1000} x Kth in {0.5, 1, 2, 5, 10}, then fine grids of each gain x {0.5, 0.7, 1, 1.4, 2}
# around the winner: rms_pos_settled averaged over fig8-noslip and fig8-skid (0.41 mm and
# 3.1 mm), at most 1 % of commands at a limit. The damping is low (Kth / (2 sqrt(Ky)) = 0.21):
# on a straight line faster than about 0.3 m/s (v_r sqrt(Ky) T > 0.7) the sampled loop keeps a
# limit cycle of a few mm (7 mm at 0.4 m/s); the figure-eight is slower most of the lap.
DEFAULT_KX = 5.0  # [1/s]
DEFAULT_KY = 560.0  # [1/m^2]
DEFAULT_KTH = 9.8  # [1/m]


@dataclass(frozen=True)
class KanayamaGains:
    """The gains of the law, all > 0 (Kanayama 1990's stability condition)."""

    Kx: float = DEFAULT_KX  # [1/s]
    Ky: float = DEFAULT_KY  # [1/m^2]
    Kth: float = DEFAULT_KTH  # [1/m]

    def __post_init__(self) -> None:
        for name in ("Kx", "Ky", "Kth"):
            positive(name, getattr(self, name))


class KanayamaTracker(KinematicPeer):
    """Kanayama 1990 on a tabulated reference, inside the robot's limits."""

    def __init__(
        self,
        reference: ReferenceTable,
        robot: RobotConfig,
        delay: DelayLine,
        gains: KanayamaGains,
        label: str = "kanayama",
    ) -> None:
        super().__init__(robot, delay, label)
        self.reference = reference
        self.gains = gains

    @classmethod
    def from_config(
        cls,
        config: Config,
        *,
        Kx: float = DEFAULT_KX,
        Ky: float = DEFAULT_KY,
        Kth: float = DEFAULT_KTH,
        label: str = "kanayama",
    ) -> KanayamaTracker:
        """The law on the path of ``config`` with its robot limits, ``controller.T`` and
        ``controller.delay_steps``."""
        T, d = config.controller.T, config.controller.delay_steps
        reference = ReferenceTable(path_from_config(config), T, config.steps + d + 1)
        return cls(reference, config.robot, DelayLine(d, T), KanayamaGains(Kx, Ky, Kth), label)

    def command(
        self,
        k: int,
        pose: FloatArray,
        eta: float | None,
        odometry: tuple[float, float] | None = None,
        imu: tuple[float, float, float] | None = None,
    ) -> tuple[float, float]:
        x, y, theta, j = self.predicted(k, pose)
        x_r, y_r, theta_r = self.reference.pose(j)
        v_r, w_r = self.reference.speeds(j)
        cos_th, sin_th = math.cos(theta), math.sin(theta)
        dx, dy = x_r - x, y_r - y
        e_x = cos_th * dx + sin_th * dy
        e_y = -sin_th * dx + cos_th * dy
        e_th = theta_r - theta
        g = self.gains
        v = v_r * math.cos(e_th) + g.Kx * e_x
        w = w_r + v_r * (g.Ky * e_y + g.Kth * math.sin(e_th))
        return self.issue(v, w)
