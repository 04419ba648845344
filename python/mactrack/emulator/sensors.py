"""What the emulated robot measures: encoders, e-compass, position fix (protocol, "STATE").

* Encoders count ``ticks_per_rev`` per wheel turn, forward up, and wrap at the codec's
  ``encoder_modulus``; ``encoder_offset_ticks`` is the count at the start.
* The e-compass reads the heading clockwise from magnetic north with Gaussian noise.  The
  world frame is x east, y north, and magnetic north lies ``declination_deg`` east of the
  world's north, so the reading is ``90 deg - theta - declination`` (plus noise), in [0, 360).
* The navigation system takes a fix of H every ``fix_period_s`` (0: one for every STATE) with
  Gaussian noise of ``fix_noise_m`` per axis; a STATE flags its fix valid when a fix was taken
  since the previous STATE.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mactrack.emulator.physics import RobotPhysics


@dataclass(frozen=True)
class SensorSpec:
    """Noise and offsets of the emulated sensors."""

    compass_noise_deg: float = 1.0
    declination_deg: float = 0.0
    fix_noise_m: float = 0.005
    fix_period_s: float = 0.0
    encoder_offset_ticks: int = 0
    battery_v: float = 12.0

    def __post_init__(self) -> None:
        for name in ("compass_noise_deg", "fix_noise_m", "fix_period_s", "battery_v"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: got {value!r}; expected a number >= 0")
        if not math.isfinite(self.declination_deg):
            raise ValueError(f"declination_deg: got {self.declination_deg!r}; expected a number")


@dataclass(frozen=True, slots=True)
class Reading:
    """One set of sensor values, in SI units (ticks raw)."""

    left_ticks: int
    right_ticks: int
    compass_heading_rad: float
    fix_valid: bool
    fix_x_m: float
    fix_y_m: float


class Sensors:
    """Samples the sensors of ``physics`` with noise from ``rng``."""

    def __init__(
        self,
        spec: SensorSpec,
        physics: RobotPhysics,
        encoder_modulus: int,
        rng: np.random.Generator,
    ) -> None:
        self.spec = spec
        self._physics = physics
        self._encoder_modulus = encoder_modulus
        self._rng = rng
        self._ticks_per_rad = physics.spec.ticks_per_rev / math.tau
        self._last_fix_index = -1
        self._fix_x_m = 0.0
        self._fix_y_m = 0.0

    def read(self) -> Reading:
        """The sensor values at the physics' current time."""
        physics = self._physics
        left_rad, right_rad = physics.wheel_angles_rad
        x_m, y_m, theta_rad = physics.pose
        heading_deg = 90.0 - math.degrees(theta_rad) - self.spec.declination_deg
        heading_deg += self._rng.normal(0.0, self.spec.compass_noise_deg)
        fix_valid = self._take_fix(physics.time_s, x_m, y_m)
        return Reading(
            left_ticks=self._ticks(left_rad),
            right_ticks=self._ticks(right_rad),
            compass_heading_rad=math.radians(heading_deg % 360.0),
            fix_valid=fix_valid,
            fix_x_m=self._fix_x_m,
            fix_y_m=self._fix_y_m,
        )

    def _ticks(self, angle_rad: float) -> int:
        count = math.floor(angle_rad * self._ticks_per_rad) + self.spec.encoder_offset_ticks
        return count % self._encoder_modulus

    def _take_fix(self, time_s: float, x_m: float, y_m: float) -> bool:
        """Whether a fix was taken since the previous reading; if so it is stored."""
        period_s = self.spec.fix_period_s
        index = math.floor(time_s / period_s) if period_s > 0.0 else self._last_fix_index + 1
        if index == self._last_fix_index:
            return False
        self._last_fix_index = index
        noise_m = self._rng.normal(0.0, self.spec.fix_noise_m, size=2)
        self._fix_x_m = x_m + float(noise_m[0])
        self._fix_y_m = y_m + float(noise_m[1])
        return True
