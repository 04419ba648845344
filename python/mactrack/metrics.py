"""The metrics of docs/scenarios.md, computed from a run's time series.

Errors are measured on the true pose of the axle midpoint H against the reference at the same
sample times: position error ``e_k = |p_H(kT) - p_r(kT)|`` (seed Fig. 4), heading error
``wrap(theta - theta_r)``, cross-track error the lateral part of the position error in the
reference's frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mactrack.kinematics import wheel_speeds

FloatArray = NDArray[np.float64]
#: The metrics of one run: the keys of :data:`METRIC_KEYS`.
Metrics = dict[str, Any]

#: Every key of ``metrics.json``, in the order of docs/scenarios.md.
METRIC_KEYS = (
    "rms_pos",
    "max_pos",
    "rms_pos_settled",
    "max_pos_settled",
    "p95_pos_settled",
    "rms_heading_settled",
    "rms_cross_track_settled",
    "lap_time",
    "control_effort",
    "rms_dw",
    "saturated_fraction",
    "solver_failures",
    "step_time_us",
)


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Angles wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)


def tracking_errors(state: FloatArray, reference: FloatArray) -> dict[str, FloatArray]:
    """Per-sample errors of the true pose against the reference: ``position`` [m],
    ``heading`` [rad], ``cross_track`` [m] (positive to the left of the reference)."""
    dx = state[:, 0] - reference[:, 0]
    dy = state[:, 1] - reference[:, 1]
    theta_r = reference[:, 2]
    return {
        "position": np.hypot(dx, dy),
        "heading": wrap_angle(state[:, 2] - theta_r),
        "cross_track": -np.sin(theta_r) * dx + np.cos(theta_r) * dy,
    }


def compute_metrics(
    t: FloatArray,
    state: FloatArray,
    reference: FloatArray,
    control: FloatArray,
    status: NDArray[np.str_],
    step_time_us: FloatArray,
    *,
    period: float,
    settle_time: float,
    v_max: float,
    w_max: float,
    wheel_limit: tuple[float, float, float] | None = None,
    lap_time: float | None = None,
) -> Metrics:
    """The metrics of one run.

    ``t``, ``state`` and ``reference`` hold the samples ``k = 0 .. N``; ``control``,
    ``status`` and ``step_time_us`` the ``N`` commands. ``wheel_limit`` is
    ``(wheel_radius, axle_length, wheel_speed_max)`` when the robot has one. ``lap_time``
    [s] is the reference's (:attr:`mactrack.paths.ReferencePath.lap_time`), reported as is.
    """
    errors = tracking_errors(state, reference)
    settled = t >= settle_time
    position = errors["position"]
    v, w = control[:, 0], control[:, 1]
    tolerance = 1e-9
    saturated = (np.abs(v) >= v_max - tolerance) | (np.abs(w) >= w_max - tolerance)
    if wheel_limit is not None:
        radius, axle, wheel_max = wheel_limit
        wheels = np.abs(np.stack(wheel_speeds(v, w, radius, axle)))
        saturated |= np.any(wheels >= wheel_max - tolerance, axis=0)
    dw = np.diff(w) / period
    return {
        "rms_pos": _rms(position),
        "max_pos": float(np.max(position)),
        "rms_pos_settled": _rms(position[settled]),
        "max_pos_settled": float(np.max(position[settled])),
        "p95_pos_settled": float(np.percentile(position[settled], 95)),
        "rms_heading_settled": _rms(errors["heading"][settled]),
        "rms_cross_track_settled": _rms(errors["cross_track"][settled]),
        "lap_time": lap_time,
        "control_effort": float(np.sum(v**2 + w**2) * period),
        "rms_dw": _rms(dw) if len(dw) else 0.0,
        "saturated_fraction": float(np.mean(saturated)),
        "solver_failures": int(np.sum(status != "converged")),
        "step_time_us": {
            "median": float(np.median(step_time_us)),
            "p99": float(np.percentile(step_time_us, 99)),
            "max": float(np.max(step_time_us)),
        },
    }


def _rms(values: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))
