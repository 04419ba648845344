"""Motion of the emulated robot: seed eq. 6 with a skid profile, behind first-order motors.

The state is ``[x_H, y_H, theta, omega_l, omega_r, phi_l, phi_r]``: the pose of the axle
midpoint H in the world frame (x east, y north, theta counter-clockwise from x), the actual
wheel speeds [rad/s] and the wheel angles [rad] the encoders count. Each wheel follows its
commanded speed with time constant ``tau = motor_time_constant_s``, which has the closed form
``omega(t + h) = omega_c + (omega(t) - omega_c) e^{-h / tau}``, and turns by its integral. The
body moves by seed eq. 6,

    x' = v cos theta + eta(t) sin theta,   y' = v sin theta - eta(t) cos theta,   theta' = w,

with ``(v, w)`` the wheels' mean speeds over each step of at most ``max_step_s`` through seed
eq. 2-3 (:func:`mactrack.kinematics.body_speeds`), integrated by the Rust core's RK4 step
(:func:`mactrack.plant_step`) with ``eta(t)`` evaluated continuously (docs/scenarios.md asks for
at least 20 steps per 0.1 s sampling period). The skid acts with the wheels' motion, as in the
simulator (:func:`~mactrack.skid.skid_share` of the faster wheel's rim speed
``r max(|omega_l|, |omega_r|)`` at each of the step's stage times): a standing robot is not
pushed. This module does not use the controller or its models.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mactrack._core import plant_step
from mactrack.kinematics import body_speeds
from mactrack.skid import skid_share

_POSE, _SPEEDS, _ANGLES = slice(0, 3), slice(3, 5), slice(5, 7)


@dataclass(frozen=True)
class RobotSpec:
    """The emulated robot's build, reported in INFO (protocol, "Robot -> host")."""

    wheel_radius_m: float = 0.05
    axle_length_m: float = 0.30
    ticks_per_rev: int = 2048
    wheel_speed_max_rad_s: float = 20.0
    motor_time_constant_s: float = 0.03
    firmware: int = 1
    #: Wheel rim speed from which the skid acts in full (``[skid] full_speed``) [m/s].
    skid_full_speed_m_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("wheel_radius_m", "axle_length_m", "wheel_speed_max_rad_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}: got {value!r}; expected a positive number")
        if not 0 < self.ticks_per_rev <= 0xFFFF:
            raise ValueError(f"ticks_per_rev: got {self.ticks_per_rev!r}; expected 1..65535")
        if not (math.isfinite(self.skid_full_speed_m_s) and self.skid_full_speed_m_s >= 0.0):
            raise ValueError(
                f"skid_full_speed_m_s: got {self.skid_full_speed_m_s!r}; expected >= 0"
            )
        if not (math.isfinite(self.motor_time_constant_s) and self.motor_time_constant_s >= 0.0):
            raise ValueError(
                f"motor_time_constant_s: got {self.motor_time_constant_s!r}; expected >= 0"
            )


class RobotPhysics:
    """Integrates the robot's motion in time under a wheel-speed command held between calls."""

    def __init__(
        self,
        spec: RobotSpec,
        eta_m_s: Callable[[float], float],
        start_pose: tuple[float, float, float],
        max_step_s: float = 0.002,
    ) -> None:
        self.spec = spec
        self._eta_m_s = eta_m_s
        self._max_step_s = max_step_s
        self.time_s = 0.0
        self.state: NDArray[np.float64] = np.zeros(7)
        self.state[_POSE] = start_pose
        self.command_rad_s: NDArray[np.float64] = np.zeros(2)
        #: The integrals since the start of ``w eta`` [m/s] and ``w v`` [m/s] (Simpson's rule
        #: over each step), what an IMU's window means need (:mod:`mactrack.emulator.imu`).
        self.turn_integrals = (0.0, 0.0)

    @property
    def pose(self) -> tuple[float, float, float]:
        """True pose ``(x_H [m], y_H [m], theta [rad])`` in the world frame."""
        x_m, y_m, theta_rad = self.state[_POSE]
        return float(x_m), float(y_m), float(theta_rad)

    @property
    def wheel_speeds_rad_s(self) -> tuple[float, float]:
        """Actual left and right wheel speeds [rad/s]."""
        left, right = self.state[_SPEEDS]
        return float(left), float(right)

    @property
    def wheel_angles_rad(self) -> tuple[float, float]:
        """Left and right wheel angles [rad] since the start."""
        left, right = self.state[_ANGLES]
        return float(left), float(right)

    def eta_m_s(self) -> float:
        """Skid velocity acting now [m/s]: the profile's, scaled by the wheels' motion."""
        return self._acting_eta(self.time_s, self.state[_SPEEDS])

    def _acting_eta(self, t: float, wheel_speeds_rad_s: NDArray[np.float64]) -> float:
        """``eta(t)`` times the share of it that acts at these wheel speeds [rad/s]."""
        rim_m_s = self.spec.wheel_radius_m * float(np.max(np.abs(wheel_speeds_rad_s)))
        return float(self._eta_m_s(t)) * skid_share(rim_m_s, self.spec.skid_full_speed_m_s)

    def set_command(self, left_rad_s: float, right_rad_s: float) -> None:
        """Hold these wheel speeds as the motors' set point from now on."""
        self.command_rad_s = np.array([left_rad_s, right_rad_s], dtype=float)
        if self.spec.motor_time_constant_s == 0.0:
            state = self.state.copy()
            state[_SPEEDS] = self.command_rad_s
            self.state = state

    def advance(self, time_s: float) -> None:
        """Integrate up to ``time_s`` (no-op if it is not later than the current time)."""
        span_s = time_s - self.time_s
        if span_s <= 0.0:
            return
        steps = max(1, math.ceil(span_s / self._max_step_s))
        h = span_s / steps
        spec = self.spec
        tau = spec.motor_time_constant_s
        # share of the gap to the set point closed over one step, over half of one (the RK4
        # stage in the middle), and the step's mean share
        closed = 1.0 - math.exp(-h / tau) if tau > 0.0 else 1.0
        half_closed = 1.0 - math.exp(-h / (2 * tau)) if tau > 0.0 else 1.0
        mean_closed = 1.0 - tau * closed / h if tau > 0.0 else 1.0
        command = self.command_rad_s
        t = self.time_s
        pose = self.state[_POSE]
        speeds = self.state[_SPEEDS]
        angles = self.state[_ANGLES]
        turn_eta, turn_v = self.turn_integrals
        for _ in range(steps):
            mean = speeds + mean_closed * (command - speeds)
            middle = speeds + half_closed * (command - speeds)
            end = speeds + closed * (command - speeds)
            v, w = body_speeds(mean[0], mean[1], spec.wheel_radius_m, spec.axle_length_m)
            etas = (
                self._acting_eta(t, speeds),
                self._acting_eta(t + h / 2, middle),
                self._acting_eta(t + h, end),
            )
            pose = plant_step(pose, (v, w), etas, h)
            turn_eta += h * w * (etas[0] + 4.0 * etas[1] + etas[2]) / 6.0
            turn_v += h * w * v
            angles = angles + h * mean
            speeds = end
            t += h
        # one new array, so that a reader in another thread sees one consistent state
        self.state = np.concatenate([pose, speeds, angles])
        self.turn_integrals = (turn_eta, turn_v)
        self.time_s = time_s
