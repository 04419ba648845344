"""Path tracking where skid comes out of contact physics (MuJoCo) instead of being an input.

The seed models skid as a velocity ``eta(t)`` that violates the nonholonomic constraint (eq.
5-6). Here a rigid-body robot with driven wheels and a caster runs on a floor of given
Coulomb friction; whatever lateral sliding the contacts produce is measured as eq. 5 and set
against what the controllers assumed. Needs the ``physics`` extra (``mujoco``).

- :class:`RobotBuild`, :func:`robot_mjcf`: the robot's model (:mod:`.build`).
- :class:`MujocoPlant`: the simulated robot behind a pose-in, command-out interface.
- :func:`simulate_physics`: one closed-loop run, a :class:`~mactrack.sim.SimResult`.
- :func:`physics_jobs`: the frictions x controllers of ``mactrack physics``.
- :data:`PHYSICS_CASES`: the configurations it runs (:mod:`.cases`).
- :func:`path_demand`, :func:`physics_table`: what a path asks of the tyres, the Markdown table.
"""

from mactrack.physics.build import RobotBuild, robot_mjcf
from mactrack.physics.cases import PHYSICS_CASES, PhysicsCase
from mactrack.physics.loop import simulate_physics
from mactrack.physics.plant import MujocoPlant
from mactrack.physics.report import PathDemand, path_demand, physics_table
from mactrack.physics.skid import heading_from_quaternion, lateral_skid_velocity
from mactrack.physics.sweep import DEFAULT_FRICTIONS, physics_jobs

__all__ = [
    "DEFAULT_FRICTIONS",
    "PHYSICS_CASES",
    "MujocoPlant",
    "PathDemand",
    "PhysicsCase",
    "RobotBuild",
    "heading_from_quaternion",
    "lateral_skid_velocity",
    "path_demand",
    "physics_jobs",
    "physics_table",
    "robot_mjcf",
    "simulate_physics",
]
