"""The Rust closed loop (rust/closed_loop.rs) against the Python loop of mactrack.sim on the same
plant: the same time series and metrics to 1e-12, over the plant's features (skid terms of every
kind, delay, wheel lag, wheel-speed limits, told and estimated skid, sensor noise); the batch
runner in order on any number of threads; the sensors' noise with its scale."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mactrack import scenario_config
from mactrack.closed_loop import configured_metrics, run_spec, simulate_batch, simulate_rust
from mactrack.config import Config
from mactrack.errors import ConfigError
from mactrack.metrics import METRIC_KEYS, compute_metrics
from mactrack.plant import Plant
from mactrack.sim import run_closed_loop, sensor_noise, simulate
from mactrack.skid import skid_from_config

SERIES = (
    "state",
    "measured",
    "reference",
    "eta",
    "control",
    "applied",
    "eta_used",
    "eta_rate_used",
    "solve_residual",
    "odometry",
)


def _python_loop(config: Config):  # type: ignore[no-untyped-def]
    start = np.array([*config.sim.start, math.radians(config.sim.start_heading_deg)])
    return run_closed_loop(config, Plant(config, skid_from_config(config), start))


def _short(name: str, **sections: dict) -> Config:
    return scenario_config(name).with_changes(
        {"sim": {"duration": 20.0}, "metrics": {"settle_time": 5.0}, **sections}
    )


def _cases(tmp: Path) -> dict[str, Config]:
    table = tmp / "eta.csv"
    table.write_text("t,eta\n0,0\n5,0.04\n12,-0.02\n30,0.01\n")
    return {
        "noslip": _short("fig8-noslip"),
        "skid-noisy": _short("fig8-skid-noisy"),
        "delay": _short("fig8-delay"),
        "steps-and-table": _short(
            "fig8-skid",
            skid={
                "terms": [
                    {"kind": "steps", "times": [3.0, 9.0], "values": [0.0, 0.05, -0.03]},
                    {"kind": "csv", "file": str(table)},
                ]
            },
        ),
        "wheel-lag": _short(
            "fig8-skid-noisy",
            plant={"wheel_time_constant": 0.08},
            robot={"wheel_time_constant": 0.08},
        ),
        "wheel-limit": _short("fig8-skid", robot={"wheel_speed_max": 9.0, "v_max": 0.5}),
        "known-skid": _short("fig8-skid", controller={"skid": "known"}),
        "ignored-skid": _short(
            "fig8-skid", controller={"skid": "ignore"}, skid={"full_speed": 0.0}
        ),
    }


@pytest.mark.parametrize(
    "case",
    [
        "noslip",
        "skid-noisy",
        "delay",
        "steps-and-table",
        "wheel-lag",
        "wheel-limit",
        "known-skid",
        "ignored-skid",
    ],
)
def test_rust_loop_matches_the_python_loop(case: str, tmp_path: Path) -> None:
    config = _cases(tmp_path)[case]
    python = _python_loop(config)
    rust = simulate_rust(config)
    for name in SERIES:
        a, b = getattr(python, name), getattr(rust, name)
        assert a.shape == b.shape, name
        assert np.allclose(a, b, rtol=0, atol=1e-12, equal_nan=True), (
            name,
            float(np.nanmax(np.abs(a - b))),
        )
    assert list(python.status) == list(rust.status)
    assert np.array_equal(python.solve_iterations, rust.solve_iterations)
    for key in METRIC_KEYS:
        if key != "step_time_us":
            assert rust.metrics[key] == pytest.approx(python.metrics[key], rel=0, abs=1e-12), key


def test_simulate_runs_mac_in_rust_and_the_run_moves() -> None:
    config = _short("fig8-skid-noisy")
    result = simulate(config)
    assert result.label == "mac"
    assert result.state.shape == (config.steps + 1, 3)
    # the robot tracks: settled error small against the 2 m figure-eight
    assert result.metrics["rms_pos_settled"] < 0.05
    assert result.metrics["step_time_us"]["median"] > 0


def test_core_metrics_are_the_metrics_of_the_series(tmp_path: Path) -> None:
    configs = list(_cases(tmp_path).values())
    batch = simulate_batch(configs, threads=1, series=True)
    for config, run in zip(configs, batch, strict=True):
        assert run["error"] is None
        steps = config.steps
        robot = config.robot
        wheel = (
            (robot.wheel_radius, robot.axle_length, robot.wheel_speed_max)
            if robot.wheel_speed_max is not None
            else None
        )
        t = np.arange(steps + 1) * config.controller.T
        reference = run_spec(config)[1]["reference"][: steps + 1]
        expected = compute_metrics(
            t,
            run["state"],
            reference,
            run["control"],
            np.array(run["status"]),
            np.ones(steps),
            period=config.controller.T,
            settle_time=config.metrics.settle_time,
            v_max=robot.v_max,
            w_max=robot.w_max,
            wheel_limit=wheel,
        )
        for key in METRIC_KEYS:
            if key == "step_time_us":
                assert run["metrics"][key] is None
            elif key in configured_metrics(config):
                assert run["metrics"][key] == configured_metrics(config)[key]
            else:
                assert run["metrics"][key] == pytest.approx(expected[key], rel=1e-12, abs=1e-15)


def test_batch_keeps_order_and_is_the_same_on_any_number_of_threads() -> None:
    base = _short("fig8-skid-noisy")
    configs = [base.with_changes({"sensors": {"seed": seed}}) for seed in range(6)]
    one = simulate_batch(configs, threads=1)
    two = simulate_batch(configs, threads=2)
    default = simulate_batch(configs)
    assert one == two == default
    # each run is the run of its own configuration
    alone = simulate_batch([configs[4]], threads=1)[0]
    assert alone == one[4]
    assert len({r["metrics"]["rms_pos_settled"] for r in one}) == len(configs)


def test_batch_refuses_a_bad_thread_count() -> None:
    with pytest.raises(ValueError, match="threads = 0"):
        simulate_batch([_short("fig8-noslip")], threads=0)


def test_sensor_noise_is_seeded_normal_with_its_scale() -> None:
    config = scenario_config("fig8-skid-noisy").with_changes(
        {"sensors": {"position_noise": 0.01, "heading_noise_deg": 2.0, "seed": 5}}
    )
    noise = sensor_noise(config, 40000)
    assert np.array_equal(noise, sensor_noise(config, 40000))
    other = sensor_noise(config.with_changes({"sensors": {"seed": 6}}), 40000)
    assert not np.allclose(noise, other)
    # standard errors of the std of 40000 normal draws: 0.35 %
    assert np.std(noise[:, 0]) == pytest.approx(0.01, rel=0.02)
    assert np.std(noise[:, 1]) == pytest.approx(0.01, rel=0.02)
    assert np.std(noise[:, 2]) == pytest.approx(math.radians(2.0), rel=0.02)
    assert abs(np.mean(noise[:, 0])) < 4 * 0.01 / math.sqrt(40000)
    assert abs(np.corrcoef(noise[:-1, 0], noise[1:, 0])[0, 1]) < 0.02


def test_a_robot_with_an_imu_runs_in_the_python_loop_and_the_batch_says_why_not() -> None:
    base = scenario_config("fig8-skid-noisy").with_changes(
        {"sim": {"duration": 3.0}, "metrics": {"settle_time": 1.0}}
    )
    sensors = base.to_dict()["sensors"]
    with_imu = base.with_changes({"sensors": {**sensors, "imu": {"gyro_noise": 0.002}}})
    result = simulate(with_imu)
    assert result.imu is not None and np.isfinite(result.imu[1:]).all()
    with pytest.raises(ConfigError, match=r"sensors\.imu"):
        simulate_batch([with_imu])
