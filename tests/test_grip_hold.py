"""The estimate held back at the grip (rust/grip_hold.rs, docs/ESTIMATOR.md "What the law
gets"): while half the commands of the last second are at an input limit, or ask a
centripetal load |v w| above half the grip, the law gets no skid and the measured pose, for
`grip_hold_time` after the last such command; the estimator itself goes on."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mactrack

T = 0.1
SKID_M_S = 0.05


def _robot_step(pose: np.ndarray, command) -> np.ndarray:
    """One period of the plant of eq. 6 under a constant skid."""
    return np.asarray(mactrack.plant_step(pose, command, [SKID_M_S] * 41, T))


def _drive(controller, far_from: int, far_until: int, steps: int, **reference):
    """Drives the robot along the x axis at 0.3 m/s; from call ``far_from`` to ``far_until``
    the reference is 2 m ahead (the command sits at v_max). Yields each call's index, the
    estimate and the skid the law got."""
    pose = np.array([0.0, 0.0, 0.0])
    for k in range(steps):
        ahead = 2.0 if far_from <= k < far_until else 0.0
        now = np.array([0.3 * k * T + ahead, 0.0, 0.0])
        following = now + np.array([0.3 * T, 0.0, 0.0])
        command = controller.step(pose, now, following)
        yield k, command, controller.last_estimate, controller.last_skid
        pose = _robot_step(pose, command)


def _at_grip(command, friction: float = 0.3) -> bool:
    """On a limit of the default polygon (v_max 1 m/s, w_max 3 rad/s) or a centripetal load
    above half the grip mu g 0.75."""
    v, w = command
    on_limit = abs(v) >= 1.0 - 1e-9 or abs(w) >= 3.0 - 1e-9
    return on_limit or abs(v * w) > 0.5 * friction * 9.81 * 0.75


def _held_calls(at_grip: list[bool], hold_periods: int, window: int = 10) -> list[int]:
    """The calls the rule holds: those within ``hold_periods`` after a command at the grip
    while half the window's commands were."""
    held = []
    for k in range(len(at_grip)):
        triggers = [
            j
            for j in range(max(0, k - hold_periods), k)
            if at_grip[j] and 2 * sum(at_grip[max(0, j - window + 1) : j + 1]) >= window
        ]
        if triggers:
            held.append(k)
    return held


@pytest.mark.parametrize("hold_s", [2.0, 4.0])
def test_commands_at_a_limit_hold_the_skid_back_for_the_hold_time(hold_s):
    controller = mactrack.MacController(T=T, skid="estimate", grip_hold_time=hold_s)
    far_from, far_until = 150, 170
    at_grip, held = [], []
    for k, command, estimate, skid in _drive(controller, far_from, far_until, 300):
        at_grip.append(_at_grip(command))
        weighted = estimate["eta"] * estimate["skid_weight"]
        if k >= 100:
            assert abs(weighted) > 0.5 * SKID_M_S, "found by then, and the estimator goes on"
        if skid == (0.0, 0.0) and weighted != 0.0:
            held.append(k)
        else:
            assert skid[0] == pytest.approx(weighted, rel=1e-12)
    assert not any(at_grip[:far_from]) and all(at_grip[far_from + 1 : far_until])
    assert held == _held_calls(at_grip, round(hold_s / T))
    assert held[0] == far_from + 5 and held[-1] < 300 - 1


def test_a_hold_time_of_zero_never_holds():
    controller = mactrack.MacController(T=T, skid="estimate", grip_hold_time=0.0)
    for _, _, estimate, skid in _drive(controller, 150, 170, 200):
        assert skid[0] == pytest.approx(estimate["eta"] * estimate["skid_weight"], rel=1e-12)


@pytest.mark.parametrize("friction", [0.1, 1.0])
def test_a_centripetal_load_above_half_the_grip_holds(friction):
    """A circle of 0.5 m at 0.5 m/s asks v w = 0.5 m/s^2, within the input limits: above half
    the grip on friction 0.1 (0.37 m/s^2), so held there, and far below on friction 1."""
    controller = mactrack.MacController(T=T, skid="estimate", friction=friction)
    radius, speed = 0.5, 0.5
    pose = np.array([0.0, -radius, 0.0])
    loads, held, used = [], [], []
    for k in range(300):
        angles = [speed * j * T / radius for j in (k, k + 1)]
        now, following = (
            np.array([radius * math.sin(a), -radius * math.cos(a), a]) for a in angles
        )
        command = controller.step(pose, now, following)
        estimate, skid = controller.last_estimate, controller.last_skid
        if k >= 100:
            loads.append(abs(command[0] * command[1]))
            held.append(skid == (0.0, 0.0) and estimate["eta"] * estimate["skid_weight"] != 0.0)
            used.append(abs(skid[0]) > 0.5 * SKID_M_S)
        pose = _robot_step(pose, command)
    assert min(loads) > 0.45 and max(loads) < 0.55
    assert all(held) if friction == 0.1 else all(used)


def test_grip_hold_time_is_checked():
    with pytest.raises(ValueError, match="grip_hold_time"):
        mactrack.MacController(T=T, skid="estimate", grip_hold_time=-1.0)
