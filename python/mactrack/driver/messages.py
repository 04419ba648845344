"""The messages exchanged with a DU ROBO, in SI units, and the interface every codec offers.

The message classes mirror the tables of docs/protocol.md ("Host -> robot", "Robot -> host")
but carry SI values (rad/s, s, m, V) instead of wire integers.  Only a codec turns them into
bytes, so the client, the odometry and the emulator work unchanged with another codec that
offers the :class:`Codec` interface.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple, Protocol


class Direction(enum.Enum):
    """Which side sends a message: the host (the control computer) or the robot."""

    HOST_TO_ROBOT = "host->robot"
    ROBOT_TO_HOST = "robot->host"


class AckStatus(enum.IntEnum):
    """``status`` of an ACK (protocol, "Robot -> host")."""

    OK = 0
    CLIPPED = 1
    MOTORS_DISABLED = 2


class ErrorCode(enum.IntEnum):
    """``code`` of an ERROR reply (protocol, "Robot -> host")."""

    BAD_CRC = 1
    UNKNOWN_TYPE = 2
    BAD_LENGTH = 3


class RejectReason(enum.Enum):
    """Why a stream decoder dropped bytes instead of yielding a message (protocol, "Frame")."""

    BAD_CRC = "bad crc"
    UNKNOWN_TYPE = "unknown type"
    BAD_LENGTH = "bad length"
    BAD_PAYLOAD = "payload field out of range"
    STALE_PARTIAL = "partial frame older than the inter-byte limit"

    @property
    def error_code(self) -> ErrorCode | None:
        """The ERROR code the robot answers such a frame with, or None when it stays silent."""
        return _ERROR_CODE_OF_REASON.get(self)


_ERROR_CODE_OF_REASON = {
    RejectReason.BAD_CRC: ErrorCode.BAD_CRC,
    RejectReason.UNKNOWN_TYPE: ErrorCode.UNKNOWN_TYPE,
    RejectReason.BAD_LENGTH: ErrorCode.BAD_LENGTH,
}


@dataclass(frozen=True, slots=True)
class SetWheels:
    """SET_WHEELS: wheel angular speeds [rad/s], forward positive."""

    left_rad_s: float
    right_rad_s: float


@dataclass(frozen=True, slots=True)
class Stop:
    """STOP: motors to zero speed."""


@dataclass(frozen=True, slots=True)
class GetState:
    """GET_STATE: ask for one STATE."""


@dataclass(frozen=True, slots=True)
class Ping:
    """PING: ask for INFO."""


@dataclass(frozen=True, slots=True)
class SetWatchdog:
    """SET_WATCHDOG: motors stop when no SET_WHEELS arrives within ``timeout_s``; 0 disables."""

    timeout_s: float


@dataclass(frozen=True, slots=True)
class GetImu:
    """GET_IMU (version 1.1): ask for the IMU's means since the previous GET_IMU."""


Request = SetWheels | Stop | GetState | Ping | SetWatchdog | GetImu
REQUEST_TYPES: tuple[type, ...] = (SetWheels, Stop, GetState, Ping, SetWatchdog, GetImu)


@dataclass(frozen=True, slots=True)
class Ack:
    """ACK of one request: which request kind it acknowledges, and the outcome."""

    acked: type
    status: AckStatus


class State(NamedTuple):
    """STATE: what the robot measures (protocol, "STATE payload").

    A named tuple rather than a frozen dataclass: the decoder builds one for every reply,
    and a tuple is built several times faster.

    ``compass_heading_rad`` is the e-compass reading, clockwise from magnetic north, in
    [0, 2 pi).  ``fix_x_m``/``fix_y_m`` are the navigation system's position in the world frame
    (x east, y north), meaningful only when ``fix_valid``.  Encoder counters are raw and wrap
    at the codec's ``encoder_modulus``; ``robot_time_s`` wraps at ``clock_modulus_s``.
    """

    robot_time_s: float
    left_ticks: int
    right_ticks: int
    compass_heading_rad: float
    watchdog_tripped: bool
    motor_fault: bool
    low_battery: bool
    fix_valid: bool
    fix_x_m: float
    fix_y_m: float
    battery_v: float
    left_speed_rad_s: float
    right_speed_rad_s: float


class Imu(NamedTuple):
    """IMU (version 1.1): the means over the window since the previous GET_IMU of the yaw rate
    and of the acceleration of H in the body frame (x forward, y left), gravity removed
    (protocol, "Version 1.1: the optional IMU").

    ``samples`` is how many IMU samples the window holds (0: no data, the means are 0);
    ``saturated`` and ``fault`` are the flags' bit0 and bit1.
    """

    robot_time_s: float
    window_s: float
    gyro_z_rad_s: float
    accel_x_m_s2: float
    accel_y_m_s2: float
    samples: int
    saturated: bool
    fault: bool

    @property
    def usable(self) -> bool:
        """Whether the means hold data: samples in the window, neither saturated nor faulty."""
        return self.samples > 0 and not self.saturated and not self.fault


@dataclass(frozen=True, slots=True)
class Info:
    """INFO: the robot's identity and geometry, answered to PING."""

    firmware: int
    ticks_per_rev: int
    wheel_radius_m: float
    axle_length_m: float
    wheel_speed_max_rad_s: float


@dataclass(frozen=True, slots=True)
class ErrorReply:
    """ERROR: the robot dropped a frame it could not use."""

    code: ErrorCode


Reply = Ack | State | Info | ErrorReply | Imu
Message = Request | Reply


@dataclass(frozen=True, slots=True)
class Received:
    """A decoder event: a whole, valid message and the seq it carried."""

    seq: int
    message: Message


@dataclass(frozen=True, slots=True)
class Rejected:
    """A decoder event: bytes that looked like a frame but were dropped.

    ``seq`` is the seq byte of the dropped frame's header when it was read, else None.
    """

    seq: int | None
    reason: RejectReason


DecoderEvent = Received | Rejected


class StreamDecoder(Protocol):
    """Turns a byte stream, fed in arbitrary pieces, into decoder events."""

    def feed(self, data: bytes, now_s: float) -> list[DecoderEvent]:
        """Append ``data`` received at monotonic time ``now_s``; return the events it completes.

        Feeding ``b""`` only applies the inter-byte time limit to a pending partial frame.
        """
        ...

    def expiry_s(self) -> float | None:
        """Monotonic time after which a pending partial frame is dropped, or None if none is."""
        ...


class Codec(Protocol):
    """Everything the client and the emulator need from a wire format."""

    #: Encoder counters wrap at this many ticks.
    encoder_modulus: int
    #: The robot clock wraps after this many seconds.
    clock_modulus_s: float
    #: Largest wheel-speed magnitude a SET_WHEELS can carry [rad/s].
    wheel_speed_limit_rad_s: float

    def encode(self, message: Message, seq: int) -> bytes:
        """The bytes of one frame carrying ``message`` with ``seq``."""
        ...

    def decoder(self, accepts: Direction) -> StreamDecoder:
        """A fresh decoder for the messages sent in direction ``accepts``."""
        ...
