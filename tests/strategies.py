"""Hypothesis strategies and the closed-loop driver shared by the reference tests."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from hypothesis import strategies as st
from reference import Array, MacConfig, output_map, wrap_angle, zoh_exact
from reference_estimator import EstimatorConfig


def reals(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Finite floats in [lo, hi]."""
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


headings = reals(-math.pi, math.pi)
coin = st.booleans()
states = st.tuples(reals(-10.0, 10.0), reals(-10.0, 10.0), reals(-2 * math.pi, 2 * math.pi)).map(
    np.array
)
controls = st.tuples(reals(-2.0, 2.0), reals(-5.0, 5.0)).map(np.array)
etas = reals(-0.5, 0.5)
periods = reals(0.01, 0.5)


@dataclass(frozen=True)
class Track:
    """A reference path of constant speed and turn rate, and a robot starting off it."""

    start: Array
    speed: float
    turn: float
    pose: Array
    eta: float

    def reference(self, k: int, T: float) -> Array:
        """Reference pose at time kT: the unicycle of eq. 4 driven by (speed, turn)."""
        return zoh_exact(self.start, (self.speed, self.turn), 0.0, k * T)


@st.composite
def tracks(draw, offset: float = 0.1, heading_offset: float = 0.4, eta: float = 0.1) -> Track:
    """A reference point and heading with a consistent small advance per sample, and a start pose
    within ``offset`` metres and ``heading_offset`` radians of it."""
    start = np.array([draw(reals(-3.0, 3.0)), draw(reals(-3.0, 3.0)), draw(headings)])
    shift = np.array(
        [
            draw(reals(-offset, offset)),
            draw(reals(-offset, offset)),
            draw(reals(-heading_offset, heading_offset)),
        ]
    )
    return Track(
        start=start,
        speed=draw(reals(0.05, 0.6)),
        turn=draw(reals(-1.0, 1.0)),
        pose=start + shift,
        eta=draw(reals(-eta, eta)),
    )


@st.composite
def mac_configs(
    draw,
    outputs: tuple[str, ...] = ("point", "pose"),
    wheel_limit: bool = False,
    max_delay: int = 3,
    T_min: float = 0.02,
    **fixed,
) -> MacConfig:
    """Controller configurations with skid="known"; keyword arguments pin fields to a value or
    to a strategy."""
    T = draw(reals(T_min, 0.5))
    drawn = dict(
        T=T,
        order=draw(st.integers(1, 6)),
        epsilon=draw(reals(0.0, 0.95)),
        output=draw(st.sampled_from(outputs)),
        c=draw(reals(0.05, 0.3)),
        pose_weights=tuple(draw(reals(0.2, 5.0)) for _ in range(3)),
        reference=draw(st.sampled_from(("tracking", "setpoint"))),
        prediction=draw(st.sampled_from(("measured", "open-loop"))),
        crab=draw(st.booleans()),
        lateral_time_constant=draw(
            st.one_of(st.none(), st.just(0.0), reals(1.0, 3.0).map(lambda f: f * T))
        ),
        skid="known",
        delay_steps=draw(st.integers(0, max_delay)),
        v_max=draw(reals(0.5, 2.0)),
        w_max=draw(reals(1.0, 4.0)),
        wheel_speed_max=draw(reals(5.0, 25.0)) if wheel_limit else None,
    )
    for name, value in fixed.items():
        drawn[name] = draw(value) if isinstance(value, st.SearchStrategy) else value
    return MacConfig(**drawn)


@st.composite
def nominal_cases(draw) -> tuple[MacConfig, Track]:
    """Cases of the nominal property (docs/LAW.md): point output, tracking form, skid known with
    crab off or eta = 0, no lateral correction of H (the seed's law), bounds wide enough to stay
    inactive near the track.

    Order 1 is left out: its map moves the C point laterally by at most c per sample, so eq. 24
    need not have a root.
    """
    cfg = draw(
        mac_configs(
            outputs=("point",),
            max_delay=2,
            T_min=0.05,
            order=st.integers(2, 6),
            reference="tracking",
            lateral_time_constant=0.0,
            v_max=5.0,
            w_max=15.0,
        )
    )
    track = draw(tracks(offset=0.03, heading_offset=0.2))
    if cfg.crab or draw(st.booleans()):
        track = replace(track, eta=0.0)
    return cfg, track


Decide = Callable[[Array, Array, Array, float], Array]
Plant = Callable[[Array, Array, float, float], Array]


def closed_loop(cfg: MacConfig, track: Track, steps: int, decide: Decide, plant: Plant) -> list:
    """Poses of ``steps`` samples with the controller in the loop.

    At call k the controller gets reference_now = r((k+sigma-1)T) and reference_next = r((k+sigma)T)
    (LAW inputs); the plant applies the command issued delay_steps calls earlier (zeros before).
    """
    pending = deque(np.zeros(2) for _ in range(cfg.delay_steps))
    pose = np.array(track.pose, dtype=float)
    poses = [pose]
    for k in range(steps):
        r0 = track.reference(k + cfg.delay_steps, cfg.T)
        r1 = track.reference(k + cfg.delay_steps + 1, cfg.T)
        pending.append(np.asarray(decide(pose, r0, r1, track.eta), dtype=float))
        pose = plant(pose, pending.popleft(), track.eta, cfg.T)
        poses.append(pose)
    return poses


def output_errors(cfg: MacConfig, track: Track, poses: list) -> Array:
    """Output errors e(k) = y_sp(k) - y(k) along a run (eq. 23); the C point for output="point"."""
    return np.array(
        [
            output_map(track.reference(k, cfg.T), cfg) - output_map(p, cfg)
            for k, p in enumerate(poses)
        ]
    )


def around(default: float, decades: float = 1.0) -> st.SearchStrategy[float]:
    """Values within ``decades`` decades of ``default``, uniform in the logarithm."""
    return reals(-decades, decades).map(lambda e: default * 10.0**e)


@st.composite
def estimator_configs(draw, **fixed) -> EstimatorConfig:
    """Estimator settings (docs/ESTIMATOR.md): the noises told or absent (learned), the rate
    bound from rho or from a friction; keyword arguments pin fields to a value or a strategy."""
    maybe = lambda strategy: draw(st.one_of(st.none(), strategy))  # noqa: E731
    drawn = dict(
        T=draw(reals(0.02, 0.3)),
        order=draw(st.integers(1, 6)),
        rho=draw(reals(0.05, 0.5)),
        friction=maybe(reals(0.005, 1.0)),
        position_noise=maybe(reals(1e-4, 0.02)),
        heading_noise_deg=maybe(reals(0.01, 2.0)),
        eta_noise=draw(around(1e-3)),
        eta_rate_noise=draw(around(3e-3)),
        eta_jerk_noise=draw(around(1e-2)),
        position_process_noise=draw(around(1e-4)),
        heading_process_noise=draw(around(1e-4)),
        skid_rate=draw(st.sampled_from(("extrapolate", "hold"))),
    )
    for name, value in fixed.items():
        drawn[name] = draw(value) if isinstance(value, st.SearchStrategy) else value
    return EstimatorConfig(**drawn)


@dataclass(frozen=True)
class Drive:
    """What an estimator is given along a run: per call the measured pose, the odometry of the
    period before (None at the first call) and whether the pose holds a position fix."""

    poses: list[Array]
    odometry: list[Array | None]
    fixes: list[bool]


@st.composite
def drives(
    draw,
    T: float,
    sensor: tuple[float, float],
    steps: tuple[int, int] = (1, 30),
    skid: tuple[float, float] = (-0.15, 0.15),
    skid_wobble: tuple[float, float] = (0.0, 0.1),
    skid_frequency: tuple[float, float] = (0.1, 2.0),
    heading_only: bool = True,
    outlier: st.SearchStrategy[bool] = coin,
    far: tuple[float, float] = (0.05, 0.3),
    far_after: int = 1,
    far_direction: st.SearchStrategy[float] = headings,
    start_heading: st.SearchStrategy[float] = headings,
    turn: tuple[float, float] = (-1.5, 1.5),
    wobble: float = 1.0,
    speed_scale: tuple[float, float] = (1.0, 1.0),
    speed: tuple[float, float] = (-0.3, 0.8),
) -> Drive:
    """A robot on a smooth random path: commands (v, w) of a drawn mean and sine wobble, a skid
    eta(t) = eta_0 + eta_1 sin(f t) with eta_0 in ``skid``, eta_1 in ``skid_wobble`` and f in
    ``skid_frequency`` (eq. 6 over each period with eta at its middle), Gaussian noise of
    std ``sensor`` = (position [m], heading [rad]) on the pose, noisy odometry, headings
    wrapped to (-pi, pi] and moved by whole turns at random, heading-only calls (at least one
    of more than two calls when ``heading_only``; positions dead-reckoned from the odometry)
    and, when ``outlier`` draws True, one fix ``far`` metres off at a call from ``far_after``
    on, in the direction ``far_direction`` from the robot's heading. The robot moves at
    ``k v`` for an odometry speed ``v``, ``k`` drawn in ``speed_scale``, its mean speed in
    ``speed``."""
    n = draw(st.integers(*steps))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    v0, dv = draw(reals(*speed)), draw(reals(0.0, 0.3))
    k_speed = draw(reals(*speed_scale))
    w0, dw = draw(reals(*turn)), draw(reals(0.0, wobble))
    f_u = draw(reals(0.1, 2.0))
    eta0, eta1, f_eta = draw(reals(*skid)), draw(reals(*skid_wobble)), draw(reals(*skid_frequency))
    noise = np.array([sensor[0], sensor[0], sensor[1]])
    odometry_noise = draw(st.sampled_from((0.0, 0.005, 0.02)))
    whole_turns = draw(st.booleans())
    fixes = [True] + [not (heading_only and draw(st.integers(0, 4)) == 4) for _ in range(n - 1)]
    far_call = draw(st.integers(far_after, n - 1)) if n > far_after and draw(outlier) else None
    if far_call is not None:
        fixes[far_call] = True
    if heading_only and n > 2:
        fixes[draw(st.sampled_from([k for k in range(1, n) if k != far_call]))] = False
    distance, direction = draw(reals(*far)), draw(far_direction)

    truth = np.array([draw(reals(-3.0, 3.0)), draw(reals(-3.0, 3.0)), draw(start_heading)])
    poses, odometry = [], [None]
    for k in range(n):
        measured = truth + noise * rng.standard_normal(3)
        if k == far_call:
            across = truth[2] + direction
            measured[:2] += distance * np.array([math.cos(across), math.sin(across)])
        if not fixes[k]:
            heading = np.array([math.cos(measured[2]), math.sin(measured[2])])
            measured[:2] = poses[-1][:2] + odometry[-1][0] * T * heading
        measured[2] = wrap_angle(measured[2])
        if whole_turns:
            measured[2] += 2 * math.pi * int(rng.integers(-1, 2))
        poses.append(measured)
        t = k * T
        u = np.array([v0 + dv * math.sin(f_u * t), w0 + dw * math.cos(f_u * t)])
        eta = eta0 + eta1 * math.sin(f_eta * (t + T / 2))
        truth = zoh_exact(truth, (k_speed * u[0], u[1]), eta, T)
        odometry.append(u + odometry_noise * rng.standard_normal(2) * [1.0, 2.0])
    return Drive(poses=poses, odometry=odometry[:n], fixes=fixes)


#: Sensor noise of the drives of the estimator's property tests: position [m], heading [deg].
SENSOR_POSITION_NOISES = (1e-3, 5e-3, 1e-2)
SENSOR_HEADING_NOISES_DEG = (0.1, 0.5, 1.0)


@st.composite
def estimator_cases(
    draw,
    far: tuple[float, float] = (5.0, 20.0),
    learned: bool = True,
    drive_options: dict | None = None,
    **config,
) -> tuple[EstimatorConfig, Drive]:
    """A configuration and a drive sampled at its period: the sensor's noise drawn, the filter
    told it or (``learned``) learning it, a fix far off by ``far`` times the sensor's position
    noise. ``config`` pins settings (as ``estimator_configs``), ``drive_options`` options of
    ``drives``."""
    sigma_p = draw(st.sampled_from(SENSOR_POSITION_NOISES))
    sigma_h_deg = draw(st.sampled_from(SENSOR_HEADING_NOISES_DEG))
    maybe = (lambda value: st.one_of(st.none(), st.just(value))) if learned else st.just
    told = {"position_noise": maybe(sigma_p), "heading_noise_deg": maybe(sigma_h_deg)}
    cfg = draw(estimator_configs(**(told | config)))
    options = {"far": (far[0] * sigma_p, far[1] * sigma_p)} | (drive_options or {})
    return cfg, draw(drives(cfg.T, sensor=(sigma_p, math.radians(sigma_h_deg)), **options))


def far_fix(order: int) -> tuple[EstimatorConfig, Drive]:
    """A robot on a circle (0.1 m/s, 0.2 rad/s, T = 0.05 s), its position told to 0.1 mm: a
    heading-only call, then a fix 2 m off (NIS ~ 1e8), then one back on the circle."""
    cfg = EstimatorConfig(T=0.05, order=order, rho=0.5, position_noise=1e-4)
    u = np.array([0.1, 0.2])
    pose, poses = np.array([0.0, 0.0, 1.0]), []
    for k in range(4):
        poses.append(pose + (np.array([2.0, 0.0, 0.0]) if k == 2 else 0.0))
        pose = zoh_exact(pose, u, 0.0, cfg.T)
    return cfg, Drive(poses=poses, odometry=[None, u, u, u], fixes=[True, False, True, True])
