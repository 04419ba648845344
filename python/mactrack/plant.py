"""The simulated robot of docs/scenarios.md: seed eq. 6 with ``eta(t)`` evaluated
continuously, integrated by RK4 over ``substeps`` per sampling period (in the Rust core), with
an input delay and the robot's own limits (:class:`~mactrack.kinematics.CommandLine`) and, with
``[plant] wheel_time_constant``, wheels whose speeds follow the command with a first-order lag.
Its wheel encoders report the mean speeds the wheels turned over each period; with
``[sensors.imu]`` its IMU the true means of :func:`~mactrack.imu.window_means` (to which
:class:`~mactrack.imu.SimulatedImu` adds the sensor's errors).

The skid acts with the robot's motion (:func:`~mactrack.skid.skid_share`): in full while the
faster wheel's rim moves at ``[skid] full_speed`` or more, in proportion below, not at all at
standstill. The command is held over a period, so the share is one number per period.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mactrack._core import lagged_plant_step, plant_step
from mactrack.config import Config
from mactrack.imu import ImuMeans, window_means
from mactrack.kinematics import CommandLine
from mactrack.skid import SkidProfile, rim_speed, skid_share

FloatArray = NDArray[np.float64]


class Plant:
    """The robot being simulated; :meth:`apply` advances it one sampling period."""

    def __init__(self, config: Config, skid: SkidProfile, start: FloatArray) -> None:
        self.robot = config.robot
        self.period = config.controller.T
        self.full_speed = config.skid.full_speed
        self.substeps = config.plant.substeps
        self.state = np.array(start, dtype=float)
        self.wheel_time_constant = config.plant.wheel_time_constant
        self._wheels = (0.0, 0.0)
        self._odometry: tuple[float, float] | None = None
        self._imu: ImuMeans | None = None
        #: Only a robot with an IMU (``[sensors.imu]``) works out its means.
        self._with_imu = config.sensors is not None and config.sensors.imu is not None
        #: H's body-frame velocity (forward, left) at the end of the last period.
        self._velocity: tuple[float, float] | None = None
        self._eta = skid.eta(np.arange(config.steps + 1) * self.period)
        self._commands = CommandLine(config.robot, config.plant.delay_steps)
        # eta at every RK4 stage time of every period k: t_k + j T / (2 n), j = 0 .. 2n
        stages = np.arange(2 * self.substeps + 1) * self.period / (2 * self.substeps)
        starts = np.arange(config.steps) * self.period
        self._eta_samples = np.ascontiguousarray(skid.eta(starts[:, None] + stages[None, :]))

    def pose(self) -> FloatArray:
        """The true pose ``[x, y, theta]`` now."""
        return self.state.copy()

    def skid(self, k: int) -> float:
        """``eta`` of the profile at sample ``k`` [m/s], which acts in full on a moving robot."""
        return float(self._eta[k])

    def place_rolling(self, speeds: tuple[float, float]) -> None:
        """Starts the wheels already turning at ``speeds = (v, w)``."""
        self._wheels = speeds

    def odometry(self) -> tuple[float, float] | None:
        """The mean ``(v, w)`` the wheels turned over the last period (None before the first)."""
        return self._odometry

    def imu(self) -> ImuMeans | None:
        """The true IMU means over the last period (None before the first, or on a robot
        without ``[sensors.imu]``)."""
        return self._imu

    def apply(self, k: int, command: tuple[float, float]) -> tuple[float, float]:
        """Receives the command of sample ``k``, runs the period ``[kT, (k+1)T)`` with the
        command due now (``delay_steps`` samples old), and returns that applied command."""
        applied = self._commands.send(command)
        share = skid_share(rim_speed(*applied, self.robot.axle_length), self.full_speed)
        eta_samples = share * self._eta_samples[k]
        before, wheels = self.state, self._wheels
        if self.wheel_time_constant > 0:
            self.state, self._wheels, self._odometry = lagged_plant_step(
                self.state,
                self._wheels,
                applied,
                eta_samples,
                self.period,
                self.wheel_time_constant,
            )
        else:
            self.state = plant_step(self.state, applied, eta_samples, self.period)
            self._odometry = applied
        if self._with_imu:
            self._imu = self._imu_means(before, wheels, applied, eta_samples)
        return applied

    def _imu_means(
        self,
        before: FloatArray,
        wheels: tuple[float, float],
        applied: tuple[float, float],
        eta_samples: FloatArray,
    ) -> ImuMeans:
        """The true IMU means of the period just run from ``before`` with the wheels at
        ``wheels``, the command ``applied`` and the skid ``eta_samples``."""
        if self.wheel_time_constant > 0:
            # the lag's exact speeds at the times of eta_samples
            times = np.linspace(0.0, self.period, len(eta_samples))
            decay = np.exp(-times / self.wheel_time_constant)[:, None]
            speeds = np.asarray(applied) + (np.asarray(wheels) - np.asarray(applied)) * decay
        else:
            speeds = np.tile(np.asarray(applied, dtype=float), (len(eta_samples), 1))
        velocity = np.column_stack([speeds[:, 0], -eta_samples])
        start = self._velocity if self._velocity is not None else tuple(velocity[0])
        self._velocity = (float(velocity[-1, 0]), float(velocity[-1, 1]))
        return window_means(
            float(self.state[2] - before[2]),
            start,
            self._velocity,
            speeds[:, 1],
            velocity,
            self.period,
        )
