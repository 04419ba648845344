"""The DU ROBO wire format, version 1.1: frames, CRC, the stream decoder and the payload layouts.

This is the only module that knows bytes (docs/protocol.md).  A frame is

    0xAA 0x55 | type u8 | seq u8 | len u8 | payload[len] | crc u16

with every integer little-endian and ``crc`` the CRC-16/CCITT-FALSE of ``type, seq, len,
payload``.  :class:`DuRoboCodec` turns :mod:`mactrack.driver.messages` into frames and back and
offers the :class:`~mactrack.driver.messages.Codec` interface; another wire format can replace
it without touching the client, the odometry or the emulator.

The STATE layout follows the protocol's field table, which adds up to 26 bytes (the table's
heading says 24; the fields are what a receiver has to read, so the fields win).

Version 1.1 adds GET_IMU (0x06) and its reply IMU (0x86, 16 bytes). ``DuRoboCodec(version=1)``
is the codec of a version-1 robot: it does not know them, so its decoder drops a GET_IMU as an
unknown type (which the robot answers with ERROR code 2), as a robot of version 1 does.
"""

from __future__ import annotations

import binascii
import math
import struct
from collections.abc import Callable

from mactrack.driver.messages import (
    Ack,
    AckStatus,
    DecoderEvent,
    Direction,
    ErrorCode,
    ErrorReply,
    GetImu,
    GetState,
    Imu,
    Info,
    Message,
    Ping,
    Received,
    Rejected,
    RejectReason,
    SetWatchdog,
    SetWheels,
    State,
    Stop,
)

#: The two bytes every frame starts with (protocol, "Frame").
SYNC = b"\xaa\x55"
#: Bytes of one frame around its payload: sync (2), type, seq, len (3), crc (2).
FRAME_OVERHEAD = 7
#: A partial frame whose last byte is older than this is dropped (protocol, "Frame") [s].
INTER_BYTE_LIMIT_S = 0.010

_HEADER_LENGTH = 5
_CRC_INIT = 0xFFFF

TYPE_SET_WHEELS = 0x01
TYPE_STOP = 0x02
TYPE_GET_STATE = 0x03
TYPE_PING = 0x04
TYPE_SET_WATCHDOG = 0x05
TYPE_GET_IMU = 0x06
TYPE_ACK = 0x81
TYPE_STATE = 0x83
TYPE_INFO = 0x84
TYPE_IMU = 0x86
TYPE_ERROR = 0xEE

_SET_WHEELS = struct.Struct("<hh")
_SET_WATCHDOG = struct.Struct("<H")
_ACK = struct.Struct("<BB")
_STATE = struct.Struct("<IHHHBBiiHhh")
_INFO = struct.Struct("<HHIIH")
_ERROR = struct.Struct("<B")
_IMU = struct.Struct("<IHhhhHBB")

_IMU_FLAG_SATURATED = 0x01
_IMU_FLAG_FAULT = 0x02

_FLAG_WATCHDOG = 0x01
_FLAG_MOTOR_FAULT = 0x02
_FLAG_LOW_BATTERY = 0x04
_FLAG_FIX_VALID = 0x08

_HEADING_CDEG_PER_TURN = 36000
_RAD_PER_CDEG = math.pi / 18000.0
_MILLI = 1000
_MICRO = 1_000_000
_UNIT = 1

_REQUEST_TYPE_OF_CLASS: dict[type, int] = {
    SetWheels: TYPE_SET_WHEELS,
    Stop: TYPE_STOP,
    GetState: TYPE_GET_STATE,
    Ping: TYPE_PING,
    SetWatchdog: TYPE_SET_WATCHDOG,
    GetImu: TYPE_GET_IMU,
}
_REQUEST_CLASS_OF_TYPE = {code: cls for cls, code in _REQUEST_TYPE_OF_CLASS.items()}

#: Payload length of each message type, per direction (protocol, "Host -> robot", "Robot -> host").
PAYLOAD_LENGTHS: dict[Direction, dict[int, int]] = {
    Direction.HOST_TO_ROBOT: {
        TYPE_SET_WHEELS: _SET_WHEELS.size,
        TYPE_STOP: 0,
        TYPE_GET_STATE: 0,
        TYPE_PING: 0,
        TYPE_SET_WATCHDOG: _SET_WATCHDOG.size,
        TYPE_GET_IMU: 0,
    },
    Direction.ROBOT_TO_HOST: {
        TYPE_ACK: _ACK.size,
        TYPE_STATE: _STATE.size,
        TYPE_INFO: _INFO.size,
        TYPE_ERROR: _ERROR.size,
        TYPE_IMU: _IMU.size,
    },
}
#: The message types version 1.1 added (protocol, "Version 1.1: the optional IMU").
VERSION_1_1_TYPES = frozenset({TYPE_GET_IMU, TYPE_IMU})
#: The protocol versions a codec can speak.
VERSIONS = ("1", "1.1")


class PayloadError(ValueError):
    """A frame with a valid CRC whose payload holds a value the protocol does not define."""


def crc16_ccitt_false(data: bytes | bytearray | memoryview) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.

    ``binascii.crc_hqx`` is exactly this polynomial without reflection, so it is used with the
    0xFFFF start value; the check value ``crc16_ccitt_false(b"123456789")`` is 0x29B1.
    """
    return binascii.crc_hqx(data, _CRC_INIT)


def _wire_int(name: str, value: float, per_unit: int, low: int, high: int) -> int:
    """``value * per_unit`` rounded to the nearest integer, checked to be finite and in range."""
    if not math.isfinite(value):
        raise ValueError(f"{name}: got {value!r}; expected a finite number")
    wire = round(value * per_unit)
    if not low <= wire <= high:
        raise ValueError(
            f"{name}: got {value!r}; expected a value between {low / per_unit:g} and "
            f"{high / per_unit:g}"
        )
    return wire


def encode_frame(type_code: int, seq: int, payload: bytes) -> bytes:
    """One frame: sync, header, payload and CRC (protocol, "Frame")."""
    if not 0 <= seq <= 0xFF:
        raise ValueError(f"seq: got {seq!r}; expected an integer 0..255")
    if len(payload) > 0xFF:
        raise ValueError(f"payload: got {len(payload)} bytes; expected at most 255")
    body = bytes((type_code, seq, len(payload))) + payload
    return SYNC + body + crc16_ccitt_false(body).to_bytes(2, "little")


def encode_payload(message: Message) -> tuple[int, bytes]:
    """The type byte and payload bytes of ``message`` (protocol tables, SI -> wire units)."""
    if isinstance(message, SetWheels):
        left = _wire_int("left_rad_s", message.left_rad_s, _MILLI, -0x8000, 0x7FFF)
        right = _wire_int("right_rad_s", message.right_rad_s, _MILLI, -0x8000, 0x7FFF)
        return TYPE_SET_WHEELS, _SET_WHEELS.pack(left, right)
    if isinstance(message, SetWatchdog):
        timeout_ms = _wire_int("timeout_s", message.timeout_s, _MILLI, 0, 0xFFFF)
        return TYPE_SET_WATCHDOG, _SET_WATCHDOG.pack(timeout_ms)
    if isinstance(message, (Stop, GetState, Ping, GetImu)):
        return _REQUEST_TYPE_OF_CLASS[type(message)], b""
    if isinstance(message, Ack):
        return TYPE_ACK, _ACK.pack(_REQUEST_TYPE_OF_CLASS[message.acked], int(message.status))
    if isinstance(message, State):
        return TYPE_STATE, _encode_state(message)
    if isinstance(message, Info):
        return TYPE_INFO, _INFO.pack(
            _wire_int("firmware", message.firmware, _UNIT, 0, 0xFFFF),
            _wire_int("ticks_per_rev", message.ticks_per_rev, _UNIT, 0, 0xFFFF),
            _wire_int("wheel_radius_m", message.wheel_radius_m, _MICRO, 0, 0xFFFFFFFF),
            _wire_int("axle_length_m", message.axle_length_m, _MICRO, 0, 0xFFFFFFFF),
            _wire_int("wheel_speed_max_rad_s", message.wheel_speed_max_rad_s, _MILLI, 0, 0xFFFF),
        )
    if isinstance(message, ErrorReply):
        return TYPE_ERROR, _ERROR.pack(int(message.code))
    if isinstance(message, Imu):
        return TYPE_IMU, _encode_imu(message)
    raise TypeError(f"message: got {message!r}; expected one of the DU ROBO messages")


def _encode_state(state: State) -> bytes:
    """The 26-byte STATE payload (protocol, "STATE payload")."""
    flags = (
        (_FLAG_WATCHDOG if state.watchdog_tripped else 0)
        | (_FLAG_MOTOR_FAULT if state.motor_fault else 0)
        | (_FLAG_LOW_BATTERY if state.low_battery else 0)
        | (_FLAG_FIX_VALID if state.fix_valid else 0)
    )
    heading_cdeg = round(state.compass_heading_rad / _RAD_PER_CDEG) % _HEADING_CDEG_PER_TURN
    return _STATE.pack(
        _wire_int("robot_time_s", state.robot_time_s, _MILLI, 0, 0xFFFFFFFF),
        _wire_int("left_ticks", state.left_ticks, _UNIT, 0, 0xFFFF),
        _wire_int("right_ticks", state.right_ticks, _UNIT, 0, 0xFFFF),
        heading_cdeg,
        flags,
        0,
        _wire_int("fix_x_m", state.fix_x_m, _MILLI, -0x80000000, 0x7FFFFFFF),
        _wire_int("fix_y_m", state.fix_y_m, _MILLI, -0x80000000, 0x7FFFFFFF),
        _wire_int("battery_v", state.battery_v, _MILLI, 0, 0xFFFF),
        _wire_int("left_speed_rad_s", state.left_speed_rad_s, _MILLI, -0x8000, 0x7FFF),
        _wire_int("right_speed_rad_s", state.right_speed_rad_s, _MILLI, -0x8000, 0x7FFF),
    )


def _encode_imu(imu: Imu) -> bytes:
    """The 16-byte IMU payload (protocol, "Version 1.1: the optional IMU")."""
    flags = (_IMU_FLAG_SATURATED if imu.saturated else 0) | (_IMU_FLAG_FAULT if imu.fault else 0)
    return _IMU.pack(
        _wire_int("robot_time_s", imu.robot_time_s, _MILLI, 0, 0xFFFFFFFF),
        _wire_int("window_s", imu.window_s, _MILLI, 0, 0xFFFF),
        _wire_int("gyro_z_rad_s", imu.gyro_z_rad_s, _MILLI, -0x8000, 0x7FFF),
        _wire_int("accel_x_m_s2", imu.accel_x_m_s2, _MILLI, -0x8000, 0x7FFF),
        _wire_int("accel_y_m_s2", imu.accel_y_m_s2, _MILLI, -0x8000, 0x7FFF),
        _wire_int("samples", imu.samples, _UNIT, 0, 0xFFFF),
        flags,
        0,
    )


def _decode_imu(payload: bytes) -> Message:
    t_ms, window_ms, gyro, accel_x, accel_y, samples, flags, reserved = _IMU.unpack(payload)
    if reserved != 0:
        raise PayloadError(f"IMU reserved byte is {reserved}, not 0")
    if flags & ~(_IMU_FLAG_SATURATED | _IMU_FLAG_FAULT):
        raise PayloadError(f"IMU flags 0x{flags:02x} set bits beyond bit1")
    return Imu(
        robot_time_s=t_ms / _MILLI,
        window_s=window_ms / _MILLI,
        gyro_z_rad_s=gyro / _MILLI,
        accel_x_m_s2=accel_x / _MILLI,
        accel_y_m_s2=accel_y / _MILLI,
        samples=samples,
        saturated=bool(flags & _IMU_FLAG_SATURATED),
        fault=bool(flags & _IMU_FLAG_FAULT),
    )


def _decode_set_wheels(payload: bytes) -> Message:
    left, right = _SET_WHEELS.unpack(payload)
    return SetWheels(left / _MILLI, right / _MILLI)


def _decode_set_watchdog(payload: bytes) -> Message:
    (timeout_ms,) = _SET_WATCHDOG.unpack(payload)
    return SetWatchdog(timeout_ms / _MILLI)


def _decode_ack(payload: bytes) -> Message:
    acked_type, status = _ACK.unpack(payload)
    acked = _REQUEST_CLASS_OF_TYPE.get(acked_type)
    if acked is None:
        raise PayloadError(f"ACK acked_type 0x{acked_type:02x} is not a request type")
    if status > AckStatus.MOTORS_DISABLED:
        raise PayloadError(f"ACK status {status} is not 0, 1 or 2")
    return Ack(acked, AckStatus(status))


def _decode_state(payload: bytes) -> Message:
    (
        t_ms,
        left,
        right,
        heading_cdeg,
        flags,
        reserved,
        x_mm,
        y_mm,
        battery_mv,
        left_speed,
        right_speed,
    ) = _STATE.unpack(payload)
    if heading_cdeg >= _HEADING_CDEG_PER_TURN:
        raise PayloadError(f"STATE heading_cdeg {heading_cdeg} is not in 0..35999")
    if reserved != 0:
        raise PayloadError(f"STATE reserved byte is {reserved}, not 0")
    return State(
        robot_time_s=t_ms / _MILLI,
        left_ticks=left,
        right_ticks=right,
        compass_heading_rad=heading_cdeg * _RAD_PER_CDEG,
        watchdog_tripped=bool(flags & _FLAG_WATCHDOG),
        motor_fault=bool(flags & _FLAG_MOTOR_FAULT),
        low_battery=bool(flags & _FLAG_LOW_BATTERY),
        fix_valid=bool(flags & _FLAG_FIX_VALID),
        fix_x_m=x_mm / _MILLI,
        fix_y_m=y_mm / _MILLI,
        battery_v=battery_mv / _MILLI,
        left_speed_rad_s=left_speed / _MILLI,
        right_speed_rad_s=right_speed / _MILLI,
    )


def _decode_info(payload: bytes) -> Message:
    firmware, ticks_per_rev, radius_um, axle_um, speed_max = _INFO.unpack(payload)
    return Info(firmware, ticks_per_rev, radius_um / _MICRO, axle_um / _MICRO, speed_max / _MILLI)


def _decode_error(payload: bytes) -> Message:
    (code,) = _ERROR.unpack(payload)
    if code not in ErrorCode._value2member_map_:
        raise PayloadError(f"ERROR code {code} is not 1, 2 or 3")
    return ErrorReply(ErrorCode(code))


_DECODERS: dict[int, Callable[[bytes], Message]] = {
    TYPE_SET_WHEELS: _decode_set_wheels,
    TYPE_STOP: lambda payload: Stop(),
    TYPE_GET_STATE: lambda payload: GetState(),
    TYPE_PING: lambda payload: Ping(),
    TYPE_SET_WATCHDOG: _decode_set_watchdog,
    TYPE_GET_IMU: lambda payload: GetImu(),
    TYPE_ACK: _decode_ack,
    TYPE_STATE: _decode_state,
    TYPE_INFO: _decode_info,
    TYPE_ERROR: _decode_error,
    TYPE_IMU: _decode_imu,
}


def decode_payload(type_code: int, payload: bytes) -> Message:
    """The message a frame of ``type_code`` carries; PayloadError for undefined field values."""
    return _DECODERS[type_code](payload)


class FrameDecoder:
    """Stream decoder for one direction of the link (protocol, "Frame").

    Bytes may arrive in any pieces.  A header with an unknown type or a length that does not
    fit its type, a frame with a bad CRC, or a payload with undefined values is dropped and the
    search for ``0xAA 0x55`` resumes on the byte after the dropped frame's first sync byte, so
    a real frame that starts inside garbage is still found.  When new bytes (or a call with no
    bytes) come more than :data:`INTER_BYTE_LIMIT_S` after the bytes of a pending partial frame,
    that partial frame is dropped and the bytes it had swallowed are searched again.
    """

    def __init__(self, accepts: Direction, version: str = "1.1") -> None:
        lengths = PAYLOAD_LENGTHS[accepts]
        if version == "1":
            lengths = {t: n for t, n in lengths.items() if t not in VERSION_1_1_TYPES}
        self._lengths = lengths
        self._buffer = bytearray()
        self._last_data_s = 0.0

    def expiry_s(self) -> float | None:
        """Monotonic time after which the pending partial frame is dropped, or None."""
        return self._last_data_s + INTER_BYTE_LIMIT_S if self._buffer else None

    def feed(self, data: bytes, now_s: float) -> list[DecoderEvent]:
        """Append ``data`` received at monotonic time ``now_s``; return the completed events."""
        events: list[DecoderEvent] = []
        if self._buffer and now_s - self._last_data_s > INTER_BYTE_LIMIT_S:
            self._scan(events, stale=True)
            self._buffer.clear()
        if data:
            self._buffer += data
            self._last_data_s = now_s
            self._scan(events, stale=False)
        return events

    def _scan(self, events: list[DecoderEvent], stale: bool) -> None:
        """Consume every whole frame in the buffer; keep (or, if ``stale``, drop) a partial one."""
        buffer = self._buffer
        lengths = self._lengths
        size = len(buffer)
        pos = 0
        while True:
            start = buffer.find(SYNC, pos)
            if start < 0:
                pos = size - 1 if size and buffer[-1] == SYNC[0] and not stale else size
                break
            if size - start < _HEADER_LENGTH:
                if stale:
                    events.append(Rejected(None, RejectReason.STALE_PARTIAL))
                    pos = size
                else:
                    pos = start
                break
            type_code = buffer[start + 2]
            seq = buffer[start + 3]
            expected = lengths.get(type_code)
            if expected is None:
                events.append(Rejected(seq, RejectReason.UNKNOWN_TYPE))
                pos = start + 1
                continue
            if buffer[start + 4] != expected:
                events.append(Rejected(seq, RejectReason.BAD_LENGTH))
                pos = start + 1
                continue
            end = start + _HEADER_LENGTH + expected + 2
            if end > size:
                if stale:
                    events.append(Rejected(seq, RejectReason.STALE_PARTIAL))
                    pos = start + 1
                    continue
                pos = start
                break
            crc_received = buffer[end - 2] | (buffer[end - 1] << 8)
            if binascii.crc_hqx(buffer[start + 2 : end - 2], _CRC_INIT) != crc_received:
                events.append(Rejected(seq, RejectReason.BAD_CRC))
                pos = start + 1
                continue
            try:
                message = _DECODERS[type_code](bytes(buffer[start + _HEADER_LENGTH : end - 2]))
            except PayloadError:
                events.append(Rejected(seq, RejectReason.BAD_PAYLOAD))
                pos = start + 1
                continue
            events.append(Received(seq, message))
            pos = end
        del buffer[:pos]


class DuRoboCodec:
    """The DU ROBO wire format behind the :class:`~mactrack.driver.messages.Codec` interface,
    of protocol ``version`` ``"1.1"`` (default) or ``"1"`` (without GET_IMU and IMU)."""

    encoder_modulus = 1 << 16
    clock_modulus_s = (1 << 32) / _MILLI
    wheel_speed_limit_rad_s = 0x7FFF / _MILLI

    def __init__(self, version: str = "1.1") -> None:
        if version not in VERSIONS:
            raise ValueError(f"version: got {version!r}; expected one of {', '.join(VERSIONS)}")
        self.version = version

    def encode(self, message: Message, seq: int) -> bytes:
        """The frame carrying ``message`` with ``seq``; ValueError if the wire cannot hold it
        (or, for version 1, if the message is of version 1.1)."""
        type_code, payload = encode_payload(message)
        if self.version == "1" and type_code in VERSION_1_1_TYPES:
            raise ValueError(f"message: got {message!r}; version 1 of the protocol has no such")
        return encode_frame(type_code, seq, payload)

    def decoder(self, accepts: Direction) -> FrameDecoder:
        """A fresh stream decoder for the messages travelling in direction ``accepts``."""
        return FrameDecoder(accepts, self.version)
