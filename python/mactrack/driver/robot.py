"""Client of a DU ROBO on a serial port (pyserial), speaking through a replaceable codec.

Every request gets a fresh seq (1..255; 0 is for unsolicited frames) and only a reply that
echoes it counts (protocol, "Frame").  A request is sent at most ``1 + retries`` times, each
time waiting ``reply_timeout_s`` for its reply; an ERROR echoing the seq (the robot dropped the
frame) is retried at once.  Used as a context manager the client always sends STOP on the way
out, whatever ended the block.

Version 1.1: :meth:`DuRobo.connect` probes once for an IMU with GET_IMU; a robot of version 1,
or one without an IMU, answers ERROR code 2 and the client then never asks again
(:attr:`DuRobo.has_imu` is False).
"""

from __future__ import annotations

import errno
import math
import os
import re
import select
import time
from dataclasses import dataclass
from types import TracebackType
from typing import TypeGuard

import serial

from mactrack.driver.codec import DuRoboCodec
from mactrack.driver.messages import (
    Ack,
    AckStatus,
    Codec,
    Direction,
    ErrorCode,
    ErrorReply,
    GetImu,
    GetState,
    Imu,
    Info,
    Message,
    Ping,
    Rejected,
    Reply,
    Request,
    SetWatchdog,
    SetWheels,
    State,
    Stop,
)
from mactrack.errors import LinkError, MactrackError
from mactrack.kinematics import limit_wheel_speeds

#: Line settings of the protocol ("Link"): 115200 baud, 8N1, no flow control.
BAUD_RATE = 115200
_FIRST_SEQ = 1
_LAST_SEQ = 0xFF
_READ_CHUNK_BYTES = 4096


class NoReplyError(LinkError):
    """A request got no valid reply within its bound; the port itself still works."""


class CommandError(MactrackError):
    """A command that must not reach the motors (not a finite number); STOP was sent instead."""


@dataclass
class LinkStats:
    """Counters of what happened on the link since it was opened."""

    requests: int = 0
    attempts: int = 0
    replies: int = 0
    timeouts: int = 0
    error_replies: int = 0
    rejected_frames: int = 0
    stray_replies: int = 0


def _open_failure(error: Exception) -> str:
    """Why a port did not open, in a few words."""
    code = getattr(error, "errno", None)
    if code == errno.EAGAIN:
        return "it is in use by another program"
    return os.strerror(code) if code else str(error)


def _protocol_name(request: Request) -> str:
    """The protocol's name of a request: ``SetWheels()`` -> ``SET_WHEELS``."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", type(request).__name__).upper()


def _answers(message: Message, request: Request) -> TypeGuard[Reply]:
    """Whether ``message`` answers ``request``: its reply kind, or an ERROR (protocol tables)."""
    if isinstance(message, ErrorReply):
        return True
    if isinstance(request, GetState):
        return isinstance(message, State)
    if isinstance(request, Ping):
        return isinstance(message, Info)
    if isinstance(request, GetImu):
        return isinstance(message, Imu)
    return isinstance(message, Ack) and message.acked is type(request)


class DuRobo:
    """A DU ROBO on ``port``: connect, watchdog, wheel speeds, state, stop.

    The port is opened on construction (LinkError naming it if that fails).  ``connect``
    must be called before wheel speeds are sent, since the limit comes from INFO.
    """

    def __init__(
        self,
        port: str,
        *,
        codec: Codec | None = None,
        reply_timeout_s: float = 0.05,
        retries: int = 2,
        write_timeout_s: float = 0.1,
    ) -> None:
        if not (math.isfinite(reply_timeout_s) and reply_timeout_s > 0.0):
            raise ValueError(f"reply_timeout_s: got {reply_timeout_s!r}; expected > 0")
        if retries < 0:
            raise ValueError(f"retries: got {retries!r}; expected an integer >= 0")
        self.port = port
        self.codec: Codec = codec if codec is not None else DuRoboCodec()
        self.reply_timeout_s = reply_timeout_s
        self.retries = retries
        self.stats = LinkStats()
        #: Monotonic time of the last valid reply, None before the first one.
        self.last_reply_s: float | None = None
        self._info: Info | None = None
        #: Whether the robot answered GET_IMU at connect (protocol 1.1), None before connect.
        self.has_imu: bool | None = None
        self._seq = _LAST_SEQ
        self._decoder = self.codec.decoder(Direction.ROBOT_TO_HOST)
        try:
            self._serial = serial.Serial(
                port,
                baudrate=BAUD_RATE,
                bytesize=serial.EIGHTBITS,
                parity=serial.PARITY_NONE,
                stopbits=serial.STOPBITS_ONE,
                timeout=0,
                write_timeout=write_timeout_s,
                exclusive=True,
            )
        except (serial.SerialException, OSError, ValueError) as error:
            raise LinkError(f"port {port!r}: cannot open it ({_open_failure(error)})") from None

    @property
    def info(self) -> Info:
        """INFO the robot answered to PING in :meth:`connect`."""
        if self._info is None:
            raise LinkError(f"port {self.port!r}: not connected (call connect first)")
        return self._info

    @property
    def wheel_speed_limit_rad_s(self) -> float:
        """Largest wheel speed sent: the robot's limit, or what the codec can carry if lower."""
        return min(self.info.wheel_speed_max_rad_s, self.codec.wheel_speed_limit_rad_s)

    def connect(self, watchdog_s: float) -> Info:
        """PING, check INFO, stop the motors, set the watchdog to ``watchdog_s``, probe for an
        IMU (GET_IMU, once: :attr:`has_imu`); returns INFO."""
        self._serial.reset_input_buffer()
        reply = self._transact(Ping())
        assert isinstance(reply, Info)
        for name, value in (
            ("ticks_per_rev", reply.ticks_per_rev),
            ("wheel_radius", reply.wheel_radius_m),
            ("axle_length", reply.axle_length_m),
            ("wheel_speed_max", reply.wheel_speed_max_rad_s),
        ):
            if not value > 0:
                raise LinkError(
                    f"port {self.port!r}: the robot's INFO gives {name} = {value}; expected > 0"
                )
        self._info = reply
        self.stop()
        self.set_watchdog(watchdog_s)
        self.has_imu = self._probe_imu()
        return reply

    def _probe_imu(self) -> bool:
        """GET_IMU once: True when the robot answers IMU, False when it answers ERROR code 2
        (a version-1 robot, or one without an IMU) or the codec cannot carry GET_IMU. The
        reply's means are dropped: the first window of :meth:`read_imu` starts now."""
        try:
            self.codec.encode(GetImu(), 0)
        except ValueError:
            return False
        reply = self._transact(GetImu(), unknown_type_ends=True)
        return isinstance(reply, Imu)

    def read_imu(self) -> Imu:
        """GET_IMU -> IMU: the means since the previous GET_IMU (a robot with an IMU only)."""
        if not self.has_imu:
            raise LinkError(
                f"port {self.port!r}: the robot has no IMU (it answered GET_IMU "
                "with ERROR code 2 at connect)"
            )
        reply = self._transact(GetImu())
        assert isinstance(reply, Imu)
        return reply

    def set_watchdog(self, timeout_s: float) -> None:
        """SET_WATCHDOG: motors stop when no wheel speeds arrive within ``timeout_s`` (0: off)."""
        self._transact(SetWatchdog(timeout_s))

    def set_wheel_speeds(self, left_rad_s: float, right_rad_s: float) -> AckStatus:
        """SET_WHEELS, both speeds scaled into the limit; STOP and CommandError if not finite."""
        for name, value in (("left_rad_s", left_rad_s), ("right_rad_s", right_rad_s)):
            if not math.isfinite(value):
                self.stop()
                raise CommandError(
                    f"wheel speed {name}: got {value!r}; expected a finite number "
                    "(the robot was sent STOP)"
                )
        left_rad_s, right_rad_s, _ = limit_wheel_speeds(
            left_rad_s, right_rad_s, self.wheel_speed_limit_rad_s
        )
        reply = self._transact(SetWheels(left_rad_s, right_rad_s))
        assert isinstance(reply, Ack)
        return reply.status

    def read_state(self) -> State:
        """GET_STATE -> STATE."""
        reply = self._transact(GetState())
        assert isinstance(reply, State)
        return reply

    def stop(self) -> AckStatus:
        """STOP -> ACK."""
        reply = self._transact(Stop())
        assert isinstance(reply, Ack)
        return reply.status

    def close(self) -> None:
        """Close the port (no STOP; see :meth:`__exit__`)."""
        self._serial.close()

    def __enter__(self) -> DuRobo:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Send STOP whatever ended the block, then close; a failing STOP does not hide ``exc``."""
        try:
            self.stop()
        except LinkError:
            if exc_type is None:
                raise
        finally:
            self.close()

    def _next_seq(self) -> int:
        self._seq = _FIRST_SEQ if self._seq >= _LAST_SEQ else self._seq + 1
        return self._seq

    def _transact(self, request: Request, unknown_type_ends: bool = False) -> Reply:
        """Send ``request`` until its reply comes, at most ``1 + retries`` times; with
        ``unknown_type_ends`` an ERROR code 2 (unknown type) is the answer, not retried."""
        self.stats.requests += 1
        attempts = 1 + self.retries
        for _ in range(attempts):
            seq = self._next_seq()
            self.stats.attempts += 1
            self._write(self.codec.encode(request, seq))
            reply = self._await_reply(request, seq, time.monotonic() + self.reply_timeout_s)
            if reply is None:
                self.stats.timeouts += 1
            elif isinstance(reply, ErrorReply):
                self.stats.error_replies += 1
                if unknown_type_ends and reply.code == ErrorCode.UNKNOWN_TYPE:
                    # the answer of a robot that does not know the request: a valid reply
                    self.stats.replies += 1
                    self.last_reply_s = time.monotonic()
                    return reply
            else:
                return reply
        raise NoReplyError(
            f"port {self.port!r}: no valid reply to {_protocol_name(request)} after "
            f"{attempts} attempt(s) of {self.reply_timeout_s * 1e3:.0f} ms each"
        )

    def _await_reply(self, request: Request, seq: int, until_s: float) -> Reply | None:
        """The reply to ``request`` (or an ERROR) echoing ``seq``; None once ``until_s`` passes."""
        while True:
            now_s = time.monotonic()
            expiry_s = self._decoder.expiry_s()
            wake_s = until_s if expiry_s is None else min(until_s, expiry_s + 1e-4)
            if wake_s > now_s:
                self._wait_readable(wake_s - now_s)
            data = self._read()
            now_s = time.monotonic()
            found: Reply | None = None
            for event in self._decoder.feed(data, now_s):
                if isinstance(event, Rejected):
                    self.stats.rejected_frames += 1
                    continue
                message = event.message
                if event.seq == seq and found is None and _answers(message, request):
                    found = message
                else:
                    self.stats.stray_replies += 1
            if found is not None:
                if not isinstance(found, ErrorReply):
                    self.stats.replies += 1
                    self.last_reply_s = now_s
                return found
            if now_s >= until_s:
                return None

    def _wait_readable(self, timeout_s: float) -> None:
        try:
            select.select([self._serial.fileno()], [], [], timeout_s)
        except (OSError, ValueError) as error:
            raise LinkError(f"port {self.port!r}: the link failed ({error})") from None

    def _read(self) -> bytes:
        try:
            return self._serial.read(_READ_CHUNK_BYTES)
        except (serial.SerialException, OSError) as error:
            raise LinkError(f"port {self.port!r}: the link failed ({error})") from None

    def _write(self, frame: bytes) -> None:
        try:
            self._serial.write(frame)
        except (serial.SerialException, OSError) as error:
            raise LinkError(f"port {self.port!r}: the link failed ({error})") from None
