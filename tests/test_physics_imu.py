"""The IMU of the MuJoCo robot: MJCF accelerometer and gyro at H, averaged over each period,
against the motion MuJoCo computes (DU ROBO protocol 1.1: yaw rate, body-frame acceleration of
H, gravity removed), and a short noisy closed loop that uses it."""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="MuJoCo comes with the physics extra")

from mactrack.config import config_from_toml  # noqa: E402
from mactrack.physics import PHYSICS_CASES, MujocoPlant, robot_mjcf, simulate_physics  # noqa: E402
from mactrack.physics.skid import heading_from_quaternion  # noqa: E402

WITH_IMU = """
[path]
kind = "figure8"
[sensors]
position_noise = 0.0
heading_noise_deg = 0.0
[sensors.imu]
"""


def test_the_model_carries_the_imu_only_when_the_robot_has_one() -> None:
    config = config_from_toml(WITH_IMU)
    with_imu = robot_mjcf(config.robot, MujocoPlant(config, 1.0).build, 1.0, imu=True)
    assert '<accelerometer name="imu_accel" site="imu"/>' in with_imu
    assert '<gyro name="imu_gyro" site="imu"/>' in with_imu
    plain = MujocoPlant(config_from_toml('[path]\nkind = "figure8"\n'), 1.0)
    plain.place(np.array([0.0, 0.0, 0.0]))
    plain.apply(0, (0.2, 0.0))
    assert plain.model.nsensor == 0 and plain.imu() is None


def test_a_robot_at_rest_reads_no_acceleration_gravity_removed() -> None:
    plant = MujocoPlant(config_from_toml(WITH_IMU), 1.0)
    plant.place(np.array([0.0, 0.0, 1.0]))
    for k in range(3):
        plant.apply(k, (0.0, 0.0))
    imu = plant.imu()
    assert imu is not None
    assert np.abs(imu) == pytest.approx([0.0, 0.0, 0.0], abs=1e-4)  # of 9.81 m/s^2 removed


def _body_velocity(plant: MujocoPlant) -> tuple[float, float]:
    """H's velocity now in the heading's frame: forward, and eta (seed eq. 5, to the right)."""
    heading = heading_from_quaternion(plant.data.qpos[3:7])
    vx, vy = plant.data.qvel[0:2]
    return math.cos(heading) * vx + math.sin(heading) * vy, plant.skid_velocity()


@pytest.mark.parametrize("friction", [1.0, 0.03])
def test_a_held_turn_reads_its_yaw_rate_and_the_acceleration_of_h(friction: float) -> None:
    """(v, w) held (on friction 0.03 the robot slides outwards, the tyres giving less than the
    centripetal 0.3 m/s^2): the gyro is the heading's change over the period; the
    accelerometer ``a_x = dv/dt + w eta``, ``a_y = w v - d(eta)/dt``, from H's velocity MuJoCo
    reports at the window's ends."""
    plant = MujocoPlant(config_from_toml(WITH_IMU), friction)
    plant.place(np.array([0.0, 0.0, 0.3]), (0.4, 0.8))
    for k in range(40):
        before, (v0, eta0) = plant.pose(), _body_velocity(plant)
        plant.apply(k, (0.4, 0.8))
    after, (v1, eta1) = plant.pose(), _body_velocity(plant)
    imu = plant.imu()
    assert imu is not None
    gyro_z, accel_x, accel_y = imu
    T = plant.period
    assert gyro_z == pytest.approx((after[2] - before[2]) / T, rel=1e-6)
    # the velocity is nearly steady within a period: its means are those of the ends
    assert accel_x == pytest.approx((v1 - v0) / T + gyro_z * (eta0 + eta1) / 2, abs=5e-4)
    assert accel_y == pytest.approx(gyro_z * (v0 + v1) / 2 - (eta1 - eta0) / T, abs=5e-4)
    if friction < 0.5:
        assert eta1 > 0.03


def test_a_short_noisy_loop_with_the_imu_on_friction_0_1_is_not_worse_than_ignoring() -> None:
    """fig8-flying (40 s lap) through 5 mm / 0.5 deg sensors with the IMU of
    fig8-fast-noisy-imu, on a floor of friction 0.1, over a lap after the settling time: the
    estimate is not lost and leaves no more error than ignoring the skid."""
    imu_case = PHYSICS_CASES["fig8-fast-noisy-imu"].config()
    config = (
        PHYSICS_CASES["fig8-flying"]
        .config()
        .with_changes(
            {
                "sensors": imu_case.to_dict()["sensors"],
                "sim": {"duration": 50.0},
            }
        )
    )
    assert config.sensors is not None and config.sensors.imu is not None
    settled = {}
    for skid in ("ignore", "estimate"):
        result = simulate_physics(
            config.with_changes({"controller": {"skid": skid}}), 0.1, rolling_start=True
        )
        assert result.metrics["solver_failures"] == 0
        assert result.imu is not None and np.isfinite(result.imu[1:]).all()
        settled[skid] = result.metrics["rms_pos_settled"]
    assert settled["estimate"] < 0.01  # never lost
    assert settled["estimate"] <= settled["ignore"]
