"""A mactrack bag read back (with rosbags' reader) as the series its figures draw."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import Stores, get_typestore

from mactrack.bag.writer import BagInfo
from mactrack.errors import ConfigError
from mactrack.kinematics import wheel_speeds
from mactrack.series import FloatArray, RunSeries, reference_speed

#: The topics the figures read.
_READ = ("/mactrack/pose", "/mactrack/truth", "/mactrack/reference", "/cmd_vel", "/mactrack/skid")


def planar_yaw(orientation: Any) -> float:
    """The rotation about z of a ``geometry_msgs/Quaternion`` [rad] (a planar pose)."""
    return 2.0 * math.atan2(orientation.z, orientation.w)


def read_rows(
    directory: Path,
    topics: Sequence[str],
    values: Callable[[str, Any], tuple[float, ...]],
) -> tuple[BagInfo, dict[str, list[tuple[float, ...]]]]:
    """The bag's info and, by topic, each message of ``topics`` as ``(stamp [s],
    *values(topic, message))``; a bag that cannot be read is a ConfigError naming it."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    rows: dict[str, list[tuple[float, ...]]] = {topic: [] for topic in topics}
    try:
        with Reader(directory) as reader:
            info = BagInfo.from_custom_data(reader.storage.metadata.custom or {})
            wanted = [c for c in reader.connections if c.topic in rows]
            for connection, _, raw in reader.messages(connections=wanted):
                message: Any = typestore.deserialize_cdr(raw, connection.msgtype)
                stamp = message.header.stamp
                t_s = stamp.sec + stamp.nanosec * 1e-9
                rows[connection.topic].append((t_s, *values(connection.topic, message)))
    except (ReaderError, FileNotFoundError) as error:
        raise ConfigError(
            f"bag {str(directory)!r}: cannot read it ({error}); expected a ROS 2 bag directory "
            "with metadata.yaml"
        ) from None
    return info, rows


def read_bag(directory: str | Path) -> RunSeries:
    """The series of the bag in ``directory``: the true pose when the bag has
    ``/mactrack/truth`` (a simulation), else the pose the controller used; the wheel speeds of
    ``/cmd_vel`` when the bag says the wheels, the reference's speed from its poses."""
    directory = Path(directory)
    info, rows = read_rows(directory, _READ, _values)
    truth = bool(rows["/mactrack/truth"])
    poses = _array(rows["/mactrack/truth" if truth else "/mactrack/pose"], 4)
    reference = _array(rows["/mactrack/reference"], 4)
    commands = _array(rows["/cmd_vel"], 3)
    skid = _array(rows["/mactrack/skid"], 4)
    if len(poses) == 0 or len(reference) != len(poses):
        raise ConfigError(
            f"bag {str(directory)!r}: {len(poses)} poses and {len(reference)} reference poses; "
            "expected a mactrack bag with one of each per cycle"
        )
    start_s = float(poses[0, 0])
    t_s = poses[:, 0] - start_s
    wheels = None
    if info.wheel_radius_m is not None and info.axle_length_m is not None:
        left, right = wheel_speeds(
            commands[:, 1], commands[:, 2], info.wheel_radius_m, info.axle_length_m
        )
        wheels = np.column_stack((left, right))
    return RunSeries(
        label=info.label,
        name=info.name,
        t_s=t_s,
        pose=poses[:, 1:],
        pose_is_true=truth,
        reference=reference[:, 1:],
        command_t_s=commands[:, 0] - start_s,
        command=commands[:, 1:],
        eta_used=skid[:, 1],
        eta_true=_true_eta(poses[:, 0], skid) if truth else None,
        v_max_m_s=info.v_max_m_s,
        w_max_rad_s=info.w_max_rad_s,
        settle_time_s=info.settle_time_s,
        wheel_speeds=wheels,
        wheel_speed_max_rad_s=info.wheel_speed_max_rad_s,
        crab=info.crab,
        reference_speed_m_s=reference_speed(t_s, reference[:, 1:]),
    )


def _values(topic: str, message: Any) -> tuple[float, ...]:
    if topic == "/cmd_vel":
        return message.twist.linear.x, message.twist.angular.z
    if topic == "/mactrack/skid":
        return message.vector.x, message.vector.y, message.vector.z
    pose = message.pose
    return pose.position.x, pose.position.y, planar_yaw(pose.orientation)


def _array(rows: list[tuple[float, ...]], columns: int) -> FloatArray:
    return np.array(rows, dtype=float).reshape(len(rows), columns)


def _true_eta(sample_t: FloatArray, skid: FloatArray) -> FloatArray:
    """The true skid at the sample times: the skid messages' z, which the last sample (after
    the last command) has none of."""
    eta = np.full(len(sample_t), math.nan)
    eta[: len(skid)] = skid[:, 3]
    return eta
