"""What the simulator drives: a controller that turns the measured pose into a command at
each sample, with the reference it needs.

Any object with the :class:`Tracker` interface can be simulated; :class:`MacTracking` adapts
:class:`~mactrack.controller.MacController`, and :mod:`mactrack.peers` holds the controllers
it is compared with.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from mactrack.config import Config
from mactrack.controller import MacController
from mactrack.paths import ReferencePath, path_from_config

FloatArray = NDArray[np.float64]


class Tracker(Protocol):
    """A path-tracking controller as the simulator sees it."""

    #: Name used in reports, e.g. ``"mac"``.
    label: str
    #: Whether the controller is told the true ``eta(kT)`` at every sample.
    wants_eta: bool

    def reset(self) -> None:
        """Forgets all state, before a new run."""

    def command(
        self,
        k: int,
        pose: FloatArray,
        eta: float | None,
        odometry: tuple[float, float] | None = None,
        imu: tuple[float, float, float] | None = None,
    ) -> tuple[float, float]:
        """The command ``(v, w)`` at sample ``k`` from the measured ``pose``; ``odometry`` is
        the ``(v, w)`` the wheel encoders measured over the last period, ``imu`` the IMU's
        means ``(gyro_z, accel_x, accel_y)`` over it, when the robot has them (a controller
        may ignore either)."""

    @property
    def last_status(self) -> str:
        """How the last command's computation ended: ``"converged"`` when it succeeded."""

    @property
    def last_eta(self) -> float:
        """The skid velocity the last command assumed [m/s] (0 if it assumes none)."""

    @property
    def last_eta_rate(self) -> float:
        """The rate of change of that skid velocity [m/s^2] (0 if it assumes none)."""

    @property
    def last_solve(self) -> tuple[int, float]:
        """``(iterations, residual)`` of the last command's solve (``(0, 0.0)`` for a
        closed-form law, which solves nothing)."""


class MacTracking:
    """:class:`MacController` on a reference path: at sample ``k`` it is given the reference
    poses at ``(k + sigma - 1) T`` and ``(k + sigma) T``, tabulated once."""

    def __init__(
        self, controller: MacController, path: ReferencePath, steps: int, label: str = "mac"
    ) -> None:
        self.controller = controller
        self.label = label
        self.wants_eta = controller.skid == "known"
        sigma = controller.sigma
        times = np.arange(steps + sigma + 1) * controller.T
        # one contiguous array per sample, made once: the step reads them in place
        self._reference = list(np.ascontiguousarray(path.pose(times)))
        self._offset = sigma - 1

    @classmethod
    def from_config(cls, config: Config, label: str = "mac") -> MacTracking:
        """The controller and path of a configuration."""
        return cls(MacController.from_config(config), path_from_config(config), config.steps, label)

    def reset(self) -> None:
        self.controller.reset()

    def command(
        self,
        k: int,
        pose: FloatArray,
        eta: float | None,
        odometry: tuple[float, float] | None = None,
        imu: tuple[float, float, float] | None = None,
    ) -> tuple[float, float]:
        i = k + self._offset
        return self.controller.step(
            pose, self._reference[i], self._reference[i + 1], eta, odometry, imu=imu
        )

    @property
    def last_status(self) -> str:
        report = self.controller.last_report
        return report.status if report is not None else "converged"

    @property
    def last_eta(self) -> float:
        skid = self.controller.last_skid
        return skid[0] if skid is not None else 0.0

    @property
    def last_eta_rate(self) -> float:
        skid = self.controller.last_skid
        return skid[1] if skid is not None else 0.0

    @property
    def last_solve(self) -> tuple[int, float]:
        report = self.controller.last_report
        return (report.iterations, report.residual) if report is not None else (0, 0.0)
