"""The wheels' steady speed error, learned from the odometry and taken off the command
(rust/wheel_bias.rs, docs/ESTIMATOR.md "What the law gets"), through the Python API."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mactrack

T = 0.1
#: A 1 m circle at 0.35 m/s.
SPEED_M_S, TURN_RAD_S = 0.35, 0.35


def _circle(k: int) -> np.ndarray:
    angle = TURN_RAD_S * k * T
    return np.array([math.sin(angle), 1.0 - math.cos(angle), angle])


def _offset_from_the_circle_m(controller: mactrack.MacController, turn_gain: float) -> float:
    """The largest distance of H from the circle over the last 30 s of 60 s, on a robot whose
    wheels turn ``turn_gain`` times the commanded rate; the encoders report what they did."""
    pose, odometry, worst = _circle(0), None, 0.0
    for k in range(600):
        command = controller.step(pose, _circle(k), _circle(k + 1), odometry=odometry)
        delivered = [command[0], turn_gain * command[1]]
        pose = np.asarray(mactrack.plant_step(pose, delivered, [0.0] * 41, T))
        odometry = delivered
        if k >= 300:
            worst = max(worst, abs(math.hypot(pose[0], pose[1] - 1.0) - 1.0))
    return worst


def test_wheels_that_turn_more_than_commanded_are_corrected_for():
    settings = {"T": T, "position_noise": 1e-4, "heading_noise_deg": 0.01}
    learned = _offset_from_the_circle_m(mactrack.MacController(**settings), 1.05)
    not_learned = _offset_from_the_circle_m(
        mactrack.MacController(**settings, wheel_bias_time_constant=0.0), 1.05
    )
    assert not_learned > 2e-4
    assert learned < 0.2 * not_learned


def test_wheels_that_do_as_commanded_change_nothing():
    settings = {"T": T, "position_noise": 1e-4, "heading_noise_deg": 0.01}
    learned = _offset_from_the_circle_m(mactrack.MacController(**settings), 1.0)
    not_learned = _offset_from_the_circle_m(
        mactrack.MacController(**settings, wheel_bias_time_constant=0.0), 1.0
    )
    assert learned == not_learned


def test_a_time_constant_below_the_period_is_refused_by_name():
    with pytest.raises(ValueError, match="wheel_bias_time_constant"):
        mactrack.MacController(T=T, wheel_bias_time_constant=0.05)
