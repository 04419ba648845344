"""What ``mactrack physics`` runs by default: configurations (TOML files beside this module,
read by :func:`mactrack.config.load_config` like the scenarios) with the way the robot starts.

- ``fig8-flying``: the standard figure-eight, on the path and at its speeds from ``t = 0``;
- ``fig8-fast-flying``: the same on a 24 s lap, where the skid is 2.7 times larger;
- ``fig8-rest``: the standard figure-eight from the seed's start, at rest and 15 deg off;
- ``fig8-fast-noisy`` and ``fig8-fast-noisy-imu`` (run when named, ``--case``): fig8-fast-flying
  through noisy sensors, without and with an IMU at H.

Beside them, not run by default: ``fig8-fast-traction.toml``, the 24 s figure-eight timed by
the traction for friction 0.05 (``mactrack physics --config`` it, docs/physics.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources

from mactrack.config import Config, load_config


@dataclass(frozen=True)
class PhysicsCase:
    """A configuration file of this package and how the robot starts on it."""

    #: The file's stem, also the case's name in ``physics.json``.
    name: str
    #: Start already moving at the reference speeds of ``t = 0`` (else at rest).
    rolling_start: bool
    #: Among the cases ``mactrack physics`` runs when none is named.
    default: bool = True

    def config(self) -> Config:
        """The case's configuration, validated by the loader."""
        with resources.as_file(resources.files(__package__) / f"{self.name}.toml") as path:
            return load_config(path)


#: Name -> case, in the order reports list them.
PHYSICS_CASES: Mapping[str, PhysicsCase] = {
    case.name: case
    for case in (
        PhysicsCase("fig8-flying", rolling_start=True),
        PhysicsCase("fig8-fast-flying", rolling_start=True),
        PhysicsCase("fig8-rest", rolling_start=False),
        PhysicsCase("fig8-fast-noisy", rolling_start=True, default=False),
        PhysicsCase("fig8-fast-noisy-imu", rolling_start=True, default=False),
    )
}
