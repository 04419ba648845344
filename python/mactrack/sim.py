"""The closed-loop simulator of docs/scenarios.md.

At each sample ``k``: the sensors measure the true pose (with the noise of ``[sensors]``), the
controller computes a command (timed), the plant applies the command that is due (after its
input delay, within the robot's limits) over one period of seed eq. 6 with ``eta(t)``
evaluated continuously. The errors are then measured on the true pose.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from mactrack.config import Config
from mactrack.imu import ImuMeans, SimulatedImu
from mactrack.metrics import Metrics, compute_metrics
from mactrack.paths import path_from_config
from mactrack.plant import Plant
from mactrack.skid import skid_from_config
from mactrack.tracking import MacTracking, Tracker

FloatArray = NDArray[np.float64]
#: The odometry of a sample without one: the first, or on a robot without encoders.
_NO_ODOMETRY = (math.nan, math.nan)
#: The IMU means of a sample without them: the first.
_NO_IMU = (math.nan, math.nan, math.nan)


@dataclass
class SimResult:
    """The time series of one run and its metrics.

    Samples ``k = 0 .. N`` (``N + 1`` rows): ``t`` [s], ``state`` (true pose), ``measured``
    (what the controller saw), ``reference`` (reference pose), ``eta`` (true skid). Commands
    ``k = 0 .. N-1`` (``N`` rows): ``control`` (issued ``[v, w]``), ``applied`` (what the plant
    ran), ``eta_used`` (the skid the controller assumed), ``status`` (how its computation
    ended), ``step_time_us`` (its compute time), ``eta_rate_used`` (the rate of that skid
    [m/s^2]), ``solve_iterations`` and ``solve_residual`` (of its solve, eq. 24),
    ``odometry`` (the ``[v, w]`` the wheel encoders measured over the period before sample
    ``k``, NaN where the robot has none and at ``k = 0``).
    """

    label: str
    config: Config
    t: FloatArray
    state: FloatArray
    measured: FloatArray
    reference: FloatArray
    eta: FloatArray
    control: FloatArray
    applied: FloatArray
    eta_used: FloatArray
    status: NDArray[np.str_]
    step_time_us: FloatArray
    eta_rate_used: FloatArray
    solve_iterations: NDArray[np.int64]
    solve_residual: FloatArray
    odometry: FloatArray
    metrics: Metrics = field(default_factory=dict)
    #: Wall time of the whole run, plant and bookkeeping included [s].
    wall_time_s: float = 0.0
    #: The IMU means ``[gyro_z, accel_x, accel_y]`` the controller got with command ``k``
    #: (over the period before sample ``k``; NaN at ``k = 0``); None on a robot without an IMU.
    imu: FloatArray | None = None


class SimulatedRobot(Protocol):
    """The robot a closed loop runs on: the kinematic plant of eq. 6, or a physics engine."""

    def pose(self) -> FloatArray:
        """The true pose ``[x, y, theta]`` of H now."""

    def skid(self, k: int) -> float:
        """The skid velocity ``eta`` at sample ``k`` (seed eq. 5) [m/s]."""

    def apply(self, k: int, command: tuple[float, float]) -> tuple[float, float]:
        """Runs the period from sample ``k`` with the command due; returns that command."""

    def odometry(self) -> tuple[float, float] | None:
        """The ``(v, w)`` the wheel encoders measured over the last period, if the robot has
        encoders of its own."""

    def imu(self) -> ImuMeans | None:
        """The true IMU means ``(gyro_z, accel_x, accel_y)`` over the last period
        (:mod:`mactrack.imu`; None before the first)."""


def simulate(config: Config, tracker: Tracker | None = None, label: str | None = None) -> SimResult:
    """Runs the scenario of ``config`` with ``tracker`` (default: the MAC controller of the
    configuration) on the plant of docs/scenarios.md, and returns the time series and metrics.

    The MAC controller runs in the Rust closed loop (:mod:`mactrack.closed_loop`), unless the
    robot has an IMU (``[sensors.imu]``, which the Rust loop does not simulate); another
    tracker runs in :func:`run_closed_loop` on the same plant."""
    if tracker is None and (config.sensors is None or config.sensors.imu is None):
        from mactrack.closed_loop import simulate_rust

        return simulate_rust(config, label or "mac")
    if tracker is None:
        from mactrack.tracking import MacTracking

        tracker = MacTracking.from_config(config, label or "mac")
    started = time.perf_counter()
    skid = skid_from_config(config)
    start = np.array([*config.sim.start, math.radians(config.sim.start_heading_deg)])
    return run_closed_loop(config, Plant(config, skid, start), tracker, label, started)


def run_closed_loop(
    config: Config,
    robot: SimulatedRobot,
    tracker: Tracker | None = None,
    label: str | None = None,
    started: float | None = None,
) -> SimResult:
    """The closed loop of the module docs on ``robot``: measure, command (timed), apply; then
    the metrics. ``started`` is when the run's set-up began (for its wall time)."""
    started = time.perf_counter() if started is None else started
    tracker = tracker if tracker is not None else MacTracking.from_config(config)
    tracker.reset()
    steps, period = config.steps, config.controller.T
    t = np.arange(steps + 1, dtype=float) * period
    reference = path_from_config(config).pose(t)
    noise = sensor_noise(config, steps + 1)
    sensor = SimulatedImu.from_config(config)
    imus: list[float] = []

    state = np.empty((steps + 1, 3))
    eta = np.empty(steps + 1)
    control = np.empty((steps, 2))
    applied = np.empty((steps, 2))
    eta_used = np.empty(steps)
    status = np.empty(steps, dtype=object)
    step_time_ns = np.empty(steps)
    # per-step details in lists: appending is cheaper than storing into arrays
    eta_rates: list[float] = []
    iterations: list[int] = []
    residuals: list[float] = []
    odometries: list[float] = []
    clock = time.perf_counter_ns
    for k in range(steps):
        state[k] = robot.pose()
        eta[k] = robot.skid(k)
        told = float(eta[k]) if tracker.wants_eta else None
        odometry = robot.odometry() if k > 0 else None
        measured = state[k] + noise[k]
        if sensor is None:
            before = clock()
            command = tracker.command(k, measured, told, odometry)
        else:  # only a robot with an IMU hands the tracker its means
            true_imu = robot.imu() if k > 0 else None
            imu = sensor.measure(k, true_imu) if true_imu is not None else None
            imus.extend(imu or _NO_IMU)
            before = clock()
            command = tracker.command(k, measured, told, odometry, imu=imu)
        step_time_ns[k] = clock() - before
        control[k] = command
        status[k] = tracker.last_status
        eta_used[k] = tracker.last_eta
        eta_rates.append(tracker.last_eta_rate)
        solve_iterations, solve_residual = tracker.last_solve
        iterations.append(solve_iterations)
        residuals.append(solve_residual)
        odometries.extend(odometry or _NO_ODOMETRY)
        applied[k] = robot.apply(k, command)
    state[steps] = robot.pose()
    eta[steps] = robot.skid(steps)

    result = SimResult(
        label=label or tracker.label,
        config=config,
        t=t,
        state=state,
        measured=state + noise,
        reference=reference,
        eta=eta,
        control=control,
        applied=applied,
        eta_used=eta_used,
        status=status.astype(str),
        step_time_us=step_time_ns / 1000.0,
        eta_rate_used=np.array(eta_rates, dtype=float).reshape(steps),
        solve_iterations=np.array(iterations, dtype=np.int64).reshape(steps),
        solve_residual=np.array(residuals, dtype=float).reshape(steps),
        odometry=np.array(odometries, dtype=float).reshape(steps, 2),
        imu=np.array(imus, dtype=float).reshape(steps, 3) if sensor is not None else None,
    )
    result.metrics = run_metrics(result)
    result.wall_time_s = time.perf_counter() - started
    return result


def run_metrics(result: SimResult) -> Metrics:
    """The metrics of docs/scenarios.md for a run's time series, with its configuration's limits."""
    config = result.config
    robot = config.robot
    wheel = (
        (robot.wheel_radius, robot.axle_length, robot.wheel_speed_max)
        if robot.wheel_speed_max is not None
        else None
    )
    return compute_metrics(
        result.t,
        result.state,
        result.reference,
        result.control,
        result.status,
        result.step_time_us,
        period=config.controller.T,
        settle_time=config.metrics.settle_time,
        v_max=robot.v_max,
        w_max=robot.w_max,
        wheel_limit=wheel,
        lap_time=path_from_config(config).lap_time,
    )


def sensor_noise(config: Config, samples: int) -> FloatArray:
    """The measurement noise of ``[sensors]`` added to the true pose ``[x, y, theta]`` at each
    sample (zeros without sensors); every simulator draws it here, so all see one sequence."""
    sensors = config.sensors
    if sensors is None:
        return np.zeros((samples, 3))
    rng = np.random.default_rng(sensors.seed)
    scale = np.array(
        [sensors.position_noise, sensors.position_noise, math.radians(sensors.heading_noise_deg)]
    )
    return rng.standard_normal((samples, 3)) * scale
