"""Reference paths: timed curves in the world frame (REP-103), vectorized over time.

Each path gives its position and derivatives at any times ``t`` [s]; :meth:`ReferencePath.pose`
and :meth:`ReferencePath.speeds` derive the reference pose ``[x_r, y_r, theta_r]`` and the
reference speeds ``[v_r, w_r]`` from them (SCENARIOS.md):
``theta_r = atan2(ydot_r, xdot_r)``, ``v_r = |pdot_r|``,
``w_r = (xdot yddot - ydot xddot) / v_r^2``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mactrack.config import Config
from mactrack.errors import ConfigError

FloatArray = NDArray[np.float64]


class ReferencePath(ABC):
    """A timed reference curve ``p_r(t)``."""

    @abstractmethod
    def position(self, t: ArrayLike) -> FloatArray:
        """``p_r(t)``, shape ``(..., 2)`` [m]."""

    @abstractmethod
    def velocity(self, t: ArrayLike) -> FloatArray:
        """``pdot_r(t)``, shape ``(..., 2)`` [m/s]."""

    @abstractmethod
    def acceleration(self, t: ArrayLike) -> FloatArray:
        """``pddot_r(t)``, shape ``(..., 2)`` [m/s^2]."""

    def pose(self, t: ArrayLike) -> FloatArray:
        """``[x_r, y_r, theta_r]``, shape ``(..., 3)`` [m, m, rad]."""
        p = self.position(t)
        v = self.velocity(t)
        heading = np.arctan2(v[..., 1], v[..., 0])
        return np.concatenate([p, heading[..., None]], axis=-1)

    def speeds(self, t: ArrayLike) -> FloatArray:
        """``[v_r, w_r]``, shape ``(..., 2)`` [m/s, rad/s]; ``w_r = 0`` where the path stands."""
        v = self.velocity(t)
        a = self.acceleration(t)
        speed2 = v[..., 0] ** 2 + v[..., 1] ** 2
        cross = v[..., 0] * a[..., 1] - v[..., 1] * a[..., 0]
        turn = np.divide(cross, speed2, out=np.zeros_like(cross), where=speed2 > 1e-18)
        return np.stack([np.sqrt(speed2), turn], axis=-1)


class Figure8(ReferencePath):
    """Lemniscate of Gerono through the origin (seed §5.1):
    ``x = A sin(W t)``, ``y = A sin(W t) cos(W t)``, ``W = 2 pi / period``."""

    def __init__(self, size: float = 2.0, period: float = 40.0) -> None:
        self.size = size
        self.rate = 2.0 * math.pi / period

    def position(self, t: ArrayLike) -> FloatArray:
        s = self.rate * np.asarray(t, dtype=float)
        return np.stack([self.size * np.sin(s), 0.5 * self.size * np.sin(2 * s)], axis=-1)

    def velocity(self, t: ArrayLike) -> FloatArray:
        s = self.rate * np.asarray(t, dtype=float)
        k = self.size * self.rate
        return np.stack([k * np.cos(s), k * np.cos(2 * s)], axis=-1)

    def acceleration(self, t: ArrayLike) -> FloatArray:
        s = self.rate * np.asarray(t, dtype=float)
        k = self.size * self.rate**2
        return np.stack([-k * np.sin(s), -2 * k * np.sin(2 * s)], axis=-1)


class Circle(ReferencePath):
    """Counter-clockwise circle of ``radius`` through the origin, heading east at ``t = 0``."""

    def __init__(self, radius: float = 2.0, period: float = 40.0) -> None:
        self.radius = radius
        self.rate = 2.0 * math.pi / period

    def position(self, t: ArrayLike) -> FloatArray:
        s = self.rate * np.asarray(t, dtype=float)
        return np.stack([self.radius * np.sin(s), self.radius * (1 - np.cos(s))], axis=-1)

    def velocity(self, t: ArrayLike) -> FloatArray:
        s = self.rate * np.asarray(t, dtype=float)
        k = self.radius * self.rate
        return np.stack([k * np.cos(s), k * np.sin(s)], axis=-1)

    def acceleration(self, t: ArrayLike) -> FloatArray:
        s = self.rate * np.asarray(t, dtype=float)
        k = self.radius * self.rate**2
        return np.stack([-k * np.sin(s), k * np.cos(s)], axis=-1)


class Line(ReferencePath):
    """A straight line from ``start`` at ``speed`` [m/s] along ``heading`` [rad]."""

    def __init__(self, start: tuple[float, float], speed: float, heading: float) -> None:
        self.start = np.asarray(start, dtype=float)
        self.direction = np.array([math.cos(heading), math.sin(heading)])
        self.speed = speed

    def position(self, t: ArrayLike) -> FloatArray:
        t = np.asarray(t, dtype=float)[..., None]
        return self.start + self.speed * t * self.direction

    def velocity(self, t: ArrayLike) -> FloatArray:
        t = np.asarray(t, dtype=float)[..., None]
        return np.broadcast_to(self.speed * self.direction, t.shape[:-1] + (2,)).copy()

    def acceleration(self, t: ArrayLike) -> FloatArray:
        t = np.asarray(t, dtype=float)
        return np.zeros(t.shape + (2,))


class Waypoints(ReferencePath):
    """A smooth curve through ``points``, run at constant ``speed`` [m/s], then standing.

    The curve is the natural cubic spline through the points, parameterised by chord length
    (curvature continuous); time maps to arc length ``s = speed * t`` through a dense table.
    After the last point the reference stands there with the final heading.
    """

    def __init__(self, points: ArrayLike, speed: float, samples_per_segment: int = 400) -> None:
        self.points = np.asarray(points, dtype=float)
        if self.points.ndim != 2 or self.points.shape[1] != 2 or len(self.points) < 2:
            raise ConfigError(f"path.points = {self.points.tolist()}: expected >= 2 points [x, y]")
        chords = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        if np.any(chords <= 1e-9):
            raise ConfigError(
                f"path.points = {self.points.tolist()}: consecutive points must differ"
            )
        self.knots = np.concatenate([[0.0], np.cumsum(chords)])
        self.second = np.stack(
            [_natural_spline_second_derivatives(self.knots, self.points[:, i]) for i in (0, 1)],
            axis=1,
        )
        self.speed = speed
        u = np.linspace(0.0, self.knots[-1], samples_per_segment * (len(self.points) - 1) + 1)
        rate = np.linalg.norm(self._derivative(u, 1), axis=1)
        middle = np.linalg.norm(self._derivative(0.5 * (u[1:] + u[:-1]), 1), axis=1)
        # arc length by Simpson's rule on each interval
        pieces = (rate[:-1] + 4.0 * middle + rate[1:]) * np.diff(u) / 6.0
        arc = np.concatenate([[0.0], np.cumsum(pieces)])
        self._u_table, self._s_table, self._du_ds = u, arc, 1.0 / rate
        self.length = float(arc[-1])
        self.duration = self.length / speed
        end = self._derivative(np.array([self.knots[-1]]), 1)[0]
        self._final_heading = math.atan2(end[1], end[0])

    def _parameter(self, t: ArrayLike) -> tuple[FloatArray, NDArray[np.bool_]]:
        """The spline parameter at arc length ``speed * t`` (cubic Hermite interpolation of
        the table, with ``du/ds = 1 / |p'(u)|`` at its nodes), and whether the path moves."""
        s = self.speed * np.asarray(t, dtype=float)
        moving = (s >= 0) & (s < self.length)
        s = np.clip(s, 0.0, self.length)
        table_s, table_u, slope = self._s_table, self._u_table, self._du_ds
        i = np.clip(np.searchsorted(table_s, s, side="right") - 1, 0, len(table_s) - 2)
        h = table_s[i + 1] - table_s[i]
        x = (s - table_s[i]) / h
        h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
        h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
        u = h00 * table_u[i] + h10 * h * slope[i] + h01 * table_u[i + 1] + h11 * h * slope[i + 1]
        return u, moving

    def _derivative(self, u: FloatArray, order: int) -> FloatArray:
        """The spline's derivative of ``order`` (0, 1, 2) in its chord parameter."""
        i = np.clip(np.searchsorted(self.knots, u, side="right") - 1, 0, len(self.knots) - 2)
        h = (self.knots[i + 1] - self.knots[i])[..., None]
        a = ((self.knots[i + 1] - u) / h[..., 0])[..., None]
        b = 1.0 - a
        p0, p1 = self.points[i], self.points[i + 1]
        m0, m1 = self.second[i], self.second[i + 1]
        if order == 0:
            return a * p0 + b * p1 + ((a**3 - a) * m0 + (b**3 - b) * m1) * h**2 / 6.0
        if order == 1:
            return (p1 - p0) / h + (-(3 * a**2 - 1) * m0 + (3 * b**2 - 1) * m1) * h / 6.0
        return a * m0 + b * m1

    def position(self, t: ArrayLike) -> FloatArray:
        u, _ = self._parameter(t)
        return self._derivative(np.atleast_1d(u), 0).reshape(np.shape(u) + (2,))

    def velocity(self, t: ArrayLike) -> FloatArray:
        u, moving = self._parameter(t)
        d = self._derivative(np.atleast_1d(u), 1).reshape(np.shape(u) + (2,))
        unit = d / np.linalg.norm(d, axis=-1, keepdims=True)
        return np.where(moving[..., None], self.speed * unit, 0.0)

    def acceleration(self, t: ArrayLike) -> FloatArray:
        u, moving = self._parameter(t)
        d1 = self._derivative(np.atleast_1d(u), 1).reshape(np.shape(u) + (2,))
        d2 = self._derivative(np.atleast_1d(u), 2).reshape(np.shape(u) + (2,))
        norm = np.linalg.norm(d1, axis=-1)
        curvature = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / norm**3
        normal = np.stack([-d1[..., 1], d1[..., 0]], axis=-1) / norm[..., None]
        return np.where(moving[..., None], curvature[..., None] * self.speed**2 * normal, 0.0)

    def pose(self, t: ArrayLike) -> FloatArray:
        pose = super().pose(t)
        _, moving = self._parameter(t)
        ended = ~moving & (self.speed * np.asarray(t, dtype=float) >= self.length)
        pose[..., 2] = np.where(ended, self._final_heading, pose[..., 2])
        return pose


def _natural_spline_second_derivatives(knots: FloatArray, values: FloatArray) -> FloatArray:
    """Second derivatives at the knots of the natural cubic spline through ``values``."""
    n = len(knots)
    m = np.zeros(n)
    if n < 3:
        return m
    h = np.diff(knots)
    rhs = 6.0 * (np.diff(values[1:]) / h[1:] - np.diff(values[:-1]) / h[:-1])
    system = np.zeros((n - 2, n - 2))
    idx = np.arange(n - 2)
    system[idx, idx] = 2.0 * (h[:-1] + h[1:])
    system[idx[1:], idx[:-1]] = h[1:-1]
    system[idx[:-1], idx[1:]] = h[1:-1]
    m[1:-1] = np.linalg.solve(system, rhs)
    return m


def path_from_config(config: Config) -> ReferencePath:
    """The reference path of ``[path]`` (a line starts at ``sim.start``)."""
    path = config.path
    if path.kind == "figure8":
        return Figure8(path.size, path.period)
    if path.kind == "circle":
        return Circle(path.size, path.period)
    if path.kind == "line":
        return Line(config.sim.start, path.speed, math.radians(path.heading_deg))
    if not path.points:
        raise ConfigError("path.points is required for path.kind = 'waypoints'")
    return Waypoints(path.points, path.speed)
