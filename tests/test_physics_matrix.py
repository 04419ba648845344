"""The wider physics check: robot variants that stand and yield as built, the cases it
crosses, and what it calls lost and worse."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="MuJoCo comes with the physics extra")

from test_physics import normal_forces  # noqa: E402

from mactrack.config import config_from_dict  # noqa: E402
from mactrack.errors import ConfigError  # noqa: E402
from mactrack.experiments import Job, Run, run_jobs  # noqa: E402
from mactrack.paths import path_from_config  # noqa: E402
from mactrack.physics import MujocoPlant, RobotBuild, robot_mjcf  # noqa: E402
from mactrack.physics.matrix import (  # noqa: E402
    MATRIX_PATHS,
    REST_HEADING_OFF_DEG,
    ROBOT_VARIANTS,
    MatrixCase,
    matrix_cases,
    matrix_jobs,
    verdicts,
)

VARIANTS = {variant.name: variant for variant in ROBOT_VARIANTS}


def _standing(variant_name: str) -> MujocoPlant:
    variant = VARIANTS[variant_name]
    config = config_from_dict({"robot": dict(variant.robot)})
    plant = MujocoPlant(config, 0.5, variant.build)
    plant.place(np.zeros(3))
    return plant


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_each_variant_stands_on_its_tyres_by_the_lever_rule(name: str) -> None:
    plant = _standing(name)
    normal = normal_forces(plant)
    weight = plant.build.total_mass_kg * 9.81
    assert normal["tyres"] + normal["caster"] == pytest.approx(weight, rel=1e-3)
    # the chassis' weight splits between axle and caster by its centre of mass' position
    com, caster = plant.build.com_ahead_m(plant.robot), plant.build.caster_offset_m
    chassis_on_axle = plant.build.body_mass_kg * (caster - com) / caster
    expected = (chassis_on_axle + 2.0 * plant.build.wheel_mass_kg) / plant.build.total_mass_kg
    assert normal["tyres"] / weight == pytest.approx(expected, abs=2e-3)
    np.testing.assert_allclose(plant.pose(), np.zeros(3), atol=1e-3)


def test_the_variants_span_mass_centre_of_mass_lag_and_softness() -> None:
    builds = [variant.build for variant in ROBOT_VARIANTS]
    robots = [config_from_dict({"robot": dict(v.robot)}).robot for v in ROBOT_VARIANTS]
    coms = [b.com_ahead_m(r) for b, r in zip(builds, robots, strict=True)]
    assert min(coms) < 0.0 < max(coms)
    lags = [b.speed_loop_time_constant_s for b in builds]
    assert min(lags) == pytest.approx(0.02) and max(lags) == pytest.approx(0.06)
    assert len({b.total_mass_kg for b in builds}) == len(builds)
    assert max(b.contact_time_constant_s for b in builds) > RobotBuild().contact_time_constant_s


def test_a_softer_contact_sinks_the_tyres_deeper() -> None:
    config = config_from_dict({})
    depth = {}
    for time_constant in (0.02, 0.06):
        plant = MujocoPlant(config, 0.5, RobotBuild(contact_time_constant_s=time_constant))
        plant.place(np.zeros(3))
        data, model = plant.data, plant.model
        names = [
            model.geom(contact.geom1).name + model.geom(contact.geom2).name
            for contact in data.contact[: data.ncon]
        ]
        tyres = [data.contact[i].dist for i, name in enumerate(names) if "tyre" in name]
        depth[time_constant] = -min(tyres)
    assert depth[0.06] > 2.0 * depth[0.02] > 0.0


def test_a_build_that_cannot_stand_names_the_key() -> None:
    robot = config_from_dict({}).robot
    with pytest.raises(ConfigError, match="caster_offset_m"):
        robot_mjcf(robot, RobotBuild(com_offset_m=0.05, caster_offset_m=-0.2), 1.0)
    with pytest.raises(ConfigError, match="caster_offset_m"):
        RobotBuild(caster_offset_m=0.0)
    with pytest.raises(ConfigError, match="com_offset_m"):
        RobotBuild(com_offset_m=math.nan)
    with pytest.raises(ConfigError, match="contact_time_constant_s"):
        RobotBuild(contact_time_constant_s=0.005)


def test_the_cases_cross_robots_paths_starts_floors_and_noise() -> None:
    cases = matrix_cases()
    assert len(cases) == len(ROBOT_VARIANTS) * len(MATRIX_PATHS) * 2 * 4 * 2
    assert len({case.name for case in cases}) == len(cases)
    assert {case.friction for case in cases} == {1.0, 0.3, 0.1, 0.05}


@pytest.mark.parametrize("rolling", [False, True])
def test_a_case_starts_on_the_path_at_rest_off_its_heading_or_rolling_on_it(rolling: bool) -> None:
    case = MatrixCase(VARIANTS["heavy-rear"], "circle-1m", rolling, 0.3, "on")
    config = case.config(told=False)
    heading = path_from_config(config).pose(0.0)[2]
    off = 0.0 if rolling else REST_HEADING_OFF_DEG
    assert config.sim.start_heading_deg == pytest.approx(math.degrees(heading) - off)
    assert config.sensors.position_noise == 0.005
    told = case.config(told=True).robot
    assert told.wheel_time_constant == pytest.approx(0.06) and told.friction == 0.3
    assert config.robot.wheel_time_constant is None and config.robot.friction is None


def _row(case: str, controller: str, noise: str, rms: float, worst: float) -> Run:
    row: dict[str, Any] = {
        "case": case,
        "controller": controller,
        "parameters": {"noise": noise},
        "rms_pos_settled": rms,
        "max_pos_settled": worst,
    }
    return Run(None, None, row)  # type: ignore[arg-type]


def test_lost_means_more_than_a_decimetre_and_worse_means_beyond_the_tolerance() -> None:
    found = verdicts(
        [
            _row("a", "mac-ignore", "off", 1e-3, 0.05),
            _row("a", "mac-estimate", "off", 1.06e-3, 0.11),
            _row("b", "mac-ignore", "on", 4e-3, 0.01),
            _row("b", "mac-estimate", "on", 4.25e-3, math.nan),
            _row("c", "mac-ignore", "on", 0.5, 1.0),
            _row("c", "mac-estimate", "on", 0.9, 1.5),
        ]
    )
    a, b, c = found
    assert (a.ignore_lost, a.estimate_lost, a.estimate_worse) == (False, True, True)
    assert (b.ignore_lost, b.estimate_lost, b.estimate_worse) == (False, True, False)
    assert (c.ignore_lost, c.estimate_lost, c.estimate_worse) == (True, True, False)


def test_a_light_robot_from_rest_on_a_good_floor_is_held_by_both_modes() -> None:
    case = MatrixCase(VARIANTS["light-front"], "fig8-40s", False, 1.0, "off")
    jobs: list[Job] = matrix_jobs([case])
    (verdict,) = verdicts(list(run_jobs(jobs)))
    assert not verdict.ignore_lost and not verdict.estimate_lost
    assert not verdict.estimate_worse
