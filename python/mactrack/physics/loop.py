"""The closed loop on the MuJoCo robot: the simulator of :mod:`mactrack.sim` with contact
physics in place of seed eq. 6.

At each sample ``k``: the pose of H is read from the simulation (with the noise of
``[sensors]``), the controller computes a command (timed) from it and from the wheel odometry
of the last period (:meth:`MujocoPlant.odometry`), and the robot runs one period with the
command that is due. The skid is not an input: ``eta(kT)`` is measured from the motion of H
(seed eq. 5) and stored where :class:`~mactrack.sim.SimResult` keeps the plant's skid, so the
metrics and figures of the built-in simulator apply unchanged. ``[skid]`` is not used.
"""

from __future__ import annotations

import math
import time

import numpy as np

from mactrack.config import Config
from mactrack.paths import path_from_config
from mactrack.physics.build import RobotBuild
from mactrack.physics.plant import MujocoPlant
from mactrack.plant import limit_command
from mactrack.sim import SimResult, run_metrics, sensor_noise
from mactrack.tracking import MacTracking, Tracker


def simulate_physics(
    config: Config,
    friction: float,
    tracker: Tracker | None = None,
    label: str | None = None,
    build: RobotBuild | None = None,
    rolling_start: bool = False,
) -> SimResult:
    """Runs the path of ``config`` on the MuJoCo robot on a floor of Coulomb ``friction``
    with ``tracker`` (default: the MAC controller of the configuration).

    The robot starts at ``[sim]`` start, at rest, or with ``rolling_start`` already moving at
    the reference speeds of ``t = 0``. A tracker that ``wants_eta`` is told the measured skid.
    From ``k = 1`` on every tracker is told the odometry: the ``(v, w)`` the wheels turned over
    the last period, what wheel encoders measure.
    """
    started = time.perf_counter()
    tracker = tracker if tracker is not None else MacTracking.from_config(config)
    tracker.reset()
    steps, period = config.steps, config.controller.T
    t = np.arange(steps + 1, dtype=float) * period
    path = path_from_config(config)
    reference = path.pose(t)
    plant = MujocoPlant(config, friction, build)
    v_r, w_r = path.speeds(np.zeros(1))[0]
    speeds = limit_command(config.robot, float(v_r), float(w_r)) if rolling_start else (0.0, 0.0)
    plant.place(np.array([*config.sim.start, math.radians(config.sim.start_heading_deg)]),
                speeds)
    noise = sensor_noise(config, steps + 1)

    state = np.empty((steps + 1, 3))
    measured = np.empty((steps + 1, 3))
    eta = np.empty(steps + 1)
    control = np.empty((steps, 2))
    applied = np.empty((steps, 2))
    eta_used = np.empty(steps)
    status = np.empty(steps, dtype=object)
    step_time_ns = np.empty(steps)
    clock = time.perf_counter_ns
    for k in range(steps):
        state[k] = plant.pose()
        eta[k] = plant.skid_velocity()
        measured[k] = state[k] + noise[k]
        told = float(eta[k]) if tracker.wants_eta else None
        odometry = plant.odometry() if k > 0 else None
        before = clock()
        command = tracker.command(k, measured[k], told, odometry)
        step_time_ns[k] = clock() - before
        control[k] = command
        status[k] = tracker.last_status
        eta_used[k] = tracker.last_eta
        applied[k] = plant.apply(command)
    state[steps] = plant.pose()
    eta[steps] = plant.skid_velocity()
    measured[steps] = state[steps] + noise[steps]

    result = SimResult(
        label=label or tracker.label,
        config=config,
        t=t,
        state=state,
        measured=measured,
        reference=reference,
        eta=eta,
        control=control,
        applied=applied,
        eta_used=eta_used,
        status=status.astype(str),
        step_time_us=step_time_ns / 1000.0,
    )
    result.metrics = run_metrics(result)
    result.wall_time_s = time.perf_counter() - started
    return result
