"""Faults the emulated robot can inject on its replies and on the link.

Per reply, independently: it is dropped (``drop_fraction``), or sent ``late_delay_s`` late
(``late_fraction``); a reply that is sent is preceded by garbage with probability
``garbage_fraction``.  Garbage is 1..``garbage_max_bytes`` random bytes, half the time followed
by a cut-off copy of the longest reply sent so far (a frame broken by a glitch on the line), so
that a receiver must resynchronise, and, when the cut-off frame is longer than the reply behind
it, drop it by the inter-byte limit (protocol, "Frame").  Timed faults count from the first frame
the host sends: after ``mute_after_s`` the robot stops answering (it still reads), after
``disconnect_after_s`` the link is closed, after ``motor_fault_after_s`` the motors are
disabled with the fault flag set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FaultSpec:
    """Which faults to inject, and how often."""

    garbage_fraction: float = 0.0
    garbage_max_bytes: int = 16
    drop_fraction: float = 0.0
    late_fraction: float = 0.0
    late_delay_s: float = 0.2
    mute_after_s: float | None = None
    disconnect_after_s: float | None = None
    motor_fault_after_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("garbage_fraction", "drop_fraction", "late_fraction"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name}: got {value!r}; expected a fraction 0..1")
        if self.garbage_max_bytes < 1:
            raise ValueError(
                f"garbage_max_bytes: got {self.garbage_max_bytes!r}; expected an integer >= 1"
            )
        for name in ("late_delay_s", "mute_after_s", "disconnect_after_s", "motor_fault_after_s"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: got {value!r}; expected a time >= 0 s")


@dataclass(frozen=True, slots=True)
class ReplyPlan:
    """What happens to one reply: sent or not, after how long, behind which garbage."""

    send: bool
    delay_s: float
    garbage: bytes


class FaultInjector:
    """Draws the fate of each reply from ``spec`` with ``rng``."""

    def __init__(self, spec: FaultSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        self._longest_frame = b""

    def plan_reply(self, frame: bytes) -> ReplyPlan:
        """The fate of the reply whose bytes are ``frame``."""
        spec = self.spec
        if len(frame) > len(self._longest_frame):
            self._longest_frame = frame
        if self._rng.random() < spec.drop_fraction:
            return ReplyPlan(False, 0.0, b"")
        delay_s = spec.late_delay_s if self._rng.random() < spec.late_fraction else 0.0
        garbage = self._garbage() if self._rng.random() < spec.garbage_fraction else b""
        return ReplyPlan(True, delay_s, garbage)

    def _garbage(self) -> bytes:
        length = int(self._rng.integers(1, self.spec.garbage_max_bytes + 1))
        noise = self._rng.integers(0, 256, size=length, dtype=np.uint8).tobytes()
        if self._rng.random() < 0.5:
            cut = int(self._rng.integers(1, len(self._longest_frame)))
            return noise + self._longest_frame[:cut]
        return noise

    def active(self, fault_after_s: float | None, since_first_frame_s: float | None) -> bool:
        """Whether a timed fault set to start ``fault_after_s`` after the first frame is on."""
        return (
            fault_after_s is not None
            and since_first_frame_s is not None
            and since_first_frame_s >= fault_after_s
        )
