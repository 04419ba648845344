"""A DU ROBO on a pseudo-terminal: the emulated robot served to any client of the slave device.

The server opens a pty in raw mode, optionally points ``link_path`` (a symbolic link) at its
slave device so that ``mactrack run --port LINK_PATH`` can open it, and answers every frame the
host writes as docs/protocol.md says: the reply echoes the request's seq, a frame dropped for
a bad CRC, an unknown type or a bad length is answered with ERROR.  Replies pass through the
fault injector.  The server runs in the calling thread (:meth:`PtyServer.serve`) or in a
background thread (:meth:`PtyServer.start`); it keeps its own slave descriptor open so that
clients may come and go.  The physics is brought up to date at every wake-up (at least every
10 ms), so a reply never waits for a long integration.
"""

from __future__ import annotations

import heapq
import json
import math
import os
import select
import threading
import time
import tty
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from types import TracebackType
from typing import TextIO

import numpy as np

from mactrack.driver.codec import DuRoboCodec
from mactrack.driver.messages import (
    Codec,
    Direction,
    ErrorReply,
    Message,
    Received,
    Rejected,
    Reply,
    State,
)
from mactrack.emulator.device import DuRoboDevice, EmulatorSpec, TruthSample
from mactrack.emulator.faults import FaultInjector
from mactrack.errors import ConfigError

_READ_CHUNK_BYTES = 4096
_IDLE_WAKE_S = 0.01


@dataclass(frozen=True, slots=True)
class HostFrame:
    """A frame the host sent: when it arrived (monotonic), its seq and message."""

    time_s: float
    seq: int
    message: Message


class PtyServer:
    """Serves one emulated DU ROBO on a new pseudo-terminal."""

    def __init__(
        self,
        spec: EmulatorSpec,
        eta_m_s: Callable[[float], float] = lambda t: 0.0,
        link_path: str | Path | None = None,
        truth_log: TextIO | None = None,
        codec: Codec | None = None,
    ) -> None:
        self.codec: Codec = codec if codec is not None else DuRoboCodec(spec.protocol)
        self.start_s = time.monotonic()
        self.device = DuRoboDevice(
            spec, eta_m_s, self.start_s, self.codec.encoder_modulus, self.codec.clock_modulus_s
        )
        self._faults = FaultInjector(spec.faults, np.random.default_rng([spec.seed, 1]))
        self._decoder = self.codec.decoder(Direction.HOST_TO_ROBOT)
        self._truth_log = truth_log
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._late: list[tuple[float, int, bytes]] = []
        self._late_count = 0
        self._first_frame_s: float | None = None
        self._muted = False
        self._closed = False
        self._disconnect_requested = threading.Event()
        #: Frames the host sent, in order of arrival.
        self.received: list[HostFrame] = []
        #: Frames from the host the decoder dropped.
        self.rejected: list[Rejected] = []
        self._master_fd, self._slave_fd = os.openpty()
        tty.setraw(self._slave_fd)
        os.set_blocking(self._master_fd, False)
        self._wake_read_fd, self._wake_write_fd = os.pipe()
        #: The pty's slave device, e.g. ``/dev/pts/3``.
        self.slave_path = os.ttyname(self._slave_fd)
        self.link_path = Path(link_path) if link_path is not None else None
        if self.link_path is not None:
            self._make_link(self.link_path)

    @property
    def port(self) -> str:
        """What a client opens: the link if there is one, else the slave device."""
        return str(self.link_path) if self.link_path is not None else self.slave_path

    def _make_link(self, link_path: Path) -> None:
        if link_path.is_symlink():
            link_path.unlink()
        elif link_path.exists():
            self.close()
            raise ConfigError(
                f"link path {str(link_path)!r} exists and is not a symbolic link; "
                "expected a free path (or an old link to replace)"
            )
        try:
            link_path.symlink_to(self.slave_path)
        except OSError as error:
            self.close()
            raise ConfigError(
                f"link path {str(link_path)!r}: cannot create the link ({error.strerror})"
            ) from None

    def start(self) -> PtyServer:
        """Serve in a background thread until :meth:`close`."""
        self._thread = threading.Thread(target=self.serve, name="du-robo-emulator", daemon=True)
        self._thread.start()
        return self

    def serve(self, duration_s: float | None = None) -> None:
        """Serve in this thread until :meth:`request_stop`, a disconnect, or ``duration_s``."""
        end_s = math.inf if duration_s is None else time.monotonic() + duration_s
        while not self._stop.is_set() and not self._closed:
            if self._disconnect_requested.is_set():
                self._disconnect()
                break
            now_s = time.monotonic()
            if now_s >= end_s:
                break
            wake_s = min(end_s, now_s + _IDLE_WAKE_S)
            expiry_s = self._decoder.expiry_s()
            if expiry_s is not None:
                wake_s = min(wake_s, expiry_s + 1e-4)
            if self._late:
                wake_s = min(wake_s, self._late[0][0])
            readable, _, _ = select.select(
                [self._master_fd, self._wake_read_fd], [], [], max(0.0, wake_s - now_s)
            )
            data = self._read() if self._master_fd in readable else b""
            if self._wake_read_fd in readable:
                os.read(self._wake_read_fd, _READ_CHUNK_BYTES)
            now_s = time.monotonic()
            with self._lock:
                self.device.advance(now_s)
                self._apply_timed_faults(now_s)
                if self._closed:
                    break
                for event in self._decoder.feed(data, now_s):
                    self._on_event(event, now_s)
            self._send_due_late(now_s)

    def _read(self) -> bytes:
        try:
            return os.read(self._master_fd, _READ_CHUNK_BYTES)
        except (BlockingIOError, InterruptedError):
            return b""

    def _on_event(self, event: Received | Rejected, now_s: float) -> None:
        if self._first_frame_s is None:
            self._first_frame_s = now_s
        if isinstance(event, Rejected):
            self.rejected.append(event)
            code = event.reason.error_code
            if code is not None and event.seq is not None:
                self._reply(ErrorReply(code), event.seq, now_s)
            return
        self.received.append(HostFrame(now_s, event.seq, event.message))
        reply = self.device.handle(event.message, now_s)
        if isinstance(reply, State) and self._truth_log is not None:
            self._truth_log.write(json.dumps(asdict(self.device.truth())) + "\n")
            self._truth_log.flush()
        self._reply(reply, event.seq, now_s)

    def _reply(self, reply: Reply, seq: int, now_s: float) -> None:
        if self._muted:
            return
        frame = self.codec.encode(reply, seq)
        plan = self._faults.plan_reply(frame)
        if not plan.send:
            return
        if plan.delay_s > 0.0:
            self._late_count += 1
            heapq.heappush(
                self._late, (now_s + plan.delay_s, self._late_count, plan.garbage + frame)
            )
        else:
            self._write(plan.garbage + frame)

    def _send_due_late(self, now_s: float) -> None:
        while self._late and self._late[0][0] <= now_s and not self._closed:
            _, _, data = heapq.heappop(self._late)
            self._write(data)

    def _apply_timed_faults(self, now_s: float) -> None:
        faults = self._faults
        spec = faults.spec
        since_s = None if self._first_frame_s is None else now_s - self._first_frame_s
        if faults.active(spec.mute_after_s, since_s):
            self._muted = True
        if faults.active(spec.motor_fault_after_s, since_s) and not self.device.motor_fault:
            self.device.disable_motors(now_s)
        if faults.active(spec.disconnect_after_s, since_s):
            self._disconnect()

    def _write(self, data: bytes) -> None:
        """Write to the line; bytes nobody reads are lost, as on a real line."""
        view = memoryview(data)
        while view:
            try:
                written = os.write(self._master_fd, view)
            except (BlockingIOError, InterruptedError):
                return
            view = view[written:]

    def mute(self) -> None:
        """Stop answering from now on (frames are still read and recorded)."""
        self._muted = True

    def truth(self) -> TruthSample:
        """The robot's true pose and motion now."""
        with self._lock:
            self.device.advance(time.monotonic())
            return self.device.truth()

    def host_messages(self, kind: type) -> list[HostFrame]:
        """The frames received so far whose message is of class ``kind``."""
        return [frame for frame in list(self.received) if isinstance(frame.message, kind)]

    def request_stop(self) -> None:
        """Make :meth:`serve` return soon; safe from a signal handler or another thread."""
        self._stop.set()
        if self._wake_write_fd >= 0:
            os.write(self._wake_write_fd, b"\0")

    def disconnect(self) -> None:
        """Close the line now, as if the robot's cable were pulled."""
        if self._thread is None:
            self._disconnect()
            return
        self._disconnect_requested.set()
        os.write(self._wake_write_fd, b"\0")
        self._thread.join()
        self._thread = None
        self._disconnect()

    def _disconnect(self) -> None:
        """Close the pty and remove the link (in the serving thread, or with none running)."""
        if not self._closed:
            self._closed = True
            os.close(self._master_fd)
            os.close(self._slave_fd)
            if self.link_path is not None and self.link_path.is_symlink():
                self.link_path.unlink()

    def close(self) -> None:
        """Stop serving, close the pty and remove the link."""
        if self._thread is not None:
            self.request_stop()
            self._thread.join()
            self._thread = None
        self._disconnect()
        if self._wake_read_fd >= 0:
            os.close(self._wake_read_fd)
            os.close(self._wake_write_fd)
            self._wake_read_fd = self._wake_write_fd = -1

    def __enter__(self) -> PtyServer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
