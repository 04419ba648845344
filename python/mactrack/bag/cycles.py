"""The per-cycle rows of ``mactrack run`` (:data:`~mactrack.driver.cyclelog.CYCLE_FIELDS`)
as ROS 2 messages: sinks with the interface of :class:`~mactrack.driver.cyclelog.CycleLog`,
to a bag (:func:`cycle_bag`) or to any :class:`~mactrack.bag.writer.TopicWriter`.

Each row is stamped with the robot's clock (``robot_time_s`` of its STATE); a cycle without
STATE gets the last robot time carried on by whole periods. Per row: ``/diagnostics`` always
(with the IMU's means and window when the robot has one, protocol 1.1);
``/mactrack/pose`` and ``/mactrack/reference`` when the cycle had a pose; ``/cmd_vel``,
``/odom`` and ``/mactrack/skid`` when it computed a command. ``/mactrack/path`` is written
once, with the first row, its poses stamped on the same clock.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mactrack.bag.writer import (
    BagInfo,
    BagWriter,
    TopicWriter,
    diagnostic_level,
    seconds_to_ns,
)

#: The IMU's columns of a cycle row that ``/diagnostics`` carries (protocol 1.1).
_IMU_KEYS = ("imu_window_s", "gyro_z_rad_s", "accel_x_m_s2", "accel_y_m_s2")


class CycleTopics:
    """Writes cycle rows as messages through ``writer``; ``reference_t_s`` and
    ``reference_poses`` (``[x, y, yaw]`` rows) are the whole path at the run's times."""

    def __init__(
        self,
        writer: TopicWriter,
        reference_t_s: NDArray[np.float64],
        reference_poses: NDArray[np.float64],
    ) -> None:
        self.path = writer.path
        self._bag = writer
        self._period_s = writer.info.period_s
        self._reference = (reference_t_s, reference_poses)
        self._clock: tuple[int, float] | None = None

    def _stamp_ns(self, k: int, robot_time_s: float | None) -> int:
        """The robot's time of cycle ``k``, carried on from the last STATE when it has none."""
        if robot_time_s is None:
            last_k, last_s = self._clock if self._clock is not None else (0, 0.0)
            robot_time_s = last_s + (k - last_k) * self._period_s
        first = self._clock is None
        self._clock = (k, robot_time_s)
        if first:
            self._write_path(k, robot_time_s)
        return seconds_to_ns(robot_time_s)

    def _write_path(self, k: int, robot_time_s: float) -> None:
        reference_t_s, poses = self._reference
        offset_s = robot_time_s - k * self._period_s
        stamps = [seconds_to_ns(offset_s + t) for t in reference_t_s.tolist()]
        self._bag.reference_path(seconds_to_ns(robot_time_s), stamps, poses.tolist())

    def write(self, row: dict[str, Any]) -> None:
        """The messages of one cycle row (keys of ``CYCLE_FIELDS``)."""
        bag = self._bag
        stamp_ns = self._stamp_ns(row["k"], row["robot_time_s"])
        status = row["solve_status"]
        values = [
            ("event", row["event"]),
            ("solve_status", status or ""),
            (
                "iterations",
                "" if row["solve_iterations"] is None else str(row["solve_iterations"]),
            ),
            ("residual", _number(row["solve_residual"])),
            ("lateness_s", _number(row["lateness_s"])),
            ("work_s", _number(row["work_s"])),
        ]
        if row.get("imu_window_s") is not None:
            values += [(key, _number(row[key])) for key in _IMU_KEYS]
        bag.diagnostics(
            stamp_ns,
            diagnostic_level(row["event"], status),
            status if row["event"] == "ok" and status else row["event"],
            values,
        )
        if row["x_m"] is None:
            return
        pose = (row["x_m"], row["y_m"], row["yaw_rad"])
        bag.pose("/mactrack/pose", stamp_ns, *pose)
        bag.pose(
            "/mactrack/reference", stamp_ns, row["x_ref_m"], row["y_ref_m"], row["yaw_ref_rad"]
        )
        if row["v_m_s"] is None:
            return
        bag.command(stamp_ns, row["v_m_s"], row["w_rad_s"])
        bag.odometry(stamp_ns, pose, _float(row["v_odom_m_s"]), _float(row["w_odom_rad_s"]))
        bag.skid(stamp_ns, _float(row["eta_m_s"]), _float(row["eta_rate_m_s2"]), math.nan)

    def close(self) -> None:
        """Finishes the writer (a bag: its index and ``metadata.yaml``); a second call does
        nothing."""
        self._bag.close()


def cycle_bag(
    directory: str | Path,
    info: BagInfo,
    reference_t_s: NDArray[np.float64],
    reference_poses: NDArray[np.float64],
) -> CycleTopics:
    """Cycle rows to a new bag in ``directory``."""
    return CycleTopics(BagWriter(directory, info, with_truth=False), reference_t_s, reference_poses)


def _number(value: float | None) -> str:
    """A value of ``/diagnostics``: the number's ``repr``, empty when there is none."""
    return "" if value is None else repr(value)


def _float(value: float | None) -> float:
    """A field of a message: NaN where the row has no value (a controller that reports none)."""
    return math.nan if value is None else value
