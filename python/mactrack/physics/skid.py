"""The skid the physics produces, measured as the seed defines it.

``eta = xdot_H sin(theta) - ydot_H cos(theta)`` (seed eq. 5): the velocity of H along the
robot's right-hand side, zero when the nonholonomic constraint of eq. 1 holds, positive when H
slides to the robot's right.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def heading_from_quaternion(quaternion: ArrayLike) -> float:
    """The yaw [rad] of the unit quaternion ``[w, x, y, z]`` (MuJoCo's order): the angle of
    the body's x axis, projected on the floor, from the world's x axis, in (-pi, pi]."""
    w, x, y, z = (float(q) for q in np.asarray(quaternion, dtype=float))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def lateral_skid_velocity(velocity: ArrayLike, heading: ArrayLike) -> FloatArray:
    """Seed eq. 5 for the world velocity ``[xdot_H, ydot_H, ...]`` [m/s] of H at heading
    ``theta`` [rad]: ``xdot_H sin(theta) - ydot_H cos(theta)`` [m/s], vectorized over leading
    axes."""
    v = np.asarray(velocity, dtype=float)
    theta = np.asarray(heading, dtype=float)
    return np.asarray(v[..., 0] * np.sin(theta) - v[..., 1] * np.cos(theta), dtype=float)
