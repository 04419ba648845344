"""The MuJoCo robot: its model, the skid its contacts produce, the closed loop, the default
cases and the ``mactrack physics`` command."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

mujoco = pytest.importorskip("mujoco", reason="MuJoCo comes with the physics extra")

from imaging import assert_real_png  # noqa: E402

import mactrack.physics  # noqa: E402
from mactrack.cli import main  # noqa: E402
from mactrack.config import Config, config_from_dict, load_config  # noqa: E402
from mactrack.errors import ConfigError  # noqa: E402
from mactrack.metrics import METRIC_KEYS  # noqa: E402
from mactrack.paths import path_from_config  # noqa: E402
from mactrack.physics import (  # noqa: E402
    PHYSICS_CASES,
    MujocoPlant,
    RobotBuild,
    heading_from_quaternion,
    lateral_skid_velocity,
    path_demand,
    robot_mjcf,
    simulate_physics,
)
from mactrack.physics.plots import plot_skid  # noqa: E402
from mactrack.scenarios import scenario_config  # noqa: E402
from mactrack.tracking import MacTracking  # noqa: E402

SHORT_FIG8 = {
    "path": {"kind": "figure8", "size": 2.0, "period": 40.0},
    "sim": {"duration": 8.0, "start": [0.0, 0.0], "start_heading_deg": 30.0},
    "metrics": {"settle_time": 4.0},
    # as the physics cases: no lateral correction of H on the lagging wheels (README, physics)
    "controller": {"lateral_time_constant": 0.0},
}


def drive(
    friction: float, v: float, w: float, seconds: float, config: Config | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Holds the command ``(v, w)`` from rest; the skid and the pose after each period."""
    plant = MujocoPlant(config or scenario_config("fig8-noslip"), friction)
    plant.place(np.zeros(3))
    eta, poses = [], [plant.pose()]
    for _ in range(int(round(seconds / 0.1))):
        plant.apply(0, (v, w))
        eta.append(plant.skid_velocity())
        poses.append(plant.pose())
    return np.array(eta), np.array(poses)


def normal_forces(plant: MujocoPlant) -> dict[str, float]:
    """The floor's normal force [N] on the two tyres together and on the caster."""
    model, data = plant.model, plant.data
    normal = {"tyres": 0.0, "caster": 0.0}
    for i in range(data.ncon):
        force = np.zeros(6)
        mujoco.mj_contactForce(model, data, i, force)
        names = {model.geom(data.contact[i].geom1).name, model.geom(data.contact[i].geom2).name}
        normal["caster" if "caster" in names else "tyres"] += force[0]
    return normal


# --------------------------------------------------------------------------- the model


def test_model_takes_its_geometry_from_the_robot_section() -> None:
    config = config_from_dict({"robot": {"wheel_radius": 0.06, "axle_length": 0.40, "c": 0.08}})
    build = RobotBuild()
    model = mujoco.MjModel.from_xml_string(robot_mjcf(config.robot, build, 0.3))
    assert model.nu == 2 and model.nq == 7 + 2
    free, hinge = mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_HINGE
    assert list(model.jnt_type) == [free, hinge, hinge]
    for side, y in (("left", 0.20), ("right", -0.20)):
        body = model.body(f"wheel_{side}")
        np.testing.assert_allclose(body.pos, [0.0, y, 0.0], atol=1e-12)
        assert model.geom(f"tyre_{side}").size[0] == pytest.approx(0.06)
        np.testing.assert_allclose(
            model.actuator(f"wheel_{side}").forcerange,
            [-build.wheel_torque_max_nm, build.wheel_torque_max_nm],
        )
    base = model.body("base")
    np.testing.assert_allclose(base.ipos, [0.08, 0.0, build.com_height_m], atol=1e-12)
    assert float(np.sum(model.body_mass)) == pytest.approx(build.total_mass_kg)
    assert model.geom("floor").friction[0] == pytest.approx(0.3)


def test_robot_stands_on_two_tyres_and_a_frictionless_caster() -> None:
    plant = MujocoPlant(scenario_config("fig8-noslip"), friction=0.7)
    plant.place(np.array([1.0, -2.0, math.radians(120.0)]))
    np.testing.assert_allclose(plant.pose(), [1.0, -2.0, math.radians(120.0)], atol=1e-4)
    model, data = plant.model, plant.data
    contacts = {}
    for contact in data.contact[: data.ncon]:
        names = {model.geom(contact.geom1).name, model.geom(contact.geom2).name}
        contacts[(names - {"floor"}).pop()] = contact
    assert set(contacts) == {"tyre_left", "tyre_right", "caster"}
    assert contacts["caster"].dim == 1
    for tyre in ("tyre_left", "tyre_right"):
        assert contacts[tyre].dim == 3
        assert contacts[tyre].friction[0] == pytest.approx(0.7)


def test_grip_comes_from_the_weight_on_the_tyres() -> None:
    config = scenario_config("fig8-noslip")
    plant = MujocoPlant(config, friction=0.5)
    plant.place(np.zeros(3))
    normal = normal_forces(plant)
    build = plant.build
    weight = build.total_mass_kg * 9.81
    assert normal["tyres"] + normal["caster"] == pytest.approx(weight, rel=1e-3)
    share = build.tyre_load_share(config.robot)
    assert normal["tyres"] / weight == pytest.approx(share, abs=1e-3)
    assert share == pytest.approx(0.572, abs=1e-3)
    assert build.grip_acceleration(config.robot, 0.1) == pytest.approx(0.1 * 9.81 * share)


def test_bad_build_and_friction_name_the_argument() -> None:
    robot = scenario_config("fig8-noslip").robot
    with pytest.raises(ConfigError, match="body_mass_kg"):
        RobotBuild(body_mass_kg=0.0)
    with pytest.raises(ConfigError, match="body_inertia_kg_m2"):
        RobotBuild(body_inertia_kg_m2=(0.1, 0.1))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"body_inertia_kg_m2 = \(0.01, 0.02, 0.04\)"):
        RobotBuild(body_inertia_kg_m2=(0.01, 0.02, 0.04))  # no rigid body: 0.04 > 0.01 + 0.02
    with pytest.raises(ConfigError, match="friction"):
        robot_mjcf(robot, RobotBuild(), -0.1)
    with pytest.raises(ConfigError, match="caster_offset_m"):
        robot_mjcf(robot, RobotBuild(caster_offset_m=0.05), 1.0)
    with pytest.raises(ConfigError, match="timestep_s"):
        MujocoPlant(scenario_config("fig8-noslip"), 1.0, RobotBuild(timestep_s=0.003))
    with pytest.raises(ConfigError, match="friction"):
        RobotBuild().grip_acceleration(robot, 0.0)


@settings(max_examples=200, deadline=None)
@given(
    wheel_radius=st.floats(0.02, 0.2),
    wheel_mass_kg=st.floats(0.05, 2.0),
    flat_chassis=st.booleans(),
)
def test_every_wheel_and_a_flat_chassis_build_a_model(
    wheel_radius: float, wheel_mass_kg: float, flat_chassis: bool
) -> None:
    # a thin disc's axial inertia is exactly twice its diametral, a flat plate's normal axis the
    # sum of the other two: the edge of the triangle inequality MuJoCo checks on each body
    robot = config_from_dict({"robot": {"wheel_radius": wheel_radius}}).robot
    inertia = (0.0493, 0.0907, 0.0493 + 0.0907) if flat_chassis else (0.0493, 0.0907, 0.1315)
    build = RobotBuild(
        wheel_mass_kg=wheel_mass_kg, caster_radius_m=0.015, body_inertia_kg_m2=inertia
    )
    model = mujoco.MjModel.from_xml_string(robot_mjcf(robot, build, 1.0))
    wheel = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "wheel_left")
    axial = 0.5 * wheel_mass_kg * wheel_radius**2
    assert model.body_inertia[wheel][1] == pytest.approx(axial, rel=1e-5)


# --------------------------------------------------------------------------- skid measurement


def test_lateral_skid_velocity_is_eq5_positive_to_the_right() -> None:
    # heading east: the robot's right is -y; heading north: its right is +x
    assert lateral_skid_velocity([0.0, -1.0], 0.0) == pytest.approx(1.0)
    assert lateral_skid_velocity([1.0, 0.0], math.pi / 2) == pytest.approx(1.0)
    assert lateral_skid_velocity([2.0, 0.0], 0.0) == pytest.approx(0.0)
    headings = np.array([0.3, -2.0, 3.0])
    forward = np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    np.testing.assert_allclose(lateral_skid_velocity(forward, headings), 0.0, atol=1e-15)
    for heading in (0.0, 1.0, -2.5, math.pi):
        q = [math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]
        assert math.remainder(heading_from_quaternion(q) - heading, 2 * math.pi) == (
            pytest.approx(0.0, abs=1e-12)
        )


def test_high_friction_drives_straight_and_turns_without_skid() -> None:
    eta, poses = drive(1.0, 0.4, 0.0, 3.0)
    assert np.max(np.abs(eta)) < 1e-4
    assert abs(poses[-1, 1]) < 1e-4 and abs(poses[-1, 2]) < 1e-4
    assert poses[-1, 0] == pytest.approx(0.4 * 3.0, rel=0.05)  # less the start from rest

    eta, poses = drive(1.0, 0.3, 0.5, 3.0)
    assert np.max(np.abs(eta[10:])) < 0.003  # contact creep only: a few mm/s
    yaw_rate = (poses[-1, 2] - poses[-11, 2]) / 1.0
    assert yaw_rate == pytest.approx(0.5, rel=0.06)


def test_low_friction_turn_skids_outwards() -> None:
    # a_lat = v w = 1 m/s^2: below the grip of friction 1, above that of 0.05
    # (the tyres carry ~57 % of the weight: limit ~0.28 m/s^2)
    grip, _ = drive(1.0, 0.5, 2.0, 3.0)
    slide, _ = drive(0.05, 0.5, 2.0, 3.0)
    assert np.mean(np.abs(grip[-10:])) < 0.02
    assert np.mean(slide[-10:]) > 0.1  # outwards: to the right of a left turn
    assert np.mean(slide[-10:]) > 10 * np.mean(np.abs(grip[-10:]))


def test_skid_sets_in_at_the_coulomb_limit() -> None:
    # circle of radius 1 m at friction 0.1: the tyres hold ~0.56 m/s^2
    below, _ = drive(0.1, 0.6, 0.6, 3.0)  # 0.36 m/s^2
    above, _ = drive(0.1, 0.8, 0.8, 3.0)  # 0.64 m/s^2
    assert np.mean(below[-10:]) < 0.01
    assert np.mean(above[-10:]) > 0.02


def test_heading_stays_continuous_through_a_spin() -> None:
    _, poses = drive(1.0, 0.0, 2.0, 4.0)
    assert np.all(np.diff(poses[3:, 2]) > 0)
    assert poses[-1, 2] > 2 * math.pi


# --------------------------------------------------------------------------- closed loop


@pytest.mark.parametrize("skid", ["ignore", "estimate"])
def test_short_closed_loop_runs_on_high_friction(skid: str) -> None:
    config = config_from_dict(SHORT_FIG8).with_changes({"controller": {"skid": skid}})
    result = simulate_physics(config, 1.0, MacTracking.from_config(config))
    assert set(METRIC_KEYS) <= set(result.metrics)
    assert result.metrics["solver_failures"] == 0
    np.testing.assert_allclose(result.state[0], [0.0, 0.0, math.radians(30.0)], atol=1e-4)
    assert np.all(np.isfinite(result.eta)) and np.all(np.isfinite(result.eta_used))
    assert result.metrics["max_pos"] < 0.2
    assert result.t[-1] / result.wall_time_s > 10  # faster than real time, with margin
    if skid == "ignore":
        assert np.all(result.eta_used == 0.0)
        assert result.metrics["rms_pos_settled"] < 0.005
    else:
        assert np.any(result.eta_used != 0.0)


def test_sensor_noise_reaches_the_controller_not_the_errors() -> None:
    noisy = dict(SHORT_FIG8, sensors={"position_noise": 0.01, "heading_noise_deg": 1.0, "seed": 3})
    result = simulate_physics(config_from_dict(noisy), 1.0)
    noise = result.measured - result.state
    assert np.std(noise[:, 0]) == pytest.approx(0.01, rel=0.2)
    assert np.std(noise[:, 2]) == pytest.approx(math.radians(1.0), rel=0.2)


class HoldCommand:
    """A tracker that always asks for the same ``(v, w)`` and keeps what it is told."""

    label = "hold"
    wants_eta = False
    last_status = "converged"
    last_eta = 0.0
    last_eta_rate = 0.0
    last_solve = (0, 0.0)

    def __init__(self, v: float, w: float) -> None:
        self.v, self.w = v, w
        self.odometry: list[tuple[float, float] | None] = []

    def reset(self) -> None:
        self.odometry = []

    def command(
        self,
        k: int,
        pose: np.ndarray,
        eta: float | None,
        odometry: tuple[float, float] | None = None,
    ) -> tuple[float, float]:
        self.odometry.append(odometry)
        return self.v, self.w


def test_every_tracker_is_told_the_wheel_odometry() -> None:
    tracker = HoldCommand(0.3, 0.4)
    result = simulate_physics(config_from_dict(SHORT_FIG8), 1.0, tracker)
    assert tracker.odometry[0] is None  # no period behind the first sample
    told = np.array(tracker.odometry[1:])
    assert told.shape == (result.control.shape[0] - 1, 2)
    # after the motors' spin-up the wheels turn nearly as commanded (the P speed loop lags
    # a little under the load of the turn), and the body moves as they say
    np.testing.assert_allclose(told[20:, 0], 0.3, rtol=0.01)
    np.testing.assert_allclose(told[20:, 1], 0.4, rtol=0.06)
    yaw_rate = np.diff(result.state[:, 2]) / 0.1
    np.testing.assert_allclose(told[20:, 1], yaw_rate[20:-1], rtol=0.01)


def test_skid_figure_keeps_the_estimate_legible_beside_a_slide() -> None:
    config = config_from_dict(SHORT_FIG8).with_changes({"controller": {"skid": "estimate"}})
    estimate = simulate_physics(config, 1.0, MacTracking.from_config(config))
    slide = dataclasses.replace(
        estimate,
        label="slides",
        eta=estimate.eta * 1000.0,
        eta_used=np.zeros_like(estimate.eta_used),
    )
    fig = plot_skid([estimate, slide], "test")
    whole, settled = fig.axes[:2]
    after = estimate.t >= config.metrics.settle_time
    largest_mm = 1e3 * max(
        np.max(np.abs(estimate.eta[after])), np.max(np.abs(estimate.eta_used[after[:-1]]))
    )
    assert settled.get_ylim()[1] == pytest.approx(1.2 * largest_mm)
    assert whole.get_ylim()[1] > 500 * largest_mm  # the slide, drawn whole above
    assert len(settled.get_lines()) == 2  # measured and assumed; the slide is off this scale
    assert "left out" in settled.get_title()


# --------------------------------------------------------------------------- the cases


def test_cases_start_where_they_say() -> None:
    assert list(PHYSICS_CASES) == [
        "fig8-flying",
        "fig8-fast-flying",
        "fig8-rest",
        "fig8-fast-noisy",
        "fig8-fast-noisy-imu",
    ]
    assert [name for name, case in PHYSICS_CASES.items() if case.default] == [
        "fig8-flying",
        "fig8-fast-flying",
        "fig8-rest",
    ]
    for name, case in PHYSICS_CASES.items():
        config = case.config()
        assert case.name == name and config.path.kind == "figure8"
        assert case.rolling_start == (name != "fig8-rest")
        heading = math.degrees(float(path_from_config(config).pose(np.zeros(1))[0, 2]))
        if case.rolling_start:  # on the path, along it
            assert config.sim.start_heading_deg == pytest.approx(heading)
        else:  # the seed's start
            assert config.sim.start_heading_deg == pytest.approx(heading - 15.0)


def test_path_demand_of_a_circle_is_the_closed_form() -> None:
    config = config_from_dict(
        {
            "path": {"kind": "circle", "size": 1.5, "period": 12.0},
            "sim": {"duration": 12.0},
            "metrics": {"settle_time": 1.0},
        }
    )
    w = 2.0 * math.pi / 12.0
    demand = path_demand(config)
    assert demand.speed_m_s == pytest.approx(1.5 * w)
    assert demand.turn_rate_rad_s == pytest.approx(w)
    # centripetal v w at H; C, c ahead on the tangent, adds c w^2 backwards along it
    assert demand.com_acceleration_m_s2 == pytest.approx(math.hypot(1.5 * w**2, 0.1 * w**2))


def test_fast_case_is_within_the_robot_and_near_the_grip_of_friction_0_1() -> None:
    config = PHYSICS_CASES["fig8-fast-flying"].config()
    demand = path_demand(config)
    assert demand.speed_m_s < config.robot.v_max and demand.turn_rate_rad_s < config.robot.w_max
    build = RobotBuild()
    assert 0.5 < demand.com_acceleration_m_s2 / build.grip_acceleration(config.robot, 0.1) < 0.7
    assert demand.com_acceleration_m_s2 > build.grip_acceleration(config.robot, 0.05)


@pytest.mark.parametrize("name", ["fig8-flying", "fig8-fast-flying", "fig8-rest"])
def test_estimating_the_skid_beats_ignoring_it_at_friction_0_1(name: str) -> None:
    """Every case, its file free of controller or estimator overrides, from rest included: the
    estimate, with its default settings, leaves less error than ignoring the skid."""
    case = PHYSICS_CASES[name]
    settled = {}
    for skid in ("ignore", "estimate"):
        config = case.config().with_changes({"controller": {"skid": skid}})
        result = simulate_physics(config, 0.1, rolling_start=case.rolling_start)
        assert result.metrics["solver_failures"] == 0
        settled[skid] = result.metrics["rms_pos_settled"]
    # the tyres hold (a creep skid of 1-2 mm/s): a few millimetres, at epsilon's default for a
    # floor of unknown friction
    assert settled["ignore"] < 0.003
    assert settled["estimate"] <= 0.9 * settled["ignore"]


# --------------------------------------------------------------------------- the command


def _write_config(tmp_path: Path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(
        '[path]\nkind = "figure8"\nsize = 2.0\nperiod = 40.0\n'
        "[sim]\nduration = 8.0\nstart = [0.0, 0.0]\nstart_heading_deg = 30.0\n"
        "[metrics]\nsettle_time = 4.0\n",
        encoding="utf-8",
    )
    return path


def test_command_writes_rows_and_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main(
        [
            "physics",
            "--friction",
            "0.3",
            "--config",
            str(_write_config(tmp_path)),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    progress = [line for line in capsys.readouterr().out.splitlines() if line.startswith("short ")]
    assert len(progress) == 3
    rows = json.loads((out / "physics.json").read_text(encoding="utf-8"))
    assert [(r["experiment"], r["case"], r["parameters"], r["controller"]) for r in rows] == [
        ("physics", "short", {"friction": 0.3}, "mac-ignore"),
        ("physics", "short", {"friction": 0.3}, "mac-estimate"),
        ("physics", "short", {"friction": 0.3}, "kanayama"),
    ]
    for row in rows:
        assert set(METRIC_KEYS) <= set(row)
        assert row["realtime_factor"] > 1.0
        assert math.isfinite(row["rms_eta_settled"])
        assert row["grip_acceleration"] == pytest.approx(0.3 * 9.81 * 0.572, rel=1e-3)
    for stem in ("path", "skid"):
        assert_real_png(out / f"physics-{stem}-short-mu0.3.png")
    table = (out / "physics.md").read_text(encoding="utf-8")
    assert table.startswith("**short**: the path asks for up to 0.44 m/s")
    assert "| 0.3 | 1.68 | mac-ignore |" in table and table.count("\n| 0.3 |") == 3
    assert "| saturated [%] | rms_dw [rad/s^2] |" in table


def test_command_rejects_a_bad_friction(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["physics", "--friction", "-1"])
    assert exit_info.value.code == 2
    assert "--friction" in capsys.readouterr().err


def test_command_rejects_a_bad_case_and_a_start_the_cases_fix(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["physics", "--case", "fig8-ice", "--out", str(tmp_path)]) == 2
    assert "--case 'fig8-ice': expected one of fig8-flying" in capsys.readouterr().err
    assert main(["physics", "--rolling-start", "--out", str(tmp_path)]) == 2
    assert "--rolling-start" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        main(["physics", "--case", "fig8-rest", "--config", "x.toml"])
    assert exit_info.value.code == 2
    assert "--config" in capsys.readouterr().err


# --------------------------------------------------------------------------- traction timing


def test_the_fast_figure_eight_timed_by_the_traction_holds_on_friction_0_05() -> None:
    """fig8-fast-flying slides off a floor of friction 0.05 in its own timing (docs/physics.md);
    re-timed by the traction for that floor (``path.timing = "traction"``, ``robot.friction =
    0.05``) it keeps within grip_share of the grip and MAC follows it to within 10 mm across."""
    config = load_config(Path(mactrack.physics.__file__).with_name("fig8-fast-traction.toml"))
    assert config.path.timing == "traction" and config.robot.friction == 0.05
    own = PHYSICS_CASES["fig8-fast-flying"].config()
    assert (config.path.size, config.path.period) == (own.path.size, own.path.period)
    result = simulate_physics(config, 0.05, rolling_start=True)
    metrics = result.metrics
    assert metrics["solver_failures"] == 0
    assert metrics["rms_cross_track_settled"] <= 0.010
    # slower than the 24 s it asks for, but not by much
    assert 24.0 < metrics["lap_time"] < 32.0
