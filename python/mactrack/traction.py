"""Traction-aware timing: the fastest speed profile along a path's geometry that the robot's
limits and the grip of the floor allow (``[path] timing = "traction"``).

A curve of signed curvature ``kappa(s)`` [1/m] run at speed ``v(s)`` [m/s] with tangential
acceleration ``a_t = dv/dt = v dv/ds`` [m/s^2] turns at ``w = v kappa`` [rad/s] and asks the
tyres for the normal acceleration ``a_n = v^2 kappa``. The profile keeps, everywhere,

- ``v <= cap(s)``: the path's own speed there (``path.speed``; the figure-eight's and the
  circle's own timing, so ``period`` is the fastest lap asked for), and ``v <= v_max``;
- ``|w| = v |kappa| <= w_max`` and both wheels ``|v +- w l / 2| / r <= wheel_speed_max``;
- the friction ellipse ``sqrt(a_t^2 + a_n^2) <= grip = grip_share mu g``, with ``mu`` the
  floor's ``[robot] friction`` (:data:`DEFAULT_FRICTION` when it is not given);
- ``|a_t| <= accel_max`` and ``|dw/dt| = |a_t kappa + v^2 dkappa/ds| <= angular_accel_max``
  when the robot has them. Where the curvature jumps by ``dkappa`` (where a polyline's line
  meets its arc) ``w`` jumps by ``v |dkappa|``; a robot commanded once per period ``T`` takes
  that as the yaw acceleration ``v |dkappa| / T``, so the profile runs a jump at
  ``v <= angular_accel_max T / |dkappa|``, held for one period on either side.

The profile is the forward/backward pass of racing-line planners (e.g. Velenis and Tsiotras,
2008; Lipp and Boyd, 2014) on a grid of arc length: the pointwise speed limit from the first
three lines, then, from each grid node to the next, the largest speed the acceleration limits
let the robot reach (forward) and, from the end, the largest speed from which it can still
brake in time (backward); the profile is the smaller of the two. Between nodes the tangential
acceleration is constant (``v^2`` linear in ``s``), so the time of a step is exactly
``2 ds / (v_i + v_(i+1))`` and ``s(t)``, ``v(t)``, ``a_t(t)`` follow in closed form. An open
path starts and ends at rest; a closed one is periodic, the same on every lap. The grid's
steps are :data:`STEP_M` long, split where the curvature changes fast, and each step takes the
largest curvature and the curvature rates of :data:`SUBSAMPLES` points along it. With a yaw
acceleration limit a step is no faster than a speed at which some tangential acceleration
keeps both the friction ellipse and the yaw limit (the pointwise limit), and the passes keep
``a_t`` inside the interval the yaw limit leaves. What the discretisation still leaves over an
acceleration limit is removed by lowering the speed there and passing again (at most
:data:`MAX_REPAIRS` times); the profile leaves :data:`MARGIN` of room on those limits.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mactrack.config import Config
from mactrack.errors import ConfigError
from mactrack.paths import (
    Circle,
    ConstantSpeed,
    Curve,
    CurvePath,
    Figure8,
    LineArcCurve,
    ReferencePath,
    SpeedProfile,
    hermite_table,
)

FloatArray = NDArray[np.float64]

#: Gravity [m/s^2].
GRAVITY_M_S2 = 9.81
#: The friction coefficient assumed when ``[robot] friction`` is not given: a dusty or smooth
#: indoor floor under rubber tyres (dry concrete gives 0.6-0.8), so a robot that was not told
#: its floor slows down rather than slides.
DEFAULT_FRICTION = 0.3
#: The largest grid step along the curve [m].
STEP_M = 0.005
#: The fewest grid steps on a curve (or a lap).
MIN_STEPS = 400
#: The most grid steps on a curve (longer curves get coarser steps).
MAX_STEPS = 200_000
#: Room the profile leaves on the acceleration limits (grip, accel_max, angular_accel_max),
#: relative, for what happens between the grid nodes.
MARGIN = 1e-3
#: Passes of the repair step at most (see the module docs).
MAX_REPAIRS = 60
#: Points of each grid step (its ends included) where the curvature and its rate are taken.
SUBSAMPLES = 6
#: The relative change of the curvature over a grid step above which the step is split.
CURVATURE_CHANGE = 0.005
#: A step of the first grid is split into this many at most.
MAX_SPLIT = 64


@dataclass(frozen=True)
class TractionLimits:
    """What the profile keeps to; None: no such limit."""

    #: Largest speed ``|v|`` [m/s].
    v_max_m_s: float
    #: Largest turn rate ``|w|`` [rad/s].
    w_max_rad_s: float
    #: The combined acceleration of the friction ellipse, ``grip_share mu g`` [m/s^2].
    grip_m_s2: float
    #: Wheel radius ``r`` and axle length ``l`` [m].
    wheel_radius_m: float = 0.05
    axle_length_m: float = 0.30
    #: Largest wheel angular speed [rad/s].
    wheel_speed_max_rad_s: float | None = None
    #: Largest tangential acceleration ``|dv/dt|`` [m/s^2].
    accel_max_m_s2: float | None = None
    #: Largest yaw acceleration ``|dw/dt|`` [rad/s^2].
    angular_accel_max_rad_s2: float | None = None
    #: The sampling period the robot is commanded at [s] (for jumps of the curvature).
    period_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("v_max_m_s", "w_max_rad_s", "grip_m_s2", "period_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} = {value!r}: expected a finite number > 0")

    @classmethod
    def from_config(cls, config: Config) -> TractionLimits:
        """The limits of ``[robot]`` with the grip ``path.grip_share * friction * g`` (the
        friction :data:`DEFAULT_FRICTION` when ``robot.friction`` is not given)."""
        robot = config.robot
        friction = robot.friction if robot.friction is not None else DEFAULT_FRICTION
        return cls(
            v_max_m_s=robot.v_max,
            w_max_rad_s=robot.w_max,
            grip_m_s2=config.path.grip_share * friction * GRAVITY_M_S2,
            wheel_radius_m=robot.wheel_radius,
            axle_length_m=robot.axle_length,
            wheel_speed_max_rad_s=robot.wheel_speed_max,
            accel_max_m_s2=robot.accel_max,
            angular_accel_max_rad_s2=robot.angular_accel_max,
            period_s=config.controller.T,
        )


# --------------------------------------------------------------------------- the profile


class TractionSpeed(SpeedProfile):
    """A speed profile given at the arc lengths ``s`` [m] (increasing from 0) by the speeds
    ``v`` [m/s], with constant tangential acceleration between them.

    ``closed``: the profile repeats every ``s[-1]`` (a lap; ``v[0] == v[-1]``); else the path
    ends at ``s[-1]`` and stands there, or, with ``endless``, runs on at ``v[-1]``. Standing
    at ``s = 0`` before ``t = 0``.
    """

    def __init__(
        self, s: FloatArray, v: FloatArray, closed: bool = False, endless: bool = False
    ) -> None:
        self.s = np.asarray(s, dtype=float)
        self.v = np.asarray(v, dtype=float)
        self.closed = closed
        self.endless = endless and not closed
        ds = np.diff(self.s)
        if np.any(ds <= 0) or np.any(self.v < 0) or len(self.s) < 2:
            raise ValueError("expected increasing arc lengths and speeds >= 0")
        if np.any(self.v[:-1] + self.v[1:] <= 0):
            raise ValueError("the profile stands still between two nodes")
        #: Tangential acceleration of each step [m/s^2].
        self.a = (self.v[1:] ** 2 - self.v[:-1] ** 2) / (2.0 * ds)
        #: Time at each node [s].
        self.t = np.concatenate([[0.0], np.cumsum(2.0 * ds / (self.v[:-1] + self.v[1:]))])
        self.length = float(self.s[-1])

    @property
    def lap_time(self) -> float:
        """The time from ``s[0]`` to ``s[-1]`` [s]: a lap, or the whole path."""
        return float(self.t[-1])

    @property
    def duration(self) -> float:
        return math.inf if self.closed or self.endless else self.lap_time

    def time_to(self, s: float) -> float:
        """When the profile reaches arc length ``s`` [m] (laps counted on a closed one)."""
        laps = 0.0
        if self.closed:
            laps, s = divmod(s, self.length)
        elif s > self.length:
            return self.lap_time + (s - self.length) / self.v[-1] if self.endless else math.inf
        i = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.a) - 1))
        along = s - self.s[i]
        if abs(self.a[i]) < 1e-12:
            tau = along / self.v[i]
        else:
            tau = (math.sqrt(max(self.v[i] ** 2 + 2.0 * self.a[i] * along, 0.0)) - self.v[i]) / (
                self.a[i]
            )
        return float(laps * self.lap_time + self.t[i] + tau)

    def _state(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt`` and ``d^2 s / dt^2`` at the times ``t``."""
        t = np.asarray(t, dtype=float)
        before = t < 0.0
        time = np.maximum(t, 0.0)
        laps: FloatArray | float = 0.0
        beyond = np.zeros(np.shape(t), dtype=bool)
        if self.closed:
            laps, time = np.divmod(time, self.lap_time)
        else:
            beyond = time >= self.lap_time
            time = np.minimum(time, self.lap_time)
        i = np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, len(self.a) - 1)
        tau = time - self.t[i]
        s = self.s[i] + self.v[i] * tau + 0.5 * self.a[i] * tau**2
        speed = self.v[i] + self.a[i] * tau
        accel = self.a[i]
        if self.endless:
            s = np.where(beyond, self.length + self.v[-1] * (t - self.lap_time), s)
            speed = np.where(beyond, self.v[-1], speed)
            accel = np.where(beyond, 0.0, accel)
        elif not self.closed:
            s = np.where(beyond, self.length, s)
            speed = np.where(beyond, 0.0, speed)
            accel = np.where(beyond, 0.0, accel)
        s = s + laps * self.length
        return (
            np.where(before, 0.0, s),
            np.where(before, 0.0, speed),
            np.where(before, 0.0, accel),
        )

    def arc_length(self, t: FloatArray) -> FloatArray:
        return self._state(t)[0]

    def speed(self, t: FloatArray) -> FloatArray:
        return self._state(t)[1]

    def acceleration(self, t: FloatArray) -> FloatArray:
        return self._state(t)[2]


def traction_profile(
    curve: Curve,
    limits: TractionLimits,
    cap: float | FloatArray | None = None,
    cap_at: FloatArray | None = None,
) -> TractionSpeed:
    """The profile of the module docs along ``curve``.

    ``cap`` [m/s] is the path's own speed: one number, or its values at the arc lengths
    ``cap_at`` [m] (linear between them), or None for ``v_max`` alone.
    """
    closed = curve.closed
    endless = not math.isfinite(curve.length)
    if endless:
        # a curve without end: the profile up to where it runs at its top speed, then on
        top = min(_number_cap(cap), limits.v_max_m_s)
        slowest = min(
            x for x in (limits.grip_m_s2, limits.accel_max_m_s2) if x is not None and x > 0
        )
        length = top**2 / (2.0 * slowest * (1.0 - MARGIN)) + 1.0
    else:
        length = curve.length
    s = _grid(curve, length)
    h = np.diff(s)
    # the curvature and its rate at SUBSAMPLES points of each step, its ends included (so
    # both sides of a jump at a node count for the steps either side)
    at = s[:-1, None] + np.linspace(0.0, 1.0, SUBSAMPLES)[None, :] * h[:, None]
    kappa = curve.curvature(at.ravel()).reshape(at.shape)
    rate = _curvature_rate(curve, at, h)
    bend = np.max(np.abs(kappa), axis=1)  # the largest |kappa| of each step

    # the speed limit of each step, then of each node (the smaller of its two steps)
    own = _cap_values(cap, cap_at, s, closed, length)
    step_cap = np.minimum(own[:-1], own[1:])
    step_cap = np.minimum(step_cap, limits.v_max_m_s)
    with np.errstate(divide="ignore"):
        step_cap = np.minimum(step_cap, limits.w_max_rad_s / bend)
        if limits.wheel_speed_max_rad_s is not None:
            rim = limits.wheel_speed_max_rad_s * limits.wheel_radius_m
            step_cap = np.minimum(step_cap, rim / (1.0 + 0.5 * limits.axle_length_m * bend))
        grip = limits.grip_m_s2 * (1.0 - MARGIN)
        step_cap = np.minimum(step_cap, np.sqrt(grip / bend))
    if limits.angular_accel_max_rad_s2 is not None:
        step_cap = _yaw_caps(step_cap, bend, kappa, rate, limits)
    node_cap = np.minimum(
        np.concatenate([step_cap, [np.inf]]), np.concatenate([[np.inf], step_cap])
    )
    if closed:
        node_cap[0] = node_cap[-1] = min(node_cap[0], node_cap[-1])
    if limits.angular_accel_max_rad_s2 is not None:
        node_cap = np.minimum(node_cap, _jump_caps(curve, s, limits, closed))
    if not closed and not endless:
        node_cap[0] = node_cap[-1] = 0.0
    elif endless:
        node_cap[0] = 0.0

    v = node_cap.copy()
    for _ in range(MAX_REPAIRS):
        v = _passes(node_cap, h, bend, kappa, rate, limits, closed)
        excess = _excess(v, h, bend, kappa, rate, limits)
        if not np.any(excess > 1.0 + 1e-12):
            break
        # lower the speed of the steps over a limit: accelerations go with v^2
        over = np.flatnonzero(excess > 1.0 + 1e-12)
        lowered = np.maximum(v[over], v[over + 1]) / np.sqrt(excess[over]) * (1.0 - MARGIN)
        node_cap[over] = np.minimum(node_cap[over], lowered)
        node_cap[over + 1] = np.minimum(node_cap[over + 1], lowered)
        if closed:
            node_cap[0] = node_cap[-1] = min(node_cap[0], node_cap[-1])
    return TractionSpeed(s, v, closed=closed, endless=endless)


def _grid(curve: Curve, length: float) -> FloatArray:
    """The nodes of the profile on ``[0, length]``: steps of at most :data:`STEP_M` (at least
    :data:`MIN_STEPS` of them), each split further where the curvature changes by more than
    :data:`CURVATURE_CHANGE` of itself within it (plus 0.2 1/m, so nearly straight stretches
    keep their steps), so that a step's largest curvature is its curvature."""
    steps = int(min(max(math.ceil(length / STEP_M), MIN_STEPS), MAX_STEPS))
    s = np.linspace(0.0, length, steps + 1)
    h = np.diff(s)
    at = s[:-1, None] + np.linspace(0.0, 1.0, SUBSAMPLES)[None, :] * h[:, None]
    kappa = curve.curvature(at.ravel()).reshape(at.shape)
    change = np.max(kappa, axis=1) - np.min(kappa, axis=1)
    scale = CURVATURE_CHANGE * (np.max(np.abs(kappa), axis=1) + 0.2)
    parts = np.clip(np.ceil(change / scale), 1, MAX_SPLIT).astype(int)
    if isinstance(curve, LineArcCurve) or np.all(parts == 1):
        return s  # lines and arcs: constant curvature between the jumps
    budget = MAX_STEPS / max(int(np.sum(parts)), 1)
    if budget < 1.0:
        parts = np.maximum(1, np.floor(parts * budget)).astype(int)
    pieces = [s[i] + h[i] * np.arange(parts[i]) / parts[i] for i in range(len(h))]
    return np.concatenate([*pieces, s[-1:]])


def _number_cap(cap: float | FloatArray | None) -> float:
    if cap is None:
        return math.inf
    return float(np.max(cap))


def _cap_values(
    cap: float | FloatArray | None,
    cap_at: FloatArray | None,
    s: FloatArray,
    closed: bool,
    length: float,
) -> FloatArray:
    """The path's own speed at the nodes ``s``."""
    if cap is None:
        return np.full(len(s), np.inf)
    if cap_at is None:
        return np.full(len(s), float(np.max(cap)))
    values = np.asarray(cap, dtype=float)
    at = np.asarray(cap_at, dtype=float)
    if closed:
        return np.interp(s, at, values, period=length)
    return np.interp(s, at, values)


def _curvature_rate(curve: Curve, at: FloatArray, h: FloatArray) -> FloatArray:
    """``dkappa/ds`` at the arc lengths ``at``: zero on lines and arcs (their jumps are
    :func:`_jump_caps`'), else by central differences of ``kappa`` over a tenth of a step."""
    if isinstance(curve, LineArcCurve):
        return np.zeros(at.shape)
    lo, hi = at - 0.05 * h[:, None], at + 0.05 * h[:, None]
    if not curve.closed:
        lo, hi = np.maximum(lo, 0.0), np.minimum(hi, curve.length)
    rate = (curve.curvature(hi.ravel()) - curve.curvature(lo.ravel())) / (hi - lo).ravel()
    return np.asarray(rate, dtype=float).reshape(at.shape)


def _jump_caps(curve: Curve, s: FloatArray, limits: TractionLimits, closed: bool) -> FloatArray:
    """``v <= angular_accel_max T / |dkappa|`` for one period either side of each jump of the
    curvature (a line meeting an arc); infinite elsewhere."""
    caps = np.full(len(s), np.inf)
    if not isinstance(curve, LineArcCurve):
        return caps
    assert limits.angular_accel_max_rad_s2 is not None
    offsets = curve._offset
    pieces = curve._curvature
    starts = list(range(len(offsets))) if closed else list(range(1, len(offsets)))
    period = limits.period_s
    for j in starts:
        jump = abs(float(pieces[j] - pieces[j - 1]))
        if jump < 1e-12:
            continue
        speed = limits.angular_accel_max_rad_s2 * (1.0 - MARGIN) * period / jump
        at = float(offsets[j])
        reach = speed * period * 1.05 + 2.0 * float(np.max(np.diff(s)))
        near = np.abs(s - at) <= reach
        if closed:
            near |= np.abs(s - at - curve.length) <= reach
            near |= np.abs(s - at + curve.length) <= reach
        caps[near] = np.minimum(caps[near], speed)
    return caps


def _yaw_caps(
    step_cap: FloatArray,
    bend: FloatArray,
    kappa: FloatArray,
    rate: FloatArray,
    limits: TractionLimits,
) -> FloatArray:
    """The largest speed of each step (up to ``step_cap``) at which some tangential
    acceleration keeps both the friction ellipse (and ``accel_max``) and
    ``|a kappa + v^2 dkappa/ds| <= angular_accel_max`` at each of the step's points, by
    bisection (a faster step has less grip to spare and a larger ``v^2 dkappa/ds``)."""
    assert limits.angular_accel_max_rad_s2 is not None
    yaw = limits.angular_accel_max_rad_s2 * (1.0 - MARGIN)
    grip = limits.grip_m_s2 * (1.0 - MARGIN)
    curved = np.abs(kappa) >= 1e-9
    safe_kappa = np.where(curved, kappa, 1.0)

    def feasible(v: FloatArray) -> NDArray[np.bool_]:
        v2 = (v * v)[:, None]
        most = np.sqrt(np.maximum(grip**2 - (v * v * bend) ** 2, 0.0))
        if limits.accel_max_m_s2 is not None:
            most = np.minimum(most, limits.accel_max_m_s2 * (1.0 - MARGIN))
        first = (-yaw - v2 * rate) / safe_kappa
        second = (yaw - v2 * rate) / safe_kappa
        lowest = np.where(curved, np.minimum(first, second), -np.inf)
        highest = np.where(curved, np.maximum(first, second), np.inf)
        straight_ok = np.all(~curved | True, axis=1) & np.all(
            curved | (v2 * np.abs(rate) <= yaw), axis=1
        )
        low = np.maximum(np.max(lowest, axis=1), -most)
        high = np.minimum(np.min(highest, axis=1), most)
        return np.asarray(straight_ok & (low <= high))

    top = np.where(np.isfinite(step_cap), step_cap, limits.v_max_m_s)
    ok = feasible(top)
    low = np.zeros_like(top)
    high = top.copy()
    for _ in range(50):
        middle = 0.5 * (low + high)
        good = feasible(middle)
        low = np.where(good, middle, low)
        high = np.where(good, high, middle)
    return np.asarray(np.where(ok, step_cap, low), dtype=float)


def _accel_bounds(
    slow: float,
    fast: float,
    bend: float,
    yaw_terms: tuple[list[float], list[float]] | None,
    limits: TractionLimits,
) -> tuple[float, float]:
    """The tangential accelerations ``(lowest, highest)`` [m/s^2] a step allows when its speed
    stays within ``[slow, fast]`` [m/s]: the friction ellipse at ``fast`` on the step's largest
    curvature ``bend``, ``accel_max``, and, with ``yaw_terms`` (:func:`_yaw_terms`),
    ``|a kappa + v^2 dkappa/ds| <= angular_accel_max`` at each of the step's points (linear in
    ``v^2``: both ends of the speeds suffice)."""
    grip = limits.grip_m_s2 * (1.0 - MARGIN)
    room = grip * grip - (fast * fast * bend) ** 2
    most = math.sqrt(room) if room > 0 else 0.0
    if limits.accel_max_m_s2 is not None:
        most = min(most, limits.accel_max_m_s2 * (1.0 - MARGIN))
    lowest, highest = -most, most
    if yaw_terms is not None:
        # a kappa + v^2 rate in [-yaw, yaw]: a in [-p - v^2 q, p - v^2 q], p = yaw / |kappa|,
        # q = rate / kappa
        reach, shift = yaw_terms
        for x in (slow * slow, fast * fast):
            for p_j, q_j in zip(reach, shift, strict=True):
                centre = -x * q_j
                if centre - p_j > lowest:
                    lowest = centre - p_j
                if centre + p_j < highest:
                    highest = centre + p_j
    return lowest, highest


def _yaw_terms(
    kappa: FloatArray, rate: FloatArray, limits: TractionLimits
) -> list[tuple[list[float], list[float]] | None]:
    """For each step, ``(yaw / |kappa|, rate / kappa)`` at its curved points (see
    :func:`_accel_bounds`), or None without a yaw-acceleration limit."""
    if limits.angular_accel_max_rad_s2 is None:
        return [None] * len(kappa)
    yaw = limits.angular_accel_max_rad_s2 * (1.0 - MARGIN)
    terms: list[tuple[list[float], list[float]] | None] = []
    for k_row, r_row in zip(kappa.tolist(), rate.tolist(), strict=True):
        curved = [(k, r) for k, r in zip(k_row, r_row, strict=True) if abs(k) >= 1e-9]
        terms.append(([yaw / abs(k) for k, _ in curved], [r / k for k, r in curved]))
    return terms


def _passes(
    cap: FloatArray,
    h: FloatArray,
    bend: FloatArray,
    kappa: FloatArray,
    rate: FloatArray,
    limits: TractionLimits,
    closed: bool,
) -> FloatArray:
    """The forward and the backward pass of the module docs under the node speeds ``cap``."""
    n = len(cap)
    order = np.arange(n)
    if closed:
        # start both passes where the limit is lowest: the profile is there at its limit
        start = int(np.argmin(cap[:-1]))
        order = np.concatenate([np.arange(start, n - 1), np.arange(0, start + 1)])
    # the step from order[i] to order[i + 1] (node n - 1 is node 0 on a closed curve)
    step_of = np.minimum(order[:-1], order[1:])
    step_of = np.where(np.abs(np.diff(order)) == 1, step_of, n - 2).tolist()
    c = cap[order].tolist()
    steps = h.tolist()
    bends = bend.tolist()
    terms = _yaw_terms(kappa, rate, limits)
    forward = list(c)
    for i in range(len(order) - 1):
        j = step_of[i]
        v0 = forward[i]
        most = _accel_bounds(v0, v0, bends[j], terms[j], limits)[1]
        v1 = min(c[i + 1], math.sqrt(max(v0 * v0 + 2.0 * most * steps[j], 0.0)))
        # the speeds within the step: take their bounds too
        slow, fast = min(v0, v1), max(v0, v1)
        most = min(most, _accel_bounds(slow, fast, bends[j], terms[j], limits)[1])
        v1 = min(v1, math.sqrt(max(v0 * v0 + 2.0 * most * steps[j], 0.0)))
        forward[i + 1] = v1
    backward = list(forward)
    for i in range(len(order) - 2, -1, -1):
        j = step_of[i]
        v1 = backward[i + 1]
        least = _accel_bounds(v1, v1, bends[j], terms[j], limits)[0]
        v0 = min(backward[i], math.sqrt(max(v1 * v1 - 2.0 * least * steps[j], 0.0)))
        slow, fast = min(v0, v1), max(v0, v1)
        least = max(least, _accel_bounds(slow, fast, bends[j], terms[j], limits)[0])
        v0 = min(v0, math.sqrt(max(v1 * v1 - 2.0 * least * steps[j], 0.0)))
        backward[i] = v0
    v = np.empty(n)
    v[order] = backward
    if closed:
        v[-1] = v[0]  # node n - 1 is node 0 (not in the order)
    return v


def _excess(
    v: FloatArray,
    h: FloatArray,
    bend: FloatArray,
    kappa: FloatArray,
    rate: FloatArray,
    limits: TractionLimits,
) -> FloatArray:
    """For each step, its largest demand over its limit among the acceleration limits
    (1: at a limit): the friction ellipse at the step's top speed, ``accel_max``, and the yaw
    acceleration at its points and both its end speeds."""
    a = (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * h)
    top = np.maximum(v[1:], v[:-1])
    excess = np.hypot(a, top**2 * bend) / limits.grip_m_s2
    if limits.accel_max_m_s2 is not None:
        excess = np.maximum(excess, np.abs(a) / limits.accel_max_m_s2)
    yaw = limits.angular_accel_max_rad_s2
    if yaw is not None:
        for speed in (v[:-1], v[1:]):
            demand = np.abs(a[:, None] * kappa + (speed**2)[:, None] * rate)
            excess = np.maximum(excess, np.max(demand, axis=1) / yaw)
    return np.asarray(excess, dtype=float)


# --------------------------------------------------------------------------- timed paths


class TimedCurve(Curve):
    """The geometry of a path that is timed on its own (the figure-eight, the circle): one lap
    of ``path`` over ``lap_s`` [s] reparameterized by its arc length, a closed curve.

    Arc length is tabulated densely over the lap (Simpson's rule) and inverted by cubic
    Hermite interpolation (``dt/ds = 1 / |pdot|`` at the nodes); :meth:`own_speed` is the
    path's own speed ``|pdot|`` at each arc length.
    """

    def __init__(self, path: ReferencePath, lap_s: float, samples: int = 20_000) -> None:
        self.path = path
        self.closed = True
        t = np.linspace(0.0, lap_s, samples + 1)
        speed = np.linalg.norm(path.velocity(t), axis=-1)
        middle = np.linalg.norm(path.velocity(0.5 * (t[1:] + t[:-1])), axis=-1)
        if np.any(speed <= 1e-9) or np.any(middle <= 1e-9):
            raise ConfigError("the path stands still on its lap: it has no geometry to re-time")
        arc = np.concatenate(
            [[0.0], np.cumsum((speed[:-1] + 4.0 * middle + speed[1:]) * np.diff(t) / 6.0)]
        )
        self._t, self._s, self._dt_ds = t, arc, 1.0 / speed
        self.length = float(arc[-1])
        self.lap_s = lap_s

    def time_of(self, s: FloatArray) -> FloatArray:
        """The path's own time at arc length ``s`` [s]."""
        s = np.mod(np.asarray(s, dtype=float), self.length)
        return hermite_table(self._s, self._t, self._dt_ds, s)

    def point(self, s: FloatArray) -> FloatArray:
        return self.path.position(self.time_of(s))

    def heading(self, s: FloatArray) -> FloatArray:
        d = self.path.velocity(self.time_of(s))
        return np.arctan2(d[..., 1], d[..., 0])

    def curvature(self, s: FloatArray) -> FloatArray:
        t = self.time_of(s)
        d1, d2 = self.path.velocity(t), self.path.acceleration(t)
        cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        return cross / np.linalg.norm(d1, axis=-1) ** 3

    def own_speed(self, s: FloatArray) -> FloatArray:
        """``|pdot|`` of the path's own timing at arc length ``s`` [m/s]."""
        return np.linalg.norm(self.path.velocity(self.time_of(s)), axis=-1)


def retime(path: ReferencePath, config: Config) -> CurvePath:
    """``path`` on its geometry, timed by :func:`traction_profile` with the limits of
    ``config`` (:meth:`TractionLimits.from_config`) and the path's own speed as the cap."""
    limits = TractionLimits.from_config(config)
    if isinstance(path, CurvePath):
        timing = path.timing
        if not isinstance(timing, ConstantSpeed):
            raise ConfigError("path.timing = 'traction' re-times paths of constant speed only")
        return CurvePath(path.curve, traction_profile(path.curve, limits, timing.value))
    if isinstance(path, Figure8 | Circle):
        curve = TimedCurve(path, 2.0 * math.pi / path.rate)
        at = np.linspace(0.0, curve.length, 4001)
        return CurvePath(curve, traction_profile(curve, limits, curve.own_speed(at), at))
    raise ConfigError(f"path.timing = 'traction' cannot re-time a {type(path).__name__}")


@functools.lru_cache(maxsize=16)
def traction_path(config: Config) -> CurvePath:
    """:func:`retime` of the path of ``config`` in its own timing, remembered for the last
    configurations (every part of a run asks for its path)."""
    from mactrack.paths import own_path_from_config

    return retime(own_path_from_config(config), config)
