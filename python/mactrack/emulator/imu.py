"""The emulated robot's optional IMU at H (protocol version 1.1, GET_IMU -> IMU).

Each GET_IMU answers the means since the previous one (or since power-up) of the yaw rate and
of H's acceleration in the body frame (x forward, y left), gravity removed. The true means come
from the physics (:class:`~mactrack.emulator.physics.RobotPhysics` keeps the integrals of
``w eta`` and ``w v``): with H moving at ``(v, -eta)`` in a frame turning at ``w``,

    mean a_x = (v(t1) - v(t0)) / dt + mean(w eta),
    mean a_y = mean(w v) - (eta(t1) - eta(t0)) / dt,

the gyro's mean the heading's change over ``dt``. The sensor adds its biases and white noise;
``*_noise`` are the standard deviations of the mean over a window of 0.1 s, scaled by
``sqrt(0.1 s / dt)`` for other windows. A mean beyond what the wire carries is clipped and the
window flagged saturated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mactrack.driver.messages import Imu
from mactrack.emulator.physics import RobotPhysics
from mactrack.kinematics import body_speeds

#: The window the noise figures are given for [s].
NOISE_WINDOW_S = 0.1
#: The largest magnitude a mean of the IMU payload carries (i16 in milli-units).
WIRE_LIMIT = 32.767


@dataclass(frozen=True)
class ImuSpec:
    """The emulated IMU: noise of a 0.1 s mean, constant biases, sample rate."""

    gyro_noise_rad_s: float = 0.002
    accel_noise_m_s2: float = 0.01
    gyro_bias_rad_s: float = 0.0
    accel_bias_m_s2: tuple[float, float] = (0.0, 0.0)
    sample_rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        for name in ("gyro_noise_rad_s", "accel_noise_m_s2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: got {value!r}; expected a number >= 0")
        biases = (self.gyro_bias_rad_s, *self.accel_bias_m_s2)
        if len(self.accel_bias_m_s2) != 2 or not all(math.isfinite(b) for b in biases):
            raise ValueError(
                f"gyro_bias_rad_s, accel_bias_m_s2: got {self.gyro_bias_rad_s!r}, "
                f"{self.accel_bias_m_s2!r}; expected a finite number and 2 finite numbers"
            )
        if not (math.isfinite(self.sample_rate_hz) and self.sample_rate_hz > 0.0):
            raise ValueError(f"sample_rate_hz: got {self.sample_rate_hz!r}; expected > 0")


class EmulatedImu:
    """Window means of ``physics``' motion since the previous :meth:`read`, with noise."""

    def __init__(self, spec: ImuSpec, physics: RobotPhysics, rng: np.random.Generator) -> None:
        self.spec = spec
        self._physics = physics
        self._rng = rng
        self._start = self._snapshot()

    def _snapshot(self) -> tuple[float, float, float, float, float, float]:
        """Time, heading, forward speed, eta and the integrals of ``w eta`` and ``w v`` now."""
        physics = self._physics
        left, right = physics.wheel_speeds_rad_s
        robot = physics.spec
        v, _ = body_speeds(left, right, robot.wheel_radius_m, robot.axle_length_m)
        turn_eta, turn_v = physics.turn_integrals
        return (physics.time_s, physics.pose[2], v, physics.eta_m_s(), turn_eta, turn_v)

    def true_means(self) -> tuple[float, float, float, float]:
        """``(window_s, gyro_z, accel_x, accel_y)`` since the window began, without errors
        (zeros for an empty window); starts the next window."""
        start, now = self._start, self._snapshot()
        self._start = now
        dt = now[0] - start[0]
        if dt <= 0.0:
            return (0.0, 0.0, 0.0, 0.0)
        gyro = (now[1] - start[1]) / dt
        accel_x = (now[2] - start[2] + now[4] - start[4]) / dt
        accel_y = (now[5] - start[5] - (now[3] - start[3])) / dt
        return (dt, gyro, accel_x, accel_y)

    def read(self, robot_time_s: float) -> Imu:
        """The IMU reply for the window ending now, at the robot clock ``robot_time_s``."""
        window_s, *true = self.true_means()
        # the samples taken in the window (a hair of slack for the clock's rounding)
        samples = min(math.floor(window_s * self.spec.sample_rate_hz + 1e-6), 0xFFFF)
        if samples == 0:
            return Imu(robot_time_s, window_s, 0.0, 0.0, 0.0, 0, False, False)
        spec = self.spec
        scale = math.sqrt(NOISE_WINDOW_S / window_s)
        noise = self._rng.standard_normal(3) * scale
        means = (
            true[0] + spec.gyro_bias_rad_s + spec.gyro_noise_rad_s * noise[0],
            true[1] + spec.accel_bias_m_s2[0] + spec.accel_noise_m_s2 * noise[1],
            true[2] + spec.accel_bias_m_s2[1] + spec.accel_noise_m_s2 * noise[2],
        )
        saturated = any(abs(m) > WIRE_LIMIT for m in means)
        gyro, accel_x, accel_y = (max(-WIRE_LIMIT, min(WIRE_LIMIT, m)) for m in means)
        return Imu(
            robot_time_s, min(window_s, 65.535), gyro, accel_x, accel_y, samples, saturated, False
        )
