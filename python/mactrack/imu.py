"""The simulated IMU of ``[sensors.imu]``: what DU ROBO protocol 1.1 reports, the means over
each sampling period of the yaw rate and of the acceleration of H in the body frame (REP-103:
x forward, y left), gravity removed.

The true means come from the robot's motion (:func:`window_means`); :class:`SimulatedImu` adds
the sensor's biases, their random walks and the white noise of the means. In the skid model
(seed eq. 5-6, ``eta`` positive to the robot's right) H moves at ``(v, -eta)`` in the body
frame, which turns at ``w``; its acceleration there is

    a = d(v, -eta)/dt + w x (v, -eta) = (dv/dt + w eta, w v - d(eta)/dt),

so the window mean is the change of the body-frame velocity over the window divided by its
length, plus the mean of ``w x velocity`` (:func:`window_means`, exact for a velocity that
jumps: the jump lands in the window that follows it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from mactrack.config import Config, ImuConfig

FloatArray = NDArray[np.float64]
#: ``(gyro_z [rad/s], accel_x [m/s^2], accel_y [m/s^2])``: one window's means.
ImuMeans = tuple[float, float, float]


def simpson_mean(samples: FloatArray) -> float:
    """The mean over a window of a function sampled at ``2 n + 1`` equally spaced times, ends
    included (composite Simpson's rule)."""
    count = len(samples)
    if count % 2 == 0 or count < 3:
        raise ValueError(f"simpson_mean: {count} samples: expected an odd number >= 3")
    weights = np.ones(count)
    weights[1:-1:2] = 4.0
    weights[2:-1:2] = 2.0
    return float(weights @ samples) / (3.0 * (count - 1))


def window_means(
    heading_change: float,
    velocity_before: Sequence[float],
    velocity_after: Sequence[float],
    turn_rate: FloatArray,
    velocity: FloatArray,
    period: float,
) -> ImuMeans:
    """The true IMU means over one window of length ``period``.

    ``heading_change`` is the heading's change over the window [rad] (wrapped to a half
    turn: the gyro's mean is it over ``period``); ``velocity_before`` and ``velocity_after``
    are H's body-frame velocity ``(forward, left)`` [m/s] at the end of the previous window
    and at the end of this one; ``turn_rate`` [rad/s] and ``velocity`` (rows ``(forward,
    left)``) are sampled at ``2 n + 1`` equally spaced times over the window, ends included.
    """
    wrapped = math.remainder(heading_change, 2.0 * math.pi)
    forward, left = velocity[:, 0], velocity[:, 1]
    accel_x = (velocity_after[0] - velocity_before[0]) / period - simpson_mean(turn_rate * left)
    accel_y = (velocity_after[1] - velocity_before[1]) / period + simpson_mean(turn_rate * forward)
    return (wrapped / period, accel_x, accel_y)


class SimulatedImu:
    """The sensor of ``[sensors.imu]``: true means plus bias (random walks from the biases at
    the start) plus white noise, all drawn up front from ``[sensors] seed`` (a stream of its own,
    so the position noise is the same with and without an IMU)."""

    def __init__(self, imu: ImuConfig, seed: int, windows: int, period: float) -> None:
        self.config = imu
        generator = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
        scale = np.array([imu.gyro_noise, imu.accel_noise, imu.accel_noise])
        self.noise = generator.standard_normal((windows, 3)) * scale
        walk = np.array([imu.gyro_bias_walk, imu.accel_bias_walk, imu.accel_bias_walk])
        steps = generator.standard_normal((windows, 3)) * walk * math.sqrt(period)
        start = np.array([imu.gyro_bias, *imu.accel_bias])
        #: The bias of each window's means, ``(gyro, accel_x, accel_y)``.
        self.bias = start + np.cumsum(steps, axis=0) - steps[0]

    @classmethod
    def from_config(cls, config: Config) -> SimulatedImu | None:
        """The IMU of a configuration, or None when ``[sensors.imu]`` is absent."""
        sensors = config.sensors
        if sensors is None or sensors.imu is None:
            return None
        return cls(sensors.imu, sensors.seed, config.steps + 1, config.controller.T)

    def measure(self, window: int, true: ImuMeans) -> ImuMeans:
        """What the IMU reports for ``window`` whose true means are ``true``."""
        g, ax, ay = np.asarray(true, dtype=float) + self.bias[window] + self.noise[window]
        return (float(g), float(ax), float(ay))
