"""The ``[physics]`` section of a Monte Carlo study (docs/montecarlo.md): the MuJoCo robot and
floor its runs use. A study with this section runs each draw on the physics
(:func:`~mactrack.physics.loop.simulate_physics`) instead of the kinematic plant.

Its keys, each of them but ``case`` one a ``[randomize]`` key ``physics.<key>`` may draw:

- ``case``: a case of :data:`~mactrack.physics.cases.PHYSICS_CASES`, whose configuration is the
  study's base (the file's sections change it) and whose start is the default;
- ``friction``: the floor's Coulomb friction (default 1.0);
- ``rolling_start``: start moving at the reference speeds of ``t = 0`` (default: at rest, or
  the case's start);
- every field of :class:`~mactrack.physics.build.RobotBuild` by its name, with its unit in the
  name: ``body_mass_kg``, ``com_offset_m``, ``speed_loop_time_constant_s`` (the wheels' lag),
  ``contact_time_constant_s`` (the tyres' softness), ... (default: the build's).

The geometry (``wheel_radius``, ``axle_length``, ``c``) stays in ``[robot]``: the model and the
controller share it. ``mactrack physics --config`` reads a file with this section
(:func:`load_world_config`): a Monte Carlo run written out replays there.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from mactrack.config import Config, config_from_dict, load_config
from mactrack.errors import ConfigError
from mactrack.physics.build import RobotBuild, robot_mjcf
from mactrack.physics.cases import PHYSICS_CASES
from mactrack.physics.loop import simulate_physics
from mactrack.physics.sweep import skid_metrics
from mactrack.sim import SimResult

#: The keys of :class:`RobotBuild` a ``[physics]`` section may set.
BUILD_KEYS = tuple(f.name for f in fields(RobotBuild))
#: The keys of a world, each drawn as ``physics.<key>`` (``[physics]`` has ``case`` besides).
WORLD_KEYS = ("friction", "rolling_start", *BUILD_KEYS)
#: What a physics run adds to its row beyond the metrics of docs/scenarios.md: the skid the
#: contacts produced (seed eq. 5) [m/s], as :func:`~mactrack.physics.sweep.skid_metrics`.
SKID_ROW_METRICS = ("rms_eta_settled", "max_abs_eta", "rms_eta_error_settled")


@dataclass(frozen=True)
class PhysicsWorld:
    """The floor and the robot's build of a physics run, and how it starts."""

    #: The floor's Coulomb friction (> 0).
    friction: float = 1.0
    #: Start moving at the reference speeds of ``t = 0`` (else at rest).
    rolling_start: bool = False
    build: RobotBuild = field(default_factory=RobotBuild)

    def simulate(self, config: Config) -> SimResult:
        """The run of ``config``'s MAC controller on this floor and robot."""
        return simulate_physics(
            config, self.friction, build=self.build, rolling_start=self.rolling_start
        )

    def to_dict(self) -> dict[str, Any]:
        """The ``[physics]`` table :func:`world_from_dict` reads back."""
        table: dict[str, Any] = {"friction": self.friction, "rolling_start": self.rolling_start}
        for key in BUILD_KEYS:
            value = getattr(self.build, key)
            if value is not None:
                table[key] = list(value) if isinstance(value, tuple) else value
        return table


def run_metrics(config: Config, world: PhysicsWorld) -> dict[str, Any]:
    """The metrics of ``config``'s run in ``world``: those of docs/scenarios.md and
    :data:`SKID_ROW_METRICS`."""
    result = world.simulate(config)
    return {**result.metrics, **skid_metrics(result)}


def resolve_case(data: Mapping[str, Any]) -> dict[str, Any]:
    """TOML-shaped study data (with a ``[physics]`` table) with ``physics.case`` resolved: the
    case's configuration changed by the data's sections, and ``[physics]`` without ``case``,
    starting as the case does unless it says ``rolling_start``. Data without a case comes back
    as it is."""
    physics = data.get("physics")
    if not isinstance(physics, Mapping):
        raise ConfigError(f"[physics] must be a table of keys, got {physics!r}")
    if "case" not in physics:
        return dict(data)
    name = physics["case"]
    if name not in PHYSICS_CASES:
        raise ConfigError(f"physics.case = {name!r}: expected one of {', '.join(PHYSICS_CASES)}")
    case = PHYSICS_CASES[name]
    changes = {section: keys for section, keys in data.items() if section != "physics"}
    for section, keys in changes.items():
        if not isinstance(keys, Mapping):
            raise ConfigError(f"[{section}] must be a table of keys, got {keys!r}")
    resolved = case.config().with_changes(changes).to_dict()
    world = {key: value for key, value in physics.items() if key != "case"}
    resolved["physics"] = {"rolling_start": case.rolling_start, **world}
    return resolved


def world_from_dict(raw: Mapping[str, Any], config: Config) -> PhysicsWorld:
    """The world of a ``[physics]`` table (``case`` resolved, :func:`resolve_case`), checked
    against ``config``: the robot must stand on its contacts with ``[robot]``'s geometry, and
    ``controller.T`` must be a whole number of physics timesteps. Errors name the key."""
    unknown = sorted(set(raw) - set(WORLD_KEYS))
    if unknown:
        raise ConfigError(
            f"unknown key physics.{unknown[0]}: expected case or one of {', '.join(WORLD_KEYS)}"
        )
    rolling_start = raw.get("rolling_start", False)
    if not isinstance(rolling_start, bool):
        raise ConfigError(f"physics.rolling_start = {rolling_start!r}: expected true or false")
    build: dict[str, Any] = {
        key: tuple(value) if isinstance(value, list) else value
        for key, value in raw.items()
        if key in BUILD_KEYS
    }
    try:
        world = PhysicsWorld(
            friction=raw.get("friction", PhysicsWorld.friction),
            rolling_start=rolling_start,
            build=RobotBuild(**build),
        )
        robot_mjcf(config.robot, world.build, world.friction)
        world.build.substeps(config.controller.T)
    except ConfigError as error:
        raise ConfigError(f"physics.{error}") from None
    return world


def load_world_config(path: Path) -> tuple[Config, PhysicsWorld | None]:
    """A configuration file and its ``[physics]`` world (None without the section), each
    checked as :func:`mactrack.load_config` and :func:`world_from_dict` check them."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError):
        data = {}  # the loader says what is wrong with the file
    if "physics" not in data:
        return load_config(path), None
    data = resolve_case(data)
    config = config_from_dict(
        {section: keys for section, keys in data.items() if section != "physics"},
        base_dir=path.parent,
        source=path.resolve(),
    )
    return config, world_from_dict(data["physics"], config)
