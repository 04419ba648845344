"""The jobs of ``mactrack physics``: the path of a configuration on floors of several
frictions, with the MAC controller ignoring and estimating the skid and the peer law of
Kanayama beside them (:mod:`mactrack.experiments` runs them), and what each run adds to its
row: the skid the contacts produced and the grip of the floor.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from mactrack.config import Config
from mactrack.experiments import Job, Simulator, controller
from mactrack.physics.build import RobotBuild
from mactrack.physics.loop import simulate_physics
from mactrack.sim import SimResult
from mactrack.tracking import Tracker

#: The floor frictions swept when none is given.
DEFAULT_FRICTIONS = (1.0, 0.3, 0.1, 0.05)
#: The controllers of the lineup run on each floor: MAC's skid modes, then the peer.
PHYSICS_CONTROLLERS = ("mac-ignore", "mac-estimate", "kanayama")


def skid_metrics(result: SimResult) -> dict[str, float]:
    """What the run says about skid [m/s]: ``rms_eta_settled`` and ``max_abs_eta`` of the
    measured skid (seed eq. 5), ``rms_eta_error_settled`` of the assumed minus the measured
    skid, after ``settle_time``."""
    settled = result.t >= result.config.metrics.settle_time
    eta = result.eta
    error = result.eta_used - eta[:-1]
    return {
        "rms_eta_settled": float(np.sqrt(np.mean(eta[settled] ** 2))),
        "max_abs_eta": float(np.max(np.abs(eta))),
        "rms_eta_error_settled": float(np.sqrt(np.mean(error[settled[:-1]] ** 2))),
    }


def realtime_factor(result: SimResult) -> float:
    """Simulated time over wall time of the whole run (physics, controller, bookkeeping)."""
    return float(result.t[-1] / result.wall_time_s)


def floor_metrics(grip_acceleration: float) -> Callable[[SimResult], Mapping[str, Any]]:
    """The extra metrics of a run on a floor whose tyres give ``grip_acceleration``."""

    def metrics(result: SimResult) -> Mapping[str, Any]:
        return {
            **skid_metrics(result),
            "grip_acceleration": grip_acceleration,
            "realtime_factor": realtime_factor(result),
        }

    return metrics


def floor_simulator(friction: float, build: RobotBuild, rolling_start: bool) -> Simulator:
    """The MuJoCo robot on a floor of ``friction``, as a simulator of jobs."""

    def run(config: Config, tracker: Tracker, label: str) -> SimResult:
        return simulate_physics(config, friction, tracker, label, build, rolling_start)

    return run


def physics_jobs(
    config: Config,
    frictions: Sequence[float] = DEFAULT_FRICTIONS,
    build: RobotBuild | None = None,
    rolling_start: bool = False,
    case: str = "config",
) -> list[Job]:
    """Every controller of :data:`PHYSICS_CONTROLLERS` on every friction, in that order, the
    runs named ``case``; the row's parameter is the ``friction``."""
    build = build if build is not None else RobotBuild()
    factories = {label: controller(label) for label in PHYSICS_CONTROLLERS}
    jobs = []
    for friction in frictions:
        simulator = floor_simulator(friction, build, rolling_start)
        extra = floor_metrics(build.grip_acceleration(config.robot, friction))
        jobs += [
            Job(
                "physics",
                case,
                label,
                config,
                factories[label],
                {"friction": friction},
                simulator,
                extra,
            )
            for label in PHYSICS_CONTROLLERS
        ]
    return jobs
