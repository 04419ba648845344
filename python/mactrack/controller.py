"""The MAC controller, built from keywords or from a configuration.

:class:`MacController` is the Rust core's controller (``mactrack._core.MacController``: the
law of seed §4 with its skid source) plus :meth:`MacController.from_config`. Its keywords are
the controller settings of the Rust settings owner (:func:`mactrack.settings_schema`), the
same names as the ``[robot]``, ``[controller]`` and ``[estimator]`` keys of a configuration.
"""

from __future__ import annotations

import inspect
from typing import Any

from mactrack._core import MacController as _CoreMacController
from mactrack.config import SETTINGS_SCHEMA, Config, controller_settings


def _keyword_table() -> str:
    """One line per keyword: name, default, unit and what it does."""
    lines = []
    for name, entry in SETTINGS_SCHEMA.items():
        unit = f" [{entry['unit']}]" if entry["unit"] else ""
        doc = " ".join(entry["doc"].split())
        lines.append(f"    {name} = {entry['default']!r}{unit}: {doc}")
    return "\n".join(lines)


class MacController(_CoreMacController):
    """The MAC path-tracking controller (seed §4) for the skidding unicycle of eq. 6.

    ``step(pose, reference_now, reference_next, eta=None, odometry=None, has_position=True)
    -> (v, w)`` runs one control step: ``pose`` is the measured ``[x, y, theta]`` of H,
    ``reference_next`` the reference pose at ``(k + sigma) T`` when the command takes effect,
    ``reference_now`` the one a step before (docs/LAW.md).

    Every keyword is a setting with its unit, default and range (a bad value raises
    ValueError naming it, an unknown one TypeError)::

    {keywords}
    """

    @classmethod
    def from_config(cls, config: Config) -> MacController:
        """A controller with the ``[robot]``, ``[controller]`` and ``[estimator]`` settings."""
        return cls(**controller_arguments(config))


MacController.__doc__ = (MacController.__doc__ or "").replace(
    "{keywords}", _keyword_table().strip()
)
MacController.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
    [
        inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=entry["default"])
        for name, entry in SETTINGS_SCHEMA.items()
    ]
)


def controller_arguments(config: Config) -> dict[str, Any]:
    """The keyword arguments of :class:`MacController` that a configuration describes: its
    controller settings, with the estimator's measurement noise taken from ``[sensors]`` when
    ``[estimator]`` leaves it out (without either, the estimator learns it from the poses), and
    the IMU's from ``[sensors.imu]``."""
    arguments = controller_settings(config)
    sensors = config.sensors
    if sensors is not None:
        if arguments["position_noise"] is None and sensors.position_noise > 0:
            arguments["position_noise"] = sensors.position_noise
        if arguments["heading_noise_deg"] is None and sensors.heading_noise_deg > 0:
            arguments["heading_noise_deg"] = sensors.heading_noise_deg
        imu = sensors.imu
        if imu is not None:
            for key in ("gyro_noise", "accel_noise"):
                if arguments[key] is None and getattr(imu, key) > 0:
                    arguments[key] = getattr(imu, key)
    return arguments
