"""The DU ROBO's behaviour: what it does with each request and what it answers.

Follows docs/protocol.md, "Behaviour of the robot" (version 1.1 with ``imu``: GET_IMU answers
the IMU's means since the previous one; without an IMU it is answered with ERROR code 2, and a
robot of ``protocol = "1"`` does not know it at all): wheel speeds beyond the limit are
clipped and ACKed with status 1; with the motors disabled by a fault, SET_WHEELS is ACKed with
status 2 and ignored; the watchdog (default 300 ms) stops the motors when no SET_WHEELS came
within its timeout, and its flag stays set until the next SET_WHEELS.  Time is the host's
monotonic clock; the robot clock counts from the device's start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mactrack.driver.messages import (
    Ack,
    AckStatus,
    ErrorCode,
    ErrorReply,
    GetImu,
    GetState,
    Info,
    Message,
    Ping,
    Reply,
    SetWatchdog,
    SetWheels,
    State,
    Stop,
)
from mactrack.emulator.faults import FaultSpec
from mactrack.emulator.imu import EmulatedImu, ImuSpec
from mactrack.emulator.physics import RobotPhysics, RobotSpec
from mactrack.emulator.sensors import Sensors, SensorSpec

#: The watchdog timeout a DU ROBO starts with (protocol, "Behaviour of the robot") [s].
DEFAULT_WATCHDOG_S = 0.3


@dataclass(frozen=True)
class EmulatorSpec:
    """Everything that defines one emulated robot."""

    robot: RobotSpec = field(default_factory=RobotSpec)
    sensors: SensorSpec = field(default_factory=SensorSpec)
    faults: FaultSpec = field(default_factory=FaultSpec)
    watchdog_s: float = DEFAULT_WATCHDOG_S
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0
    #: The robot's IMU (protocol 1.1), None without one.
    imu: ImuSpec | None = None
    #: The protocol version the robot speaks: "1.1", or "1" (it knows no GET_IMU).
    protocol: str = "1.1"

    def __post_init__(self) -> None:
        if self.protocol not in ("1", "1.1"):
            raise ValueError(f"protocol: got {self.protocol!r}; expected '1' or '1.1'")
        if self.protocol == "1" and self.imu is not None:
            raise ValueError("imu: a robot of protocol version 1 has no IMU; expected None")
        if not (math.isfinite(self.watchdog_s) and self.watchdog_s >= 0.0):
            raise ValueError(f"watchdog_s: got {self.watchdog_s!r}; expected a time >= 0 s")
        if not all(math.isfinite(value) for value in self.start_pose):
            raise ValueError(f"start_pose: got {self.start_pose!r}; expected finite numbers")


@dataclass(frozen=True, slots=True)
class TruthSample:
    """The emulated robot's true pose and motion at one robot time."""

    robot_time_s: float
    x_m: float
    y_m: float
    theta_rad: float
    eta_m_s: float
    left_rad_s: float
    right_rad_s: float


class DuRoboDevice:
    """The robot behind the link: physics, sensors, motors, watchdog, replies."""

    def __init__(
        self,
        spec: EmulatorSpec,
        eta_m_s: Callable[[float], float],
        start_s: float,
        encoder_modulus: int,
        clock_modulus_s: float,
    ) -> None:
        self.spec = spec
        rng = np.random.default_rng(spec.seed)
        self.physics = RobotPhysics(spec.robot, eta_m_s, spec.start_pose)
        self._sensors = Sensors(spec.sensors, self.physics, encoder_modulus, rng)
        self._imu = (
            EmulatedImu(spec.imu, self.physics, np.random.default_rng([spec.seed, 2]))
            if spec.imu is not None
            else None
        )
        self._start_s = start_s
        self._clock_modulus_s = clock_modulus_s
        self.watchdog_s = spec.watchdog_s
        self.watchdog_tripped = False
        self.motor_fault = False
        self._last_set_wheels_s = start_s

    def advance(self, now_s: float) -> None:
        """Bring the robot to ``now_s``, stopping the motors where the watchdog trips."""
        if (
            self.watchdog_s > 0.0
            and not self.watchdog_tripped
            and now_s - self._last_set_wheels_s > self.watchdog_s
        ):
            self.physics.advance(self._last_set_wheels_s + self.watchdog_s - self._start_s)
            self.physics.set_command(0.0, 0.0)
            self.watchdog_tripped = True
        self.physics.advance(now_s - self._start_s)

    def disable_motors(self, now_s: float) -> None:
        """A motor fault from ``now_s`` on: motors stopped, flag set, SET_WHEELS refused."""
        self.advance(now_s)
        self.motor_fault = True
        self.physics.set_command(0.0, 0.0)

    def handle(self, request: Message, now_s: float) -> Reply:
        """Carry out ``request`` at ``now_s`` and return the reply (TypeError for a reply)."""
        self.advance(now_s)
        if isinstance(request, SetWheels):
            return Ack(SetWheels, self._set_wheels(request, now_s))
        if isinstance(request, Stop):
            self.physics.set_command(0.0, 0.0)
            return Ack(Stop, AckStatus.OK)
        if isinstance(request, SetWatchdog):
            self.watchdog_s = request.timeout_s
            return Ack(SetWatchdog, AckStatus.OK)
        if isinstance(request, GetState):
            return self.state()
        if isinstance(request, Ping):
            return self.info()
        if isinstance(request, GetImu):
            if self._imu is None:
                return ErrorReply(ErrorCode.UNKNOWN_TYPE)
            return self._imu.read(self.robot_time_s())
        raise TypeError(f"request: got {request!r}; expected a host -> robot message")

    def _set_wheels(self, request: SetWheels, now_s: float) -> AckStatus:
        self._last_set_wheels_s = now_s
        self.watchdog_tripped = False
        if self.motor_fault:
            return AckStatus.MOTORS_DISABLED
        limit = self.spec.robot.wheel_speed_max_rad_s
        left = min(max(request.left_rad_s, -limit), limit)
        right = min(max(request.right_rad_s, -limit), limit)
        self.physics.set_command(left, right)
        clipped = (left, right) != (request.left_rad_s, request.right_rad_s)
        return AckStatus.CLIPPED if clipped else AckStatus.OK

    def info(self) -> Info:
        """INFO of this robot."""
        robot = self.spec.robot
        return Info(
            firmware=robot.firmware,
            ticks_per_rev=robot.ticks_per_rev,
            wheel_radius_m=robot.wheel_radius_m,
            axle_length_m=robot.axle_length_m,
            wheel_speed_max_rad_s=robot.wheel_speed_max_rad_s,
        )

    def robot_time_s(self) -> float:
        """The robot clock [s], wrapping like the real one."""
        return self.physics.time_s % self._clock_modulus_s

    def state(self) -> State:
        """STATE at the current physics time."""
        reading = self._sensors.read()
        left_rad_s, right_rad_s = self.physics.wheel_speeds_rad_s
        return State(
            robot_time_s=self.robot_time_s(),
            left_ticks=reading.left_ticks,
            right_ticks=reading.right_ticks,
            compass_heading_rad=reading.compass_heading_rad,
            watchdog_tripped=self.watchdog_tripped,
            motor_fault=self.motor_fault,
            low_battery=False,
            fix_valid=reading.fix_valid,
            fix_x_m=reading.fix_x_m,
            fix_y_m=reading.fix_y_m,
            battery_v=self._sensors.spec.battery_v,
            left_speed_rad_s=left_rad_s,
            right_speed_rad_s=right_rad_s,
        )

    def truth(self) -> TruthSample:
        """True pose and motion at the current physics time."""
        x_m, y_m, theta_rad = self.physics.pose
        left_rad_s, right_rad_s = self.physics.wheel_speeds_rad_s
        return TruthSample(
            self.robot_time_s(),
            x_m,
            y_m,
            theta_rad,
            self.physics.eta_m_s(),
            left_rad_s,
            right_rad_s,
        )
