"""The simulated IMU of ``[sensors.imu]`` against DU ROBO protocol 1.1's definitions: the means
over each period of the yaw rate and of H's acceleration in the body frame, ``a_x = dv/dt + w
eta``, ``a_y = w v - d(eta)/dt`` (eta positive to the robot's right, seed eq. 5-6), with the
sensor's biases, their random walks and its noise."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from mactrack import scenario_config, simulate
from mactrack.config import Config, ConfigError, config_from_toml
from mactrack.controller import controller_arguments
from mactrack.imu import SimulatedImu, simpson_mean
from mactrack.plant import Plant
from mactrack.skid import skid_from_config
from mactrack.tracking import MacTracking

V, W = 0.4, 0.8


def _config(tmp_path: Path, skid: str = "", imu: str = "", wheel_time_constant: float = 0.0):
    text = f"""
[path]
kind = "circle"
size = 0.5
period = 7.853981633974483
[plant]
wheel_time_constant = {wheel_time_constant}
[sim]
duration = 4.0
[metrics]
settle_time = 1.0
{skid}
[sensors]
position_noise = 0.0
heading_noise_deg = 0.0
[sensors.imu]
{imu}
"""
    return config_from_toml(text, base_dir=tmp_path)


def _drive(config: Config, commands: list[tuple[float, float]]) -> list[tuple[float, float, float]]:
    """The true IMU means after each of ``commands`` on the kinematic plant."""
    plant = Plant(config, skid_from_config(config), np.array([0.0, 0.0, 0.3]))
    means = []
    for k, command in enumerate(commands):
        plant.apply(k, command)
        imu = plant.imu()
        assert imu is not None
        means.append(imu)
    return means


def test_a_constant_turn_reads_its_turn_rate_and_the_centripetal_acceleration(
    tmp_path: Path,
) -> None:
    config = _config(tmp_path)
    for gyro_z, accel_x, accel_y in _drive(config, [(V, W)] * 20):
        assert gyro_z == pytest.approx(W, abs=1e-12)
        assert accel_x == pytest.approx(0.0, abs=1e-12)
        assert accel_y == pytest.approx(W * V, abs=1e-12)  # to the left, the centre's side


def test_a_skid_ramp_reads_its_rate_laterally_and_w_eta_forward(tmp_path: Path) -> None:
    # eta(t) = 0.02 t [m/s], the robot pushed ever faster to its right
    (tmp_path / "ramp.csv").write_text("t,eta\n0,0\n100,2\n")
    config = _config(tmp_path, skid='[skid]\nterms = [{ kind = "csv", file = "ramp.csv" }]')
    T = config.controller.T
    means = _drive(config, [(V, W)] * 20)
    for k, (gyro_z, accel_x, accel_y) in enumerate(means):
        eta_mid = 0.02 * (k + 0.5) * T
        assert gyro_z == pytest.approx(W, abs=1e-12)
        assert accel_y == pytest.approx(W * V - 0.02, abs=1e-12)
        assert accel_x == pytest.approx(W * eta_mid, abs=1e-12)


def test_a_change_of_speed_lands_in_the_window_after_it(tmp_path: Path) -> None:
    config = _config(tmp_path)
    T = config.controller.T
    means = _drive(config, [(0.2, 0.0), (0.2, 0.0), (0.5, 0.0), (0.5, 0.0)])
    assert [m[1] for m in means] == pytest.approx([0.0, 0.0, 0.3 / T, 0.0], abs=1e-12)


def test_lagging_wheels_read_the_lag_and_the_velocity_change_in_full(tmp_path: Path) -> None:
    tau = 0.05
    config = _config(tmp_path, wheel_time_constant=tau)
    T = config.controller.T
    means = _drive(config, [(V, 0.0)] * 30)
    # the forward means add up to the speed reached: V (1 - exp(-t / tau))
    reached = sum(m[1] for m in means) * T
    assert reached == pytest.approx(V * (1 - math.exp(-30 * T / tau)), rel=1e-9)
    # the first window: (V (1 - exp(-T / tau)) - 0) / T
    assert means[0][1] == pytest.approx(V * (1 - math.exp(-T / tau)) / T, rel=1e-5)


def test_biases_add_to_the_true_means_and_the_noise_has_its_std(tmp_path: Path) -> None:
    config = _config(
        tmp_path,
        imu="accel_noise = 0.01\ngyro_noise = 0.002\naccel_bias = [0.03, -0.02]\ngyro_bias = 0.005",
    )
    assert config.sensors is not None and config.sensors.imu is not None
    sensor = SimulatedImu(config.sensors.imu, seed=4, windows=40000, period=0.1)
    readings = np.array([sensor.measure(k, (W, 0.0, W * V)) for k in range(40000)])
    errors = readings - np.array([W, 0.0, W * V])
    # mean: the bias, within 4 standard errors
    biases, stds = (0.005, 0.03, -0.02), (0.002, 0.01, 0.01)
    for got, bias, std in zip(errors.mean(axis=0), biases, stds, strict=True):
        assert got == pytest.approx(bias, abs=4 * std / math.sqrt(40000))
    assert errors.std(axis=0) == pytest.approx([0.002, 0.01, 0.01], rel=0.02)


def test_a_bias_random_walk_spreads_as_its_density_says(tmp_path: Path) -> None:
    config = _config(tmp_path, imu="gyro_noise = 0\naccel_noise = 0\ngyro_bias_walk = 0.001")
    assert config.sensors is not None and config.sensors.imu is not None
    # after n windows of T the walk's std is density sqrt(n T); over many seeds
    ends = [
        SimulatedImu(config.sensors.imu, seed, windows=101, period=0.1).bias[100, 0]
        for seed in range(2000)
    ]
    assert np.std(ends) == pytest.approx(0.001 * math.sqrt(100 * 0.1), rel=0.06)
    first = SimulatedImu(config.sensors.imu, 0, windows=3, period=0.1).bias
    assert first[0] == pytest.approx([0.0, 0.0, 0.0])


def test_simpson_mean_is_exact_for_cubics_and_refuses_even_counts() -> None:
    t = np.linspace(0.0, 2.0, 5)
    assert simpson_mean(t**3 - t) == pytest.approx((4.0 - 2.0) / 2.0)
    with pytest.raises(ValueError, match="4 samples"):
        simpson_mean(np.zeros(4))


def test_the_position_noise_is_the_same_with_and_without_an_imu() -> None:
    base = scenario_config("fig8-skid-noisy").with_changes(
        {"sim": {"duration": 3.0}, "metrics": {"settle_time": 1.0}}
    )
    sensors = base.to_dict()["sensors"]
    with_imu = base.with_changes({"sensors": {**sensors, "imu": {"gyro_bias": 0.01}}})
    # both in the Python loop (the Rust loop, which runs MAC without an IMU, is held to it in
    # tests/test_closed_loop.py)
    plain = simulate(base, MacTracking.from_config(base))
    aided = simulate(with_imu)
    # the same draws, added to poses that differ (the IMU changes the commands): equal up to
    # the rounding of that sum
    np.testing.assert_allclose(
        plain.measured - plain.state, aided.measured - aided.state, rtol=0.0, atol=1e-15
    )
    assert plain.imu is None
    assert aided.imu is not None and np.isnan(aided.imu[0]).all()
    assert np.isfinite(aided.imu[1:]).all()


def test_the_imu_reaches_the_estimator_and_its_noise_is_told() -> None:
    base = scenario_config("fig8-skid-noisy")
    sensors = base.to_dict()["sensors"]
    config = base.with_changes(
        {"sensors": {**sensors, "imu": {"accel_noise": 0.02, "gyro_noise": 0.003}}}
    )
    arguments = controller_arguments(config)
    assert (arguments["accel_noise"], arguments["gyro_noise"]) == (0.02, 0.003)
    told = config.with_changes({"estimator": {"accel_noise": 0.05}})
    assert controller_arguments(told)["accel_noise"] == 0.05
    # with use_imu = false the same readings change nothing: the run is the position-only one
    # (in the Python loop too: the Rust loop's runs are held to it in tests/test_closed_loop.py
    # to rounding, not to the bit)
    short = {"sim": {"duration": 12.0}, "metrics": {"settle_time": 1.0}}
    off = simulate(config.with_changes({**short, "estimator": {"use_imu": False}}))
    on = simulate(config.with_changes(short))
    position_only = base.with_changes(short)
    plain = simulate(position_only, MacTracking.from_config(position_only))
    assert np.array_equal(off.control, plain.control)
    assert not np.array_equal(on.control, plain.control)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("accel_noise = -0.1", "sensors.imu.accel_noise = -0.1: expected a number >= 0 [m/s^2]"),
        ("gyro_noise = 'x'", "sensors.imu.gyro_noise = 'x': expected a number >= 0 [rad/s]"),
        ("accel_bias = [0.1]", "sensors.imu.accel_bias = [0.1]: expected 2 numbers [bx, by]"),
        ("gyro_bias_walk = -1", "sensors.imu.gyro_bias_walk = -1"),
        ("bias = 0.1", "unknown key sensors.imu.bias: expected one of accel_noise"),
    ],
)
def test_bad_imu_keys_are_named(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        _config(tmp_path, imu=text)


def test_an_imu_table_that_is_not_a_table_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"\[sensors.imu\] must be a table"):
        config_from_toml("[sensors]\nimu = 3\n")


def test_an_imu_configuration_round_trips() -> None:
    config = config_from_toml("[sensors.imu]\naccel_bias = [0.03, -0.02]\n")
    assert config.sensors is not None and config.sensors.imu is not None
    assert config.sensors.imu.accel_bias == (0.03, -0.02)
    again = config.with_changes({})
    assert again.sensors == config.sensors
