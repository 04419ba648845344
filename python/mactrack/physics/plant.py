"""The robot of :mod:`mactrack.physics.build` simulated by MuJoCo, seen as the controller sees
a robot: a pose of H in, a command ``(v, w)`` out, one sampling period per command.

A command becomes wheel angular-speed targets through the robot's r and l (seed eq. 2-3,
:func:`mactrack.kinematics.wheel_speeds`), after the robot's own limits and the input delay of
``[plant]`` (:class:`~mactrack.kinematics.CommandLine`, as the simulated plant of
:mod:`mactrack.plant`). The wheel-speed loops and the contacts decide what the robot
then does; the heading is kept continuous (no wrap), as the simulated plant of
:mod:`mactrack.plant` keeps it.

With ``[sensors.imu]`` the model carries an accelerometer and a gyro on a site at H
(:func:`~mactrack.physics.build.robot_mjcf`), read after every physics step and averaged over
each period: MuJoCo's accelerometer measures the acceleration less gravity (the proper
acceleration: ``+g`` up at rest) in the site's frame; it is turned to the world, gravity is
added back, and the horizontal part is turned into the heading's frame (x forward, y left), as
DU ROBO protocol 1.1 reports it for a level robot. The gyro's rate is turned to the world and
its vertical part, the yaw rate, kept.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mactrack.config import Config
from mactrack.imu import ImuMeans
from mactrack.kinematics import CommandLine, body_speeds, wheel_speeds
from mactrack.metrics import wrap_angle
from mactrack.physics.build import RobotBuild, robot_mjcf
from mactrack.physics.skid import FloatArray, heading_from_quaternion, lateral_skid_velocity

#: How long the robot stands on the floor, wheels held, before the run starts [s].
SETTLE_TIME_S = 0.5


class MujocoPlant:
    """The robot on a floor of Coulomb ``friction``; :meth:`apply` runs one period."""

    def __init__(self, config: Config, friction: float, build: RobotBuild | None = None) -> None:
        self.build = build if build is not None else RobotBuild()
        self.robot = config.robot
        self.friction = friction
        has_imu = config.sensors is not None and config.sensors.imu is not None
        self.model = mujoco.MjModel.from_xml_string(
            robot_mjcf(self.robot, self.build, friction, imu=has_imu)
        )
        self.data = mujoco.MjData(self.model)
        period = config.controller.T
        self.period = period
        self.substeps = self.build.substeps(period)
        self._commands = CommandLine(self.robot, config.plant.delay_steps)
        self._heading = 0.0
        self._left = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, "wheel_left")
        self._right = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, "wheel_right")
        left_joint = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "wheel_left")
        right_joint = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "wheel_right")
        self._wheel_dofs = (
            int(self.model.jnt_dofadr[left_joint]),
            int(self.model.jnt_dofadr[right_joint]),
        )
        self._wheel_angles = (
            int(self.model.jnt_qposadr[left_joint]),
            int(self.model.jnt_qposadr[right_joint]),
        )
        self._odometry = (0.0, 0.0)
        self._imu: ImuMeans | None = None
        self._imu_site = (
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "imu") if has_imu else -1
        )
        if has_imu:
            accel = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_accel")
            gyro = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_gyro")
            self._accel_at = int(self.model.sensor_adr[accel])
            self._gyro_at = int(self.model.sensor_adr[gyro])

    def place(self, pose: FloatArray, speeds: tuple[float, float] = (0.0, 0.0)) -> None:
        """Sets the robot down with H at ``pose = [x, y, theta]``, lets it settle on its
        contacts for :data:`SETTLE_TIME_S` with the wheels held, then (when ``speeds`` are not
        zero) gives the base and the wheels the rolling motion of ``speeds = (v, w)``."""
        mujoco.mj_resetData(self.model, self.data)
        x, y, theta = (float(p) for p in pose)
        self.data.qpos[0:3] = (x, y, self.robot.wheel_radius)
        self.data.qpos[3:7] = (math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta))
        self.data.ctrl[:] = 0.0
        mujoco.mj_step(self.model, self.data, int(round(SETTLE_TIME_S / self.build.timestep_s)))
        yaw = heading_from_quaternion(self.data.qpos[3:7])
        self._heading = theta + float(wrap_angle(yaw - theta))
        v, w = speeds
        if v or w:
            self.data.qvel[0:3] = (v * math.cos(yaw), v * math.sin(yaw), 0.0)
            self.data.qvel[3:6] = (0.0, 0.0, w)
            left, right = self._wheel_targets(v, w)
            self.data.qvel[self._wheel_dofs[0]] = left
            self.data.qvel[self._wheel_dofs[1]] = right
            self.data.ctrl[self._left] = left
            self.data.ctrl[self._right] = right
        self._commands.reset((v, w))

    def pose(self) -> FloatArray:
        """``[x_H, y_H, theta]`` now [m, m, rad], the heading continuous across +-pi."""
        yaw = heading_from_quaternion(self.data.qpos[3:7])
        self._heading += float(wrap_angle(yaw - self._heading))
        return np.array([self.data.qpos[0], self.data.qpos[1], self._heading])

    def skid_velocity(self) -> float:
        """The lateral skid velocity of H now, seed eq. 5 [m/s] (positive to the right)."""
        heading = heading_from_quaternion(self.data.qpos[3:7])
        return float(lateral_skid_velocity(self.data.qvel[0:2], heading))

    def skid(self, k: int) -> float:
        """The skid velocity at sample ``k``: measured now, as :meth:`skid_velocity`."""
        return self.skid_velocity()

    def apply(self, k: int, command: tuple[float, float]) -> tuple[float, float]:
        """Receives the command of sample ``k``, runs one sampling period with the command due
        now (``[plant].delay_steps`` samples old, within the robot's limits) and returns it."""
        v, w = self._commands.send(command)
        left, right = self._wheel_targets(v, w)
        self.data.ctrl[self._left] = left
        self.data.ctrl[self._right] = right
        before = self._wheel_angle_pair()
        if self._imu_site >= 0:
            self._imu = self._step_with_imu()
        else:
            mujoco.mj_step(self.model, self.data, self.substeps)
        after = self._wheel_angle_pair()
        # what wheel encoders report: the mean wheel speeds over the period, seed eq. 2-3
        turn_left, turn_right = ((a - b) / self.period for a, b in zip(after, before, strict=True))
        self._odometry = body_speeds(
            turn_left, turn_right, self.robot.wheel_radius, self.robot.axle_length
        )
        return v, w

    def odometry(self) -> tuple[float, float]:
        """``(v, w)`` [m/s, rad/s] from the wheels' rotation over the last period, as wheel
        encoders measure it (it does not see sideways sliding)."""
        return self._odometry

    def imu(self) -> ImuMeans | None:
        """The IMU's true means over the last period, ``(gyro_z, accel_x, accel_y)`` [rad/s,
        m/s^2], from MuJoCo's sensors at H (None without ``[sensors.imu]`` or before the first
        period)."""
        return self._imu

    def _step_with_imu(self) -> ImuMeans:
        """Runs one period a physics step at a time; the means of the IMU's readings, one per
        timestep: the acceleration of each step and the rate the step turned by."""
        gravity = np.asarray(self.model.opt.gravity, dtype=float)
        frame = self.data.site_xmat[self._imu_site]
        sums = np.zeros(3)
        first_yaw_rate = 0.0
        for step in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
            rotation = frame.reshape(3, 3)
            sensed = self.data.sensordata
            accel = rotation @ sensed[self._accel_at : self._accel_at + 3] + gravity
            # the heading's frame (the site's x axis laid flat) halfway through the step: the
            # step's velocity change, which the reading is, turns the velocity from its start
            # to its end (semi-implicit Euler)
            start = math.atan2(rotation[1, 0], rotation[0, 0])
            end = heading_from_quaternion(self.data.qpos[3:7])
            forward = start + 0.5 * math.remainder(end - start, 2.0 * math.pi)
            cos_h, sin_h = math.cos(forward), math.sin(forward)
            yaw_rate = float(rotation[2] @ sensed[self._gyro_at : self._gyro_at + 3])
            first_yaw_rate = yaw_rate if step == 0 else first_yaw_rate
            sums[0] += yaw_rate
            sums[1] += cos_h * accel[0] + sin_h * accel[1]
            sums[2] += -sin_h * accel[0] + cos_h * accel[1]
        # the step turns the base by its new rate (semi-implicit Euler): the gyro's samples are
        # the rates of the states after each step, the last one that of the state now (the
        # base's angular velocity, in its own frame in qvel, turned to the world)
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, self.data.qpos[3:7])
        sums[0] += float(rotation.reshape(3, 3)[2] @ self.data.qvel[3:6]) - first_yaw_rate
        gyro_z, accel_x, accel_y = sums / self.substeps
        return (float(gyro_z), float(accel_x), float(accel_y))

    def _wheel_angle_pair(self) -> tuple[float, float]:
        return (
            float(self.data.qpos[self._wheel_angles[0]]),
            float(self.data.qpos[self._wheel_angles[1]]),
        )

    def _wheel_targets(self, v: float, w: float) -> tuple[float, float]:
        """``(omega_l, omega_r)`` [rad/s] of seed eq. 2-3 for ``(v, w)``."""
        return wheel_speeds(v, w, self.robot.wheel_radius, self.robot.axle_length)
