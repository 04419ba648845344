"""Reference paths: timed curves in the world frame (REP-103), vectorized over time.

Each path gives its position and derivatives at any times ``t`` [s]; :meth:`ReferencePath.pose`
and :meth:`ReferencePath.speeds` derive the reference pose ``[x_r, y_r, theta_r]`` and the
reference speeds ``[v_r, w_r]`` from them (docs/scenarios.md):
``theta_r = atan2(ydot_r, xdot_r)``, ``v_r = |pdot_r|``,
``w_r = (xdot yddot - ydot xddot) / v_r^2``.

The figure-eight and the circle are timed curves of their own. The paths people draw are a
geometric :class:`Curve` parameterized by its arc length ``s`` [m] (a line, a spline through
points, lines and arcs) timed by a separate :class:`SpeedProfile` ``s(t)``, joined by
:class:`CurvePath`; the timing is :class:`ConstantSpeed`, or with ``path.timing =
"traction"`` the profile of :mod:`mactrack.traction`, which slows for the curvature and the
grip (the figure-eight and the circle are then re-timed on their geometry too), without
touching the curves. An open path ends: its reference then holds the last pose, at speed 0.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mactrack.config import Config
from mactrack.errors import ConfigError
from mactrack.tables import read_columns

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

    @property
    def duration(self) -> float:
        """When the path ends and its reference stands [s]; ``math.inf`` if it never does."""
        return math.inf

    @property
    def lap_time(self) -> float | None:
        """The time of one lap of a closed path, or from the start to the end of an open one
        [s]; None for a path that neither laps nor ends (a line)."""
        return None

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

    @property
    def lap_time(self) -> float:
        return 2.0 * math.pi / self.rate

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

    @property
    def lap_time(self) -> float:
        return 2.0 * math.pi / self.rate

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


# --------------------------------------------------------------------------- geometry


class Curve(ABC):
    """A plane curve parameterized by its arc length ``s`` [m] from its start.

    ``length`` is its arc length (``math.inf`` without end); a ``closed`` curve is a loop and
    takes ``s`` modulo ``length``, an open one is defined on ``[0, length]``.
    """

    length: float
    closed: bool

    @abstractmethod
    def point(self, s: FloatArray) -> FloatArray:
        """The point at arc length ``s``, shape ``s.shape + (2,)`` [m]."""

    @abstractmethod
    def heading(self, s: FloatArray) -> FloatArray:
        """The tangent's direction at ``s``, counter-clockwise from x [rad]."""

    @abstractmethod
    def curvature(self, s: FloatArray) -> FloatArray:
        """The signed curvature ``d heading / ds`` at ``s``, positive turning left [1/m]."""


class StraightCurve(Curve):
    """A ray from ``start`` along ``heading`` [rad], without end."""

    def __init__(self, start: ArrayLike, heading: float) -> None:
        self.start = np.asarray(start, dtype=float)
        self.direction = np.array([math.cos(heading), math.sin(heading)])
        self.angle = heading
        self.length = math.inf
        self.closed = False

    def point(self, s: FloatArray) -> FloatArray:
        return self.start + s[..., None] * self.direction

    def heading(self, s: FloatArray) -> FloatArray:
        return np.full(np.shape(s), self.angle)

    def curvature(self, s: FloatArray) -> FloatArray:
        return np.zeros(np.shape(s))


class LineArcCurve(Curve):
    """Straight lines between ``points`` [m], each corner rounded by a circular arc of
    ``corner_radius`` [m] tangent to both lines; a ``closed`` one returns to the first point.

    A corner turning by ``phi`` starts its arc ``corner_radius tan(|phi| / 2)`` before the
    point and ends as far after it; points in line make no arc. An open curve runs from the
    first point to the last; a closed one starts on its first line where the arc of the first
    point ends, so a first point in the middle of a side starts it exactly there.
    """

    def __init__(
        self,
        points: ArrayLike,
        corner_radius: float,
        closed: bool = False,
        where: str = "path.points",
    ) -> None:
        corners = _distinct_points(points, closed, where)
        self.closed = closed
        sides = np.roll(corners, -1, axis=0) - corners if closed else np.diff(corners, axis=0)
        side_length = np.linalg.norm(sides, axis=1)
        direction = sides / side_length[:, None]
        angle = np.arctan2(direction[:, 1], direction[:, 0])
        # turn at each point: into it along the side before, out along the side after
        before = np.roll(angle, 1) if closed else angle[:-1]
        after = angle if closed else angle[1:]
        turn = np.angle(np.exp(1j * (after - before)))
        if np.any(np.abs(turn) > math.pi - 1e-6):
            i = int(np.argmax(np.abs(turn))) + (0 if closed else 1)
            raise ConfigError(
                f"{where}: the path turns back on itself at point {i} "
                f"{corners[i].tolist()}; expected corners that turn by less than 180 deg"
            )
        cut = corner_radius * np.tan(0.5 * np.abs(turn))  # from each corner point to its arc
        # the cut and the turn at the start and at the end of each side
        if closed:
            cut_start, cut_end, turn_end = cut, np.roll(cut, -1), np.roll(turn, -1)
        else:
            cut_start = np.concatenate([[0.0], cut])
            cut_end = np.concatenate([cut, [0.0]])
            turn_end = np.concatenate([turn, [0.0]])
        line = side_length - cut_start - cut_end
        if np.any(line < -1e-9 * side_length):
            share = (cut_start + cut_end) / corner_radius
            largest = float(np.min(side_length[share > 0] / share[share > 0]))
            i = int(np.argmin(line))
            raise ConfigError(
                f"path.corner_radius = {corner_radius:g}: the arcs at both ends of side {i} "
                f"need {cut_start[i] + cut_end[i]:.3g} m of its {side_length[i]:.3g} m; "
                f"expected a radius <= {largest:.3g} m"
            )
        # pieces of constant curvature: (start point, start heading, curvature, length)
        pieces: list[tuple[FloatArray, float, float, float]] = []
        for i in range(len(sides)):
            start = corners[i] + cut_start[i] * direction[i]
            if line[i] > 1e-12:
                pieces.append((start, float(angle[i]), 0.0, float(line[i])))
            end_turn = float(turn_end[i])
            if abs(end_turn) > 1e-12:
                arc_start = corners[(i + 1) % len(corners)] - cut_end[i] * direction[i]
                pieces.append(
                    (
                        arc_start,
                        float(angle[i]),
                        math.copysign(1.0 / corner_radius, end_turn),
                        corner_radius * abs(end_turn),
                    )
                )
        self._start = np.array([p[0] for p in pieces])
        self._heading = np.array([p[1] for p in pieces])
        self._curvature = np.array([p[2] for p in pieces])
        lengths = np.array([p[3] for p in pieces])
        self._offset = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
        self.length = float(np.sum(lengths))

    def _piece(self, s: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
        s = np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        i = np.clip(np.searchsorted(self._offset, s, side="right") - 1, 0, len(self._offset) - 1)
        return i, s - self._offset[i]

    def point(self, s: FloatArray) -> FloatArray:
        i, along = self._piece(s)
        half_turn = 0.5 * self._curvature[i] * along
        # the chord of an arc of length d and curvature k: d sinc(k d / 2) along heading + k d / 2
        chord = along * np.sinc(half_turn / math.pi)
        middle = self._heading[i] + half_turn
        return self._start[i] + chord[..., None] * np.stack([np.cos(middle), np.sin(middle)], -1)

    def heading(self, s: FloatArray) -> FloatArray:
        i, along = self._piece(s)
        return self._heading[i] + self._curvature[i] * along

    def curvature(self, s: FloatArray) -> FloatArray:
        i, _ = self._piece(s)
        return self._curvature[i]


def hermite_table(
    table_x: FloatArray, table_y: FloatArray, slope: FloatArray, x: FloatArray
) -> FloatArray:
    """``y(x)`` by cubic Hermite interpolation of a table: values ``table_y`` and slopes
    ``dy/dx`` at the increasing nodes ``table_x`` (``x`` within them)."""
    i = np.clip(np.searchsorted(table_x, x, side="right") - 1, 0, len(table_x) - 2)
    h = table_x[i + 1] - table_x[i]
    u = (x - table_x[i]) / h
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * table_y[i] + h10 * h * slope[i] + h01 * table_y[i + 1] + h11 * h * slope[i + 1]


class SplineCurve(Curve):
    """A smooth curve through ``points`` [m]: a cubic spline with tension, curvature
    continuous, natural at the ends of an open one and periodic when ``closed``.

    In the chord-length parameter ``u``, each piece is the cubic Hermite curve between two
    points; the tangents ``m_i`` make the second derivative jump by ``nu_i m_i`` at point
    ``i`` (the nu-spline of Nielson, 1974): a jump along the tangent, so the curvature stays
    continuous. ``nu_i = 0`` gives the cubic spline through the points;
    ``nu_i = tension min(1, 1 - cos phi_i)^2 / min(h_{i-1}, h_i)`` at a point that turns the
    polygon by ``phi_i`` between sides ``h`` pulls the curve towards the straight sides where
    the polygon turns sharply (90 deg and more), and hardly where it turns little. A curve
    through a corner point must leave the polygon near it; through the corners of a 4 x 3 m
    box the default tension halves the bulge of the plain spline (0.40 against 0.76 m, open)
    for turns of up to 3 1/m at the corners. Arc length is tabulated densely and inverted by
    cubic Hermite interpolation, the points among its nodes.
    """

    def __init__(
        self,
        points: ArrayLike,
        closed: bool = False,
        tension: float = 5.0,
        where: str = "path.points",
        samples_per_piece: int = 400,
    ) -> None:
        knots = _distinct_points(points, closed, where)
        self.closed = closed
        self._points = np.vstack([knots, knots[:1]]) if closed else knots
        sides = np.diff(self._points, axis=0)
        self._h = np.linalg.norm(sides, axis=1)
        self._u = np.concatenate([[0.0], np.cumsum(self._h)])
        tangents = _spline_tangents(sides, self._h, closed, tension)
        self._m = np.vstack([tangents, tangents[:1]]) if closed else tangents
        pieces = len(self._h)
        samples = max(16, min(samples_per_piece, 400_000 // pieces))
        # the points are nodes of the table: the second derivative jumps there
        u = np.concatenate(
            [np.linspace(self._u[i], self._u[i + 1], samples + 1)[:-1] for i in range(pieces)]
            + [self._u[-1:]]
        )
        rate = np.linalg.norm(self._derivative(u, 1), axis=1)
        middle = np.linalg.norm(self._derivative(0.5 * (u[1:] + u[:-1]), 1), axis=1)
        # arc length by Simpson's rule on each interval
        arc = np.concatenate(
            [[0.0], np.cumsum((rate[:-1] + 4.0 * middle + rate[1:]) * np.diff(u) / 6.0)]
        )
        self._u_table, self._s_table, self._du_ds = u, arc, 1.0 / rate
        self.length = float(arc[-1])

    def _parameter(self, s: FloatArray) -> FloatArray:
        """The chord parameter at arc length ``s`` (cubic Hermite interpolation of the
        table, with ``du/ds = 1 / |p'(u)|`` at its nodes)."""
        s = np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        return hermite_table(self._s_table, self._u_table, self._du_ds, s)

    def _derivative(self, u: FloatArray, order: int) -> FloatArray:
        """The spline's derivative of ``order`` (0, 1, 2) in its chord parameter."""
        i = np.clip(np.searchsorted(self._u, u, side="right") - 1, 0, len(self._h) - 1)
        h = self._h[i][..., None]
        x = ((u - self._u[i]) / self._h[i])[..., None]
        if order == 0:
            w = (2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x, -2 * x**3 + 3 * x**2, x**3 - x**2)
            scale = 1.0
        elif order == 1:
            w = (6 * x**2 - 6 * x, 3 * x**2 - 4 * x + 1, 6 * x - 6 * x**2, 3 * x**2 - 2 * x)
            scale = 1.0 / h
        else:
            w = (12 * x - 6, 6 * x - 4, 6 - 12 * x, 6 * x - 2)
            scale = 1.0 / h**2
        p0, p1 = self._points[i], self._points[i + 1]
        m0, m1 = self._m[i], self._m[i + 1]
        return (w[0] * p0 + w[1] * h * m0 + w[2] * p1 + w[3] * h * m1) * scale

    def _evaluate(self, s: FloatArray, order: int) -> FloatArray:
        u = np.atleast_1d(self._parameter(s))
        return self._derivative(u, order).reshape(np.shape(s) + (2,))

    def point(self, s: FloatArray) -> FloatArray:
        return self._evaluate(s, 0)

    def heading(self, s: FloatArray) -> FloatArray:
        d = self._evaluate(s, 1)
        return np.arctan2(d[..., 1], d[..., 0])

    def curvature(self, s: FloatArray) -> FloatArray:
        d1, d2 = self._evaluate(s, 1), self._evaluate(s, 2)
        cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        return cross / np.linalg.norm(d1, axis=-1) ** 3


def _spline_tangents(sides: FloatArray, h: FloatArray, closed: bool, tension: float) -> FloatArray:
    """The tangents ``m_i`` of the nu-spline (:class:`SplineCurve`): at an inner point,
    ``2 m_{i-1} / h_{i-1} + (4 / h_{i-1} + 4 / h_i + nu_i) m_i + 2 m_{i+1} / h_i
    = 6 d_{i-1} / h_{i-1}^2 + 6 d_i / h_i^2`` for the sides ``d``; at the ends of an open
    curve the second derivative is zero."""
    if closed:
        h_before, h_after = np.roll(h, 1), h
        d_before, d_after = np.roll(sides, 1, axis=0), sides
    else:
        h_before, h_after = h[:-1], h[1:]
        d_before, d_after = sides[:-1], sides[1:]
    cos_turn = np.sum(d_before * d_after, axis=1) / (h_before * h_after)
    nu = tension * np.minimum(1.0 - cos_turn, 1.0) ** 2 / np.minimum(h_before, h_after)
    diagonal = 4.0 / h_before + 4.0 / h_after + nu
    lower, upper = 2.0 / h_before, 2.0 / h_after
    rhs = 6.0 * d_before / h_before[:, None] ** 2 + 6.0 * d_after / h_after[:, None] ** 2
    if not closed:
        # natural ends: 4 m_0 + 2 m_1 = 6 d_0 / h_0, and 2 m_{n-2} + 4 m_{n-1} = 6 d / h
        diagonal = np.concatenate([[4.0 / h[0]], diagonal, [4.0 / h[-1]]])
        lower = np.concatenate([[0.0], lower, [2.0 / h[-1]]])
        upper = np.concatenate([[2.0 / h[0]], upper, [0.0]])
        rhs = np.vstack([6.0 * sides[:1] / h[0] ** 2, rhs, 6.0 * sides[-1:] / h[-1] ** 2])
    return _solve_tridiagonal(lower, diagonal, upper, rhs, cyclic=closed)


def _solve_tridiagonal(
    lower: FloatArray, diagonal: FloatArray, upper: FloatArray, rhs: FloatArray, cyclic: bool
) -> FloatArray:
    """Solves ``lower_i x_{i-1} + diagonal_i x_i + upper_i x_{i+1} = rhs_i`` (indices modulo
    ``n`` when ``cyclic``, by the Sherman-Morrison formula) for a diagonally dominant system."""
    if not cyclic:
        return _thomas(lower, diagonal, upper, rhs)
    n = len(diagonal)
    gamma = -diagonal[0]
    corner_top, corner_bottom = lower[0], upper[-1]  # x_{n-1} in row 0, x_0 in row n-1
    banded = diagonal.copy()
    banded[0] -= gamma
    banded[-1] -= corner_top * corner_bottom / gamma
    y = _thomas(lower, banded, upper, rhs)
    u = np.zeros((n, 1))
    u[0], u[-1] = gamma, corner_bottom
    z = _thomas(lower, banded, upper, u)
    # v = (1, 0, ..., 0, corner_top / gamma)
    vy = y[0] + corner_top / gamma * y[-1]
    vz = z[0, 0] + corner_top / gamma * z[-1, 0]
    return y - np.outer(z[:, 0], vy / (1.0 + vz))


def _thomas(
    lower: FloatArray, diagonal: FloatArray, upper: FloatArray, rhs: FloatArray
) -> FloatArray:
    """The Thomas algorithm for a tridiagonal system (``lower[0]`` and ``upper[-1]`` unused)."""
    n = len(diagonal)
    c = np.zeros(n)
    d = np.zeros_like(rhs, dtype=float)
    c[0] = upper[0] / diagonal[0]
    d[0] = rhs[0] / diagonal[0]
    for i in range(1, n):
        pivot = diagonal[i] - lower[i] * c[i - 1]
        c[i] = upper[i] / pivot if i < n - 1 else 0.0
        d[i] = (rhs[i] - lower[i] * d[i - 1]) / pivot
    for i in range(n - 2, -1, -1):
        d[i] -= c[i] * d[i + 1]
    return d


def _distinct_points(points: ArrayLike, closed: bool, where: str) -> FloatArray:
    """The points as an ``(n, 2)`` array, consecutive ones distinct; a closed curve's last
    point may repeat its first (it is dropped) and needs 3 distinct points."""
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2 or len(array) < 2:
        raise ConfigError(f"{where} = {array.tolist()}: expected >= 2 points [x, y]")
    if closed and len(array) > 2 and np.allclose(array[0], array[-1], rtol=0.0, atol=1e-9):
        array = array[:-1]
    steps = np.linalg.norm(np.diff(array, axis=0), axis=1)
    if np.any(steps <= 1e-9):
        i = int(np.argmax(steps <= 1e-9))
        raise ConfigError(
            f"{where}: points {i} and {i + 1} are both {array[i].tolist()}; "
            "expected consecutive points to differ"
        )
    if closed and len(array) < 3:
        raise ConfigError(f"{where}: a closed path needs at least 3 distinct points")
    return array


# --------------------------------------------------------------------------- timing


class SpeedProfile(ABC):
    """The timing of a path along its curve: arc length ``s(t)`` [m] and its rates."""

    @property
    @abstractmethod
    def duration(self) -> float:
        """When the path reaches its end and stands [s] (``math.inf``: never)."""

    @abstractmethod
    def arc_length(self, t: FloatArray) -> FloatArray:
        """``s(t)`` [m]."""

    @abstractmethod
    def speed(self, t: FloatArray) -> FloatArray:
        """``ds/dt`` [m/s], the reference speed ``v_r``."""

    @abstractmethod
    def acceleration(self, t: FloatArray) -> FloatArray:
        """``d^2 s / dt^2`` [m/s^2]."""

    def time_to(self, s: float) -> float:
        """When ``s(t)`` first reaches ``s`` [m] (``math.inf``: never); by bisection here."""
        high = 1.0
        while float(self.arc_length(np.array(high))) < s:
            high *= 2.0
            if high > 1e9:
                return math.inf
        low = 0.0
        for _ in range(80):
            middle = 0.5 * (low + high)
            if float(self.arc_length(np.array(middle))) < s:
                low = middle
            else:
                high = middle
        return high


class ConstantSpeed(SpeedProfile):
    """``s(t) = speed t`` [m/s] up to ``length`` [m], then held: the reference stands at the
    end of an open curve (``length = math.inf``: it never ends). Standing before ``t = 0``."""

    def __init__(self, speed: float, length: float = math.inf) -> None:
        self.value = speed
        self.length = length

    @property
    def duration(self) -> float:
        return self.length / self.value

    def _moving(self, t: FloatArray) -> NDArray[np.bool_]:
        return (t >= 0.0) & (t < self.duration)

    def arc_length(self, t: FloatArray) -> FloatArray:
        return np.clip(self.value * t, 0.0, self.length)

    def speed(self, t: FloatArray) -> FloatArray:
        return np.where(self._moving(t), self.value, 0.0)

    def acceleration(self, t: FloatArray) -> FloatArray:
        return np.zeros(np.shape(t))

    def time_to(self, s: float) -> float:
        return s / self.value if s <= self.length else math.inf


class CurvePath(ReferencePath):
    """A :class:`Curve` timed by a :class:`SpeedProfile`: ``p_r(t) = p(s(t))``,
    ``pdot_r = sdot tangent``, ``pddot_r = sddot tangent + kappa sdot^2 normal``; the reference
    heading is the tangent's, also where the path stands, and ``w_r = kappa v_r``."""

    def __init__(self, curve: Curve, timing: SpeedProfile) -> None:
        self.curve = curve
        self.timing = timing

    @property
    def duration(self) -> float:
        return self.timing.duration

    @property
    def lap_time(self) -> float | None:
        if not math.isfinite(self.curve.length):
            return None
        return self.timing.time_to(self.curve.length)

    def position(self, t: ArrayLike) -> FloatArray:
        return self.curve.point(self.timing.arc_length(np.asarray(t, dtype=float)))

    def _frame(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t, dtype=float)
        s = self.timing.arc_length(t)
        heading = self.curve.heading(s)
        tangent = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        return s, heading, tangent, self.timing.speed(t)

    def velocity(self, t: ArrayLike) -> FloatArray:
        _, _, tangent, speed = self._frame(t)
        return speed[..., None] * tangent

    def acceleration(self, t: ArrayLike) -> FloatArray:
        s, _, tangent, speed = self._frame(t)
        normal = np.stack([-tangent[..., 1], tangent[..., 0]], axis=-1)
        along = self.timing.acceleration(np.asarray(t, dtype=float))
        across = self.curve.curvature(s) * speed**2
        return along[..., None] * tangent + across[..., None] * normal

    def pose(self, t: ArrayLike) -> FloatArray:
        s, heading, _, _ = self._frame(t)
        return np.concatenate([self.curve.point(s), heading[..., None]], axis=-1)

    def speeds(self, t: ArrayLike) -> FloatArray:
        s, _, _, speed = self._frame(t)
        return np.stack([speed, self.curve.curvature(s) * speed], axis=-1)


class Line(CurvePath):
    """A straight line from ``start`` at ``speed`` [m/s] along ``heading`` [rad]."""

    def __init__(self, start: tuple[float, float], speed: float, heading: float) -> None:
        super().__init__(StraightCurve(start, heading), ConstantSpeed(speed))


class Waypoints(CurvePath):
    """The :class:`SplineCurve` through ``points`` run at constant ``speed`` [m/s]: an open
    one stands at its last point from its end on, a ``closed`` one runs round and round."""

    def __init__(
        self,
        points: ArrayLike,
        speed: float,
        closed: bool = False,
        tension: float = 5.0,
        where: str = "path.points",
    ) -> None:
        curve = SplineCurve(points, closed, tension, where)
        super().__init__(curve, ConstantSpeed(speed, math.inf if closed else curve.length))


class Polyline(CurvePath):
    """The :class:`LineArcCurve` of ``points`` with ``corner_radius`` [m], run at constant
    ``speed`` [m/s]: an open one stands at its last point from its end on, a ``closed`` one
    runs round and round."""

    def __init__(
        self,
        points: ArrayLike,
        speed: float,
        corner_radius: float,
        closed: bool = False,
        where: str = "path.points",
    ) -> None:
        curve = LineArcCurve(points, corner_radius, closed, where)
        super().__init__(curve, ConstantSpeed(speed, math.inf if closed else curve.length))


def read_points(path: Path) -> FloatArray:
    """The points of a CSV file: columns ``x, y`` [m], a header row allowed."""
    return read_columns(path, "path.file", ("x", "y"), min_rows=2)


def path_from_config(config: Config) -> ReferencePath:
    """The reference path of ``[path]`` (a line starts at ``sim.start``): in its own timing,
    or with ``path.timing = "traction"`` its geometry re-timed by the robot's limits and the
    floor's grip (:mod:`mactrack.traction`)."""
    if config.path.timing == "traction":
        from mactrack.traction import traction_path

        return traction_path(config)
    return own_path_from_config(config)


def own_path_from_config(config: Config) -> ReferencePath:
    """The reference path of ``[path]`` in its own timing (``path.timing = "own"``)."""
    path = config.path
    if path.kind == "figure8":
        return Figure8(path.size, path.period)
    if path.kind == "circle":
        return Circle(path.size, path.period)
    if path.kind == "line":
        return Line(config.sim.start, path.speed, math.radians(path.heading_deg))
    if path.file is not None:
        points: ArrayLike = read_points(path.file)
        where = f"path.file {path.file}"
    elif path.points:
        points, where = path.points, "path.points"
    else:
        raise ConfigError(f"path.kind = {path.kind!r} needs points or file")
    if path.kind == "waypoints":
        return Waypoints(points, path.speed, path.closed, path.tension, where)
    return Polyline(points, path.speed, path.corner_radius, path.closed, where)
