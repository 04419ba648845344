"""What a path asks of the tyres, and the runs of ``mactrack physics`` as a Markdown table.

The tyres can give the centre of mass C at most ``friction g`` times their share of the weight
(:meth:`~mactrack.physics.build.RobotBuild.grip_acceleration`). A path asks for the
acceleration of C: with ``C = H + c (cos theta, sin theta)`` (seed Fig. 1),
``a_C = a_H + c alpha n - c w^2 t``, where ``t`` and ``n`` are the path's unit tangent and normal,
``w`` its turn rate and ``alpha = dw/dt``. Where the path asks for more than the floor gives, no
controller can hold it and the robot slides.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mactrack.config import Config
from mactrack.experiments import Run
from mactrack.paths import path_from_config
from mactrack.reports import (
    CONTROLLER,
    MAX_POS,
    MAX_SETTLED,
    RMS_DW,
    RMS_SETTLED,
    SATURATED,
    Column,
    Row,
    markdown_table,
    significant,
)

#: Time step of the grid :func:`path_demand` evaluates the path on [s].
DEMAND_STEP_S = 0.01


@dataclass(frozen=True)
class PathDemand:
    """The largest reference speeds and acceleration of C over a run, and the lap time."""

    speed_m_s: float
    turn_rate_rad_s: float
    com_acceleration_m_s2: float
    #: The reference's :attr:`~mactrack.paths.ReferencePath.lap_time` [s] (None: a line).
    lap_time_s: float | None = None


def path_demand(config: Config) -> PathDemand:
    """The largest ``|v_r|``, ``|w_r|`` and ``|a_C|`` of the path of ``config`` over
    ``sim.duration``, on a grid of :data:`DEMAND_STEP_S` (``alpha`` by central differences)."""
    path = path_from_config(config)
    t = np.arange(0.0, config.sim.duration + DEMAND_STEP_S / 2, DEMAND_STEP_S)
    speeds = path.speeds(t)
    theta = path.pose(t)[:, 2]
    w = speeds[:, 1]
    alpha = np.gradient(w, t)
    tangent = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    normal = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    c = config.robot.c
    a_com = path.acceleration(t) + c * alpha[:, None] * normal - c * (w**2)[:, None] * tangent
    return PathDemand(
        speed_m_s=float(np.max(np.abs(speeds[:, 0]))),
        turn_rate_rad_s=float(np.max(np.abs(w))),
        com_acceleration_m_s2=float(np.max(np.hypot(a_com[:, 0], a_com[:, 1]))),
        lap_time_s=path.lap_time,
    )


def physics_table(runs: Sequence[Run]) -> str:
    """One Markdown section per case: what its path asks for and its lap time, then a row per
    run with ``rms_pos_settled``, its ratio to ``mac-ignore`` on the same friction,
    ``rms_cross_track_settled``, the largest errors, the saturation and ``rms_dw``, the
    measured skid (seed eq. 5) and the speed against real time."""
    cases = dict.fromkeys(run.row["case"] for run in runs)
    return "\n\n".join(_case_table([r for r in runs if r.row["case"] == c]) for c in cases) + "\n"


def _case_table(runs: Sequence[Run]) -> str:
    """The section of :func:`physics_table` for the runs of one case."""
    config = runs[0].job.config
    demand = path_demand(config)
    ignore = {
        run.row["parameters"]["friction"]: float(run.row["rms_pos_settled"])
        for run in runs
        if run.row["controller"] == "mac-ignore"
    }

    def ratio(row: Row) -> str:
        reference = ignore.get(row["parameters"]["friction"])
        return significant(float(row["rms_pos_settled"]) / reference) if reference else "-"

    columns = (
        Column("friction", lambda row: f"{row['parameters']['friction']:g}"),
        Column("tyres give [m/s^2]", lambda row: f"{row['grip_acceleration']:.2f}"),
        CONTROLLER,
        RMS_SETTLED,
        Column("/ mac-ignore", ratio),
        Column(
            "rms cross-track settled [mm]",
            lambda row: significant(float(row["rms_cross_track_settled"]) * 1e3),
        ),
        MAX_SETTLED,
        MAX_POS,
        SATURATED,
        RMS_DW,
        Column("rms eta settled [mm/s]", lambda row: significant(row["rms_eta_settled"] * 1e3)),
        Column("max abs eta [mm/s]", lambda row: significant(row["max_abs_eta"] * 1e3)),
        Column("x real time", lambda row: f"{row['realtime_factor']:.0f}"),
    )
    lap = "" if demand.lap_time_s is None else f"; a lap takes {demand.lap_time_s:.2f} s"
    timing = " (timed by the traction)" if config.path.timing == "traction" else ""
    head = (
        f"**{runs[0].row['case']}**: the path asks for up to {demand.speed_m_s:.2f} m/s, "
        f"{demand.turn_rate_rad_s:.2f} rad/s and {demand.com_acceleration_m_s2:.2f} m/s^2 "
        f"at C{lap}{timing}; start at {config.sim.start_heading_deg:g} deg, "
        f"settle_time {config.metrics.settle_time:g} s."
    )
    return f"{head}\n\n{markdown_table([run.row for run in runs], columns)}"
