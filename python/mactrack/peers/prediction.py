"""The nominal model the peer controllers predict with: seed eq. 6 (the skidding unicycle)
integrated by one RK4 step per sampling period, and the commands a delayed plant has been sent
but not yet applied.

A controller that is told the plant's input delay ``d`` (``controller.delay_steps``) runs the
measured pose forward through the ``d`` pending commands and decides the command for the pose
it will meet when that command takes effect, ``(k + d) T`` (the same information MAC uses).
"""

from __future__ import annotations

import math
from collections import deque

Pose = tuple[float, float, float]


def _rate(theta: float, v: float, w: float, eta: float) -> Pose:
    """Seed eq. 6: ``xdot = v cos th + eta sin th``, ``ydot = v sin th - eta cos th``,
    ``thdot = w``."""
    cos_th, sin_th = math.cos(theta), math.sin(theta)
    return v * cos_th + eta * sin_th, v * sin_th - eta * cos_th, w


def rk4_step(pose: Pose, v: float, w: float, eta: float, T: float) -> Pose:
    """The pose one period ``T`` [s] later under a constant ``(v, w)`` and skid ``eta``
    (seed eq. 6, one classical Runge-Kutta step)."""
    x, y, theta = pose
    k1 = _rate(theta, v, w, eta)
    k2 = _rate(theta + 0.5 * T * k1[2], v, w, eta)
    k3 = _rate(theta + 0.5 * T * k2[2], v, w, eta)
    k4 = _rate(theta + T * k3[2], v, w, eta)
    return (
        x + T / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
        y + T / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
        theta + T / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]),
    )


class DelayLine:
    """The last ``delay_steps`` commands sent to a plant that applies each command
    ``delay_steps`` samples late (zeros before the first, as the plant starts)."""

    def __init__(self, delay_steps: int, T: float) -> None:
        self.delay_steps = delay_steps
        self.T = T
        self._pending: deque[tuple[float, float]] = deque()
        self.reset()

    def reset(self) -> None:
        """Forgets the commands sent."""
        self._pending = deque([(0.0, 0.0)] * self.delay_steps)

    def predict(self, pose: Pose, eta: float) -> Pose:
        """The pose after the pending commands have run, ``delay_steps`` periods from now."""
        for v, w in self._pending:
            pose = rk4_step(pose, v, w, eta, self.T)
        return pose

    def push(self, command: tuple[float, float]) -> None:
        """Records the command just sent; the oldest pending one is now applied."""
        if self.delay_steps:
            self._pending.append(command)
            self._pending.popleft()
