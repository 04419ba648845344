"""Traction-aware timing (``[path] timing = "traction"``): the profile keeps every limit,
checked from the definitions on the timed path's sampled positions (speed, curvature and
accelerations by finite differences), is the fastest such profile (some limit is reached
everywhere but at the switches between speeding up and braking), reaches v_max on a straight,
is feasible before a run, and is rejected with the key named when misconfigured."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from mactrack import ConfigError
from mactrack.config import config_from_dict
from mactrack.feasibility import check_feasibility
from mactrack.paths import (
    CurvePath,
    Figure8,
    LineArcCurve,
    SplineCurve,
    StraightCurve,
    path_from_config,
)
from mactrack.traction import (
    DEFAULT_FRICTION,
    GRAVITY_M_S2,
    TractionLimits,
    TractionSpeed,
    traction_profile,
)

#: Time step of the finite differences [s].
DT = 2e-3
#: Relative tolerance of a limit (the finite differences and the grid).
TOLERANCE = 0.01
#: A limit counts as reached within this share of it.
REACHED = 0.97


@dataclass(frozen=True)
class Demand:
    """What a timed path asks for at sample times, from its positions alone."""

    t: np.ndarray
    s: np.ndarray
    speed: np.ndarray
    turn_rate: np.ndarray
    along: np.ndarray
    combined: np.ndarray
    yaw_acceleration: np.ndarray


def demand(path: CurvePath, t_end: float, t_start: float = 0.0) -> Demand:
    """Speed, turn rate, tangential and combined acceleration and yaw acceleration by central
    differences of the positions ``p(t)`` (turn rate: ``pdot x pddot / |pdot|^2``)."""
    t = np.arange(t_start + 2 * DT, t_end - 2 * DT, DT)

    def p(times: np.ndarray) -> np.ndarray:
        return path.position(times)

    pdot = (p(t + DT) - p(t - DT)) / (2 * DT)
    pddot = (p(t + DT) - 2 * p(t) + p(t - DT)) / DT**2
    speed = np.linalg.norm(pdot, axis=1)
    cross = pdot[:, 0] * pddot[:, 1] - pdot[:, 1] * pddot[:, 0]
    turn = np.divide(cross, speed**2, out=np.zeros_like(cross), where=speed > 1e-6)
    ahead = np.linalg.norm((p(t + 2 * DT) - p(t)) / (2 * DT), axis=1)
    behind = np.linalg.norm((p(t) - p(t - 2 * DT)) / (2 * DT), axis=1)
    along = (ahead - behind) / (2 * DT)
    yaw = np.gradient(turn, DT)
    return Demand(
        t,
        path.timing.arc_length(t),
        speed,
        turn,
        along,
        np.linalg.norm(pddot, axis=1),
        yaw,
    )


def ratios(d: Demand, limits: TractionLimits, cap: float) -> dict[str, np.ndarray]:
    """Each demand over its limit, from the definitions of docs/physics.md."""
    out = {
        "cap": d.speed / cap,
        "v_max": d.speed / limits.v_max_m_s,
        "w_max": np.abs(d.turn_rate) / limits.w_max_rad_s,
        "grip": d.combined / limits.grip_m_s2,
    }
    if limits.wheel_speed_max_rad_s is not None:
        faster = d.speed + 0.5 * limits.axle_length_m * np.abs(d.turn_rate)
        out["wheel"] = faster / limits.wheel_radius_m / limits.wheel_speed_max_rad_s
    if limits.accel_max_m_s2 is not None:
        out["accel"] = np.abs(d.along) / limits.accel_max_m_s2
    if limits.angular_accel_max_rad_s2 is not None:
        out["yaw"] = np.abs(d.yaw_acceleration) / limits.angular_accel_max_rad_s2
    return out


def reals(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def curves(draw: st.DrawFn) -> SplineCurve:
    """A smooth curve through 3 to 6 random points in a 6 x 6 m square, open or closed."""
    count = draw(st.integers(3, 6))
    points = np.array(
        [[draw(reals(-3.0, 3.0)), draw(reals(-3.0, 3.0))] for _ in range(count)], dtype=float
    )
    steps = np.linalg.norm(np.diff(np.vstack([points, points[:1]]), axis=0), axis=1)
    if np.any(steps < 0.5):
        points = points + np.arange(count)[:, None] * np.array([0.6, 0.0])
    tension = draw(reals(0.0, 5.0))
    # a path a robot is given: no radius below 10 cm and no reversal (random points can make
    # a cusp, or a spline that runs back along a line, whose arc length has no inverse)
    with np.errstate(all="ignore"):
        curve = SplineCurve(points, closed=draw(st.booleans()), tension=tension)
        s = np.linspace(0.0, curve.length, 20_001)
        bend = np.abs(curve.curvature(s))
        turns = np.angle(np.exp(1j * np.diff(curve.heading(s))))
    assume(bool(np.all(np.isfinite(bend))) and np.max(bend) < 10.0)
    assume(np.max(np.abs(turns)) < 0.1)
    return curve


@st.composite
def robots(draw: st.DrawFn) -> TractionLimits:
    """Limits of a small robot: each optional limit present or not."""

    def maybe(lo: float, hi: float) -> float | None:
        return draw(st.none() | reals(lo, hi))

    return TractionLimits(
        v_max_m_s=draw(reals(0.3, 2.0)),
        w_max_rad_s=draw(reals(0.5, 4.0)),
        grip_m_s2=draw(reals(0.1, 3.0)),
        wheel_radius_m=0.05,
        axle_length_m=0.3,
        wheel_speed_max_rad_s=maybe(8.0, 40.0),
        accel_max_m_s2=maybe(0.1, 2.0),
        angular_accel_max_rad_s2=maybe(0.5, 6.0),
    )


def _lap(profile: TractionSpeed) -> float:
    return profile.lap_time


# --------------------------------------------------------------------------- the limits


@settings(max_examples=25)
@given(curves(), robots(), reals(0.2, 3.0))
def test_the_profile_keeps_every_limit_and_reaches_one_everywhere(
    curve: SplineCurve, limits: TractionLimits, cap: float
) -> None:
    path = CurvePath(curve, traction_profile(curve, limits, cap))
    lap = _lap(path.timing)
    assert math.isfinite(lap) and lap > 0
    d = demand(path, lap)
    measured = ratios(d, limits, cap)
    for name, ratio in measured.items():
        assert np.max(ratio) <= 1.0 + TOLERANCE, (name, float(np.max(ratio)))
    # the fastest: at every sample some limit is reached, but on short switches between
    # speeding up and braking (a grid step, smeared by the differences)
    reached = np.max(np.stack(list(measured.values())), axis=0) >= REACHED
    idle = _stretches(~reached)
    longest = max((d.s[stop - 1] - d.s[start] for start, stop in idle), default=0.0)
    assert longest < 0.05, longest


def _stretches(mask: np.ndarray) -> list[tuple[int, int]]:
    """The ``[start, stop)`` index ranges where ``mask`` holds."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


@settings(max_examples=15)
@given(curves(), robots())
def test_a_closed_profile_is_the_same_on_every_lap(
    curve: SplineCurve, limits: TractionLimits
) -> None:
    profile = traction_profile(curve, limits, 1.0)
    lap = profile.lap_time
    t = np.linspace(0.0, lap, 101)
    if curve.closed:
        np.testing.assert_allclose(profile.speed(t + 2 * lap), profile.speed(t), atol=1e-9)
        np.testing.assert_allclose(
            profile.arc_length(t + lap) - profile.arc_length(t), curve.length, rtol=1e-9
        )
        assert profile.duration == math.inf
    else:  # rest to rest, then standing at the end
        assert profile.speed(np.array([0.0]))[0] == 0.0
        assert profile.speed(np.array([lap, lap + 5.0])).tolist() == [0.0, 0.0]
        assert profile.arc_length(np.array(lap + 5.0)) == pytest.approx(curve.length)
        assert profile.duration == pytest.approx(lap)


def test_time_is_the_integral_of_ds_over_v() -> None:
    curve = SplineCurve([[0, 0], [2, 1], [4, -1], [6, 0]])
    limits = TractionLimits(v_max_m_s=1.0, w_max_rad_s=3.0, grip_m_s2=0.5, accel_max_m_s2=0.4)
    profile = traction_profile(curve, limits, 0.8)
    # ds / v by the midpoint rule on a fine grid of s, away from the rests at the ends
    s = np.linspace(0.2, curve.length - 0.2, 200_001)
    t = np.linspace(0.0, profile.lap_time, 400_001)
    v_of_s = np.interp(s, profile.arc_length(t), profile.speed(t))
    mid = 0.5 * (v_of_s[1:] + v_of_s[:-1])
    elapsed = float(np.sum(np.diff(s) / mid))
    assert elapsed == pytest.approx(profile.time_to(s[-1]) - profile.time_to(s[0]), rel=1e-4)


# --------------------------------------------------------------------------- straights


@pytest.mark.parametrize("accel_max", [None, 0.5])
def test_a_straight_reaches_v_max_at_the_largest_acceleration(accel_max: float | None) -> None:
    limits = TractionLimits(v_max_m_s=0.8, w_max_rad_s=3.0, grip_m_s2=1.2, accel_max_m_s2=accel_max)
    path = CurvePath(
        StraightCurve((0.0, 0.0), 0.3), traction_profile(StraightCurve((0, 0), 0.3), limits, 5.0)
    )
    accel = min(1.2, accel_max or math.inf)
    t = np.array([0.0, 0.5 * 0.8 / accel, 0.8 / accel + 0.1, 100.0])
    speed = path.timing.speed(t)
    assert speed[0] == 0.0
    assert speed[1] == pytest.approx(0.4, rel=2e-3)  # from rest at the largest acceleration
    assert speed[2] == pytest.approx(0.8, rel=1e-12) and speed[3] == pytest.approx(0.8, rel=1e-12)
    assert path.lap_time is None and path.duration == math.inf


def test_an_open_straight_runs_at_v_max_between_its_ramps() -> None:
    config = config_from_dict(
        {
            "robot": {"v_max": 0.6, "accel_max": 0.3, "friction": 0.5},
            "path": {
                "kind": "polyline",
                "points": [[0, 0], [10, 0]],
                "speed": 2.0,
                "timing": "traction",
            },
        }
    )
    path = path_from_config(config)
    # 2 s and 0.6 m to reach 0.6 m/s at 0.3 m/s^2, 8.8 m at 0.6 m/s, 2 s and 0.6 m to stop
    assert path.lap_time == pytest.approx(2.0 + 8.8 / 0.6 + 2.0, rel=2e-3)
    t = np.linspace(0.0, path.lap_time, 2001)
    speed = path.speeds(t)[:, 0]
    assert np.max(speed) == pytest.approx(0.6, rel=1e-12)
    assert speed[0] == 0.0 and speed[-1] == pytest.approx(0.0, abs=1e-6)


# --------------------------------------------------------------------------- the paths of a file


def _config(path: dict[str, object], robot: dict[str, object] | None = None) -> object:
    return config_from_dict({"path": path, "robot": robot or {}, "sim": {"duration": 60.0}})


def test_own_timing_is_the_default_and_unchanged() -> None:
    config = _config({"kind": "figure8", "size": 2.0, "period": 24.0})
    assert config.path.timing == "own"
    path = path_from_config(config)
    assert isinstance(path, Figure8) and path.lap_time == pytest.approx(24.0)
    t = np.linspace(0.0, 30.0, 301)
    np.testing.assert_array_equal(path.pose(t), Figure8(2.0, 24.0).pose(t))


def test_the_figure_eight_keeps_its_geometry_and_slows_on_a_slippery_floor() -> None:
    own = Figure8(2.0, 24.0)
    for friction, slower in ((1.0, False), (0.05, True)):
        config = _config(
            {"kind": "figure8", "size": 2.0, "period": 24.0, "timing": "traction"},
            {"friction": friction},
        )
        path = path_from_config(config)
        assert path.curve.length == pytest.approx(12.1944, rel=1e-4)
        lap = path.lap_time
        assert (lap > 24.5) == slower and lap >= 24.0
        # the same curve: each point of the re-timed path lies on the own one
        t = np.linspace(0.0, lap, 501)
        own_points = own.position(np.linspace(0.0, 24.0, 200_001))
        gaps = np.min(
            np.linalg.norm(path.position(t)[:, None, :] - own_points[None, ::40, :], axis=2),
            axis=1,
        )
        assert np.max(gaps) < 2e-3
        grip = config.path.grip_share * friction * GRAVITY_M_S2
        d = demand(path, lap)
        assert np.max(d.combined) <= grip * (1 + TOLERANCE)
        # never faster than its own timing at the same point of the curve
        own_speed = path.curve.own_speed(d.s)
        assert np.all(d.speed <= own_speed * (1 + TOLERANCE))


def test_without_a_friction_the_floor_is_assumed_slippery() -> None:
    robot = {"v_max": 3.0, "w_max": 5.0}
    given = _config(
        {"kind": "circle", "size": 1.0, "period": 2.0, "timing": "traction"},
        {**robot, "friction": DEFAULT_FRICTION},
    )
    unset = _config({"kind": "circle", "size": 1.0, "period": 2.0, "timing": "traction"}, robot)
    assert path_from_config(unset).lap_time == pytest.approx(path_from_config(given).lap_time)
    # on the circle of 1 m: v^2 / R = grip_share mu g
    v = math.sqrt(0.35 * DEFAULT_FRICTION * GRAVITY_M_S2 * 1.0)
    assert path_from_config(unset).lap_time == pytest.approx(2 * math.pi / v, rel=2e-3)


def test_a_polyline_slows_for_its_corners_and_their_jumps_of_curvature() -> None:
    box = [[0, 0], [4, 0], [4, 3], [0, 3]]
    config = _config(
        {
            "kind": "polyline",
            "points": box,
            "speed": 1.0,
            "corner_radius": 0.5,
            "closed": True,
            "timing": "traction",
        },
        {"accel_max": 0.5, "angular_accel_max": 2.0, "wheel_speed_max": 15.0, "friction": 0.3},
    )
    path = path_from_config(config)
    limits = TractionLimits.from_config(config)
    d = demand(path, 2 * path.lap_time, path.lap_time)
    smooth = {k: v for k, v in ratios(d, limits, 1.0).items() if k != "yaw"}
    for name, ratio in smooth.items():
        assert np.max(ratio) <= 1.0 + TOLERANCE, name
    # where a line meets an arc w jumps: by at most angular_accel_max over one period T
    period = config.controller.T
    w = path.speeds(d.t)[:, 1]
    later = path.speeds(d.t + period)[:, 1]
    assert np.max(np.abs(later - w)) <= 2.0 * period * (1 + TOLERANCE)


def test_a_traction_timed_path_passes_the_checks_its_own_timing_fails() -> None:
    path = {
        "kind": "waypoints",
        "points": [[0, 0], [3, 2], [6, 0], [3, -2]],
        "closed": True,
        "speed": 1.5,
    }
    robot = {
        "v_max": 0.8,
        "w_max": 1.5,
        "wheel_speed_max": 14.0,
        "accel_max": 0.4,
        "angular_accel_max": 1.5,
        "friction": 0.2,
    }
    own = check_feasibility(_config(path, robot))
    assert {f.key for f in own.errors()} >= {"robot.v_max", "robot.wheel_speed_max"}
    timed = check_feasibility(_config({**path, "timing": "traction"}, robot))
    assert timed.findings == ()


def test_lap_time_is_a_metric_of_every_run() -> None:
    from mactrack.sim import simulate

    config = config_from_dict(
        {
            "path": {
                "kind": "waypoints",
                "points": [[0, 0], [2, 1], [4, 0], [2, -1]],
                "closed": True,
                "timing": "traction",
            },
            "robot": {"friction": 0.1},
            "sim": {"duration": 6.0, "start_heading_deg": 0.0},
            "metrics": {"settle_time": 3.0},
        }
    )
    result = simulate(config)
    assert result.metrics["lap_time"] == pytest.approx(path_from_config(config).lap_time)
    line = config_from_dict(
        {"path": {"kind": "line"}, "sim": {"duration": 2.0}, "metrics": {"settle_time": 1.0}}
    )
    assert simulate(line).metrics["lap_time"] is None


# --------------------------------------------------------------------------- settings


@pytest.mark.parametrize(
    ("keys", "named"),
    [
        ({"timing": "fast"}, "path.timing = 'fast': expected one of 'own', 'traction'"),
        ({"timing": True}, "path.timing"),
        ({"grip_share": 0.0}, "path.grip_share = 0.0: expected a number with 0 < grip_share"),
        ({"grip_share": 1.5}, "path.grip_share = 1.5"),
        ({"grip_share": "half"}, "path.grip_share = 'half'"),
    ],
)
def test_bad_timing_settings_name_their_key(keys: dict[str, object], named: str) -> None:
    with pytest.raises(ConfigError, match=named.replace("(", r"\(")):
        config_from_dict({"path": {"kind": "figure8", **keys}})


def test_the_limits_reject_what_is_not_a_limit() -> None:
    with pytest.raises(ConfigError, match="grip_m_s2 = 0"):
        TractionLimits(v_max_m_s=1.0, w_max_rad_s=1.0, grip_m_s2=0.0)


def test_a_line_arc_curve_at_rest_at_both_ends() -> None:
    curve = LineArcCurve([[0, 0], [2, 0], [2, 2]], 0.5)
    limits = TractionLimits(v_max_m_s=1.0, w_max_rad_s=3.0, grip_m_s2=0.5)
    profile = traction_profile(curve, limits, 1.0)
    assert profile.v[0] == 0.0 and profile.v[-1] == 0.0
    # on the arc v^2 / R at the grip
    assert np.max(profile.v[len(profile.v) // 2 - 5 : len(profile.v) // 2 + 5]) == pytest.approx(
        math.sqrt(0.5 * 0.5 * (1 - 1e-3)), rel=1e-3
    )
