"""The wider physics check: robots unlike the default build, paths, starts, floors and sensors
crossed, each case run with MAC ignoring the skid and estimating it.

A case is a robot variant (:data:`ROBOT_VARIANTS`: mass, centre of mass ahead of or behind the
axle, wheel-speed loop of 20-60 ms, contact softness), a path (:data:`MATRIX_PATHS`), a start
(at rest 15 deg off the path, or rolling on it at its speeds), a floor friction and a sensor
noise. The controllers get the robot's geometry only (``wheel_radius``, ``axle_length``,
``c``) and every other setting at its default, or, ``told``, also the wheels' lag
(``[robot] wheel_time_constant``) and the floor's friction (``[robot] friction``). A run is
lost when the error of H exceeds :data:`LOST_ERROR_M` after the settle time; estimating is worse
than ignoring when its ``rms_pos_settled`` exceeds ignoring's by more than
:data:`WORSE_TOLERANCE_M` (0.05 mm noise-free, 0.3 mm noisy).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any

from mactrack.config import Config, config_from_dict
from mactrack.experiments import Job, Run, controller
from mactrack.paths import path_from_config
from mactrack.physics.build import RobotBuild
from mactrack.physics.report import path_demand
from mactrack.physics.sweep import DEFAULT_FRICTIONS, floor_metrics, floor_simulator

#: Error of H after the settle time beyond which a run has lost the path [m].
LOST_ERROR_M = 0.1
#: How much more error than ignoring the skid estimating it may leave, noise-free and with
#: the noisy sensors of :data:`SENSOR_NOISE` [m].
WORSE_TOLERANCE_M = {"off": 0.05e-3, "on": 0.3e-3}
#: The sensors of a case: noise-free, or a 5 mm position fix and a 0.5 deg heading.
SENSOR_NOISE: Mapping[str, Mapping[str, float]] = {
    "off": {"position_noise": 0.0, "heading_noise_deg": 0.0},
    "on": {"position_noise": 0.005, "heading_noise_deg": 0.5},
}
#: How far off the path's heading a start at rest points [deg].
REST_HEADING_OFF_DEG = 15.0
#: How long each run lasts and when its error starts to count [s].
DURATION_S = 60.0
SETTLE_TIME_S = 10.0
#: The controllers of each case: MAC's two skid modes.
MATRIX_CONTROLLERS = ("mac-ignore", "mac-estimate")


@dataclass(frozen=True)
class RobotVariant:
    """A robot of the check: its physics and the ``[robot]`` geometry the controller is given."""

    name: str
    #: One line for the report.
    description: str
    build: RobotBuild
    #: ``[robot]`` keys of the configuration (the controller's and the model's geometry).
    robot: Mapping[str, float]


#: The robots of the check, none of them the default build of ``mactrack physics``.
ROBOT_VARIANTS: tuple[RobotVariant, ...] = (
    RobotVariant(
        "heavy-rear",
        "10 kg, centre of mass 5 cm behind the axle, caster behind, 60 ms wheel loops",
        RobotBuild(
            body_mass_kg=10.0,
            body_inertia_kg_m2=(0.0616, 0.1134, 0.1644),
            com_offset_m=-0.05,
            caster_offset_m=-0.25,
            wheel_torque_max_nm=1.0,
            speed_loop_time_constant_s=0.06,
        ),
        {"wheel_radius": 0.05, "axle_length": 0.30, "c": 0.10},
    ),
    RobotVariant(
        "light-front",
        "5 kg, centre of mass 12 cm ahead, 20 ms wheel loops",
        RobotBuild(
            body_mass_kg=5.0,
            body_inertia_kg_m2=(0.0308, 0.0567, 0.0822),
            com_offset_m=0.12,
            caster_offset_m=0.25,
            wheel_torque_max_nm=0.4,
            speed_loop_time_constant_s=0.02,
        ),
        {"wheel_radius": 0.05, "axle_length": 0.30, "c": 0.10},
    ),
    RobotVariant(
        "soft-tyres",
        "8 kg, larger wheels, soft contact (60 ms), 40 ms wheel loops",
        RobotBuild(contact_time_constant_s=0.06, speed_loop_time_constant_s=0.04),
        {"wheel_radius": 0.08, "axle_length": 0.42, "c": 0.10},
    ),
)

#: The paths of the check: ``[path]`` tables.
MATRIX_PATHS: Mapping[str, Mapping[str, Any]] = {
    "fig8-40s": {"kind": "figure8", "size": 2.0, "period": 40.0},
    "fig8-24s": {"kind": "figure8", "size": 2.0, "period": 24.0},
    "circle-1m": {"kind": "circle", "size": 1.0, "period": 2.0 * math.pi / 0.35},
}


@dataclass(frozen=True)
class MatrixCase:
    """One cell of the check."""

    variant: RobotVariant
    path: str
    rolling_start: bool
    friction: float
    noise: str

    @property
    def name(self) -> str:
        start = "rolling" if self.rolling_start else "rest"
        return f"{self.variant.name}/{self.path}/{start}/mu{self.friction:g}/noise-{self.noise}"

    def config(self, told: bool) -> Config:
        """The case's configuration; ``told`` adds the wheels' lag and the floor's friction."""
        robot = dict(self.variant.robot)
        if told:
            robot["wheel_time_constant"] = self.variant.build.speed_loop_time_constant_s
            robot["friction"] = self.friction
        table = {
            "robot": robot,
            "path": dict(MATRIX_PATHS[self.path]),
            "sensors": {**SENSOR_NOISE[self.noise], "seed": 1},
            "sim": {"duration": DURATION_S, "start": [0.0, 0.0], "start_heading_deg": 0.0},
            "metrics": {"settle_time": SETTLE_TIME_S},
        }
        heading = float(path_from_config(config_from_dict(table)).pose(0.0)[2])
        off = 0.0 if self.rolling_start else REST_HEADING_OFF_DEG
        table["sim"]["start_heading_deg"] = math.degrees(heading) - off
        return config_from_dict(table)

    def grip_share(self) -> float:
        """The largest acceleration the path asks of C over what the tyres give on this floor:
        above 1 no controller can hold the path at its own timing."""
        config = self.config(told=False)
        demand = path_demand(config).com_acceleration_m_s2
        return demand / self.variant.build.grip_acceleration(config.robot, self.friction)


def matrix_cases(
    variants: Sequence[RobotVariant] = ROBOT_VARIANTS,
    paths: Iterable[str] = tuple(MATRIX_PATHS),
    frictions: Sequence[float] = DEFAULT_FRICTIONS,
    noises: Iterable[str] = tuple(SENSOR_NOISE),
) -> list[MatrixCase]:
    """Every combination, robots outermost."""
    return [
        MatrixCase(variant, path, rolling, friction, noise)
        for variant, path, rolling, friction, noise in product(
            variants, paths, (False, True), frictions, noises
        )
    ]


def matrix_jobs(cases: Sequence[MatrixCase], told: bool = False) -> list[Job]:
    """Each case with each controller of :data:`MATRIX_CONTROLLERS`; rows name the case."""
    factories = {label: controller(label) for label in MATRIX_CONTROLLERS}
    study = "physics-matrix-told" if told else "physics-matrix"
    jobs = []
    for case in cases:
        config = case.config(told)
        build = case.variant.build
        simulator = floor_simulator(case.friction, build, case.rolling_start)
        extra = floor_metrics(build.grip_acceleration(config.robot, case.friction))
        parameters = {"friction": case.friction, "noise": case.noise, "told": told}
        jobs += [
            Job(study, case.name, label, config, factories[label], parameters, simulator, extra)
            for label in MATRIX_CONTROLLERS
        ]
    return jobs


@dataclass(frozen=True)
class Verdict:
    """Both controllers on one case."""

    case: str
    noise: str
    ignore_m: float
    estimate_m: float
    ignore_lost: bool
    estimate_lost: bool

    @property
    def estimate_worse(self) -> bool:
        """Estimating left more error than ignoring, beyond the tolerance (where one of the
        two held the path: two lost runs are not compared)."""
        both_lost = self.ignore_lost and self.estimate_lost
        return not both_lost and self.estimate_m > self.ignore_m + WORSE_TOLERANCE_M[self.noise]


def verdicts(runs: Sequence[Run]) -> list[Verdict]:
    """The runs of :func:`matrix_jobs`, paired by case."""
    by_case: dict[str, dict[str, Mapping[str, Any]]] = {}
    for run in runs:
        by_case.setdefault(run.row["case"], {})[run.row["controller"]] = run.row
    result = []
    for case, rows in by_case.items():
        ignore, estimate = rows["mac-ignore"], rows["mac-estimate"]
        result.append(
            Verdict(
                case,
                ignore["parameters"]["noise"],
                ignore["rms_pos_settled"],
                estimate["rms_pos_settled"],
                run_lost(ignore),
                run_lost(estimate),
            )
        )
    return result


def run_lost(row: Mapping[str, Any]) -> bool:
    """Whether the run of ``row`` lost the path: an error of H above :data:`LOST_ERROR_M` after
    the settle time, or none measured (a run that stopped)."""
    error = row["max_pos_settled"]
    return not (math.isfinite(error) and error <= LOST_ERROR_M)
