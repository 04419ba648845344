"""``mactrack identify`` on logs of known wheels: simulations whose plant lags with
``[plant] wheel_time_constant`` behind ``[plant] delay_steps``, read from the bag ``mactrack
simulate --bag`` writes; the configuration it writes loaded back by the project's loader; its
figure rendered; logs it cannot use refused in one line naming the file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from commandline import run_mactrack
from imaging import assert_real_png

from mactrack import load_config
from mactrack.driver.cyclelog import CYCLE_FIELDS, CycleLog
from mactrack.identify import WheelRecord, fit_yaw

SIMULATION = """\
[path]
kind = "figure8"
size = 2.0
period = 40.0

[robot]
wheel_time_constant = {tau}

[controller]
delay_steps = {delay}

[plant]
wheel_time_constant = {tau}
delay_steps = {delay}

[sensors]
position_noise = 0.005
heading_noise_deg = 1.0

[sim]
duration = 20.0

[metrics]
settle_time = 5.0
"""


@pytest.mark.parametrize(("tau", "delay"), [(0.02, 1), (0.06, 2), (0.0, 0)])
def test_a_simulated_robot_of_known_lag_and_delay_is_identified(
    tmp_path: Path, tau: float, delay: int
) -> None:
    config = tmp_path / "plant.toml"
    config.write_text(SIMULATION.format(tau=tau, delay=delay))
    done = run_mactrack(
        "simulate", "--config", "plant.toml", "--out", "sim", "--bag", "bag", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    done = run_mactrack("identify", "--log", "bag", "--out", "robot.toml", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    identified = load_config(tmp_path / "robot.toml")
    assert identified.controller.delay_steps == delay
    # the bag's odometry is the wheels' exact mean over each period: the fit is exact
    assert identified.robot.wheel_time_constant == pytest.approx(tau, rel=0.01, abs=1e-4)
    assert "quality: good" in done.stdout
    assert "residual: rms" in done.stdout
    # the simulated body turns exactly as its wheels say (seed eq. 6)
    shortfall = next(line for line in done.stdout.splitlines() if "yaw shortfall" in line)
    assert float(shortfall.split("turns ")[1].split()[0]) == pytest.approx(1.0, abs=0.01)
    assert_real_png(tmp_path / "robot-identify.png")


def test_the_fit_goes_into_a_given_configuration_that_loads_back(tmp_path: Path) -> None:
    config = tmp_path / "plant.toml"
    config.write_text(
        SIMULATION.format(tau=0.04, delay=1)
        + '\n[[skid.terms]]\nkind = "sine"\namplitude = 0.03\nomega = 0.5\n'
    )
    done = run_mactrack(
        "simulate", "--config", "plant.toml", "--out", "sim", "--bag", "bag", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    base = load_config(config).with_changes(
        {"robot": {"wheel_time_constant": 0.5}, "controller": {"delay_steps": 7}}
    )
    given = tmp_path / "given.toml"
    from mactrack.identify import toml_text

    given.write_text(toml_text(base.to_dict()))
    done = run_mactrack(
        "identify",
        "--log",
        "bag",
        "--config",
        "given.toml",
        "--out",
        "out/robot.toml",
        "--figure",
        "out/fit.png",
        "--max-delay",
        "3",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    identified = load_config(tmp_path / "out" / "robot.toml")
    assert identified.robot.wheel_time_constant == pytest.approx(0.04, rel=0.01)
    assert identified.controller.delay_steps == 1
    # everything else as given
    assert identified.with_changes(
        {"robot": {"wheel_time_constant": 0.5}, "controller": {"delay_steps": 7}}
    ).to_dict() == base.to_dict() | {"path": identified.to_dict()["path"]}
    assert identified.skid == base.skid and identified.path == base.path
    assert "rms by delay 0: " in done.stdout and ", 3: " in done.stdout
    assert_real_png(tmp_path / "out" / "fit.png")


# --------------------------------------------------------------------------- bad logs


def cycle_rows(count: int, left: object = None, right: object = None) -> list[dict[str, object]]:
    """Rows of a ``mactrack run`` log at T = 0.1 s with the given commanded wheel speeds
    (callables of k, or None for none) and odometry that follows them."""
    rows = []
    for k in range(count):
        row: dict[str, object] = dict.fromkeys(CYCLE_FIELDS)
        left_k = left(k) if callable(left) else None
        right_k = right(k) if callable(right) else None
        row.update(
            k=k,
            t_s=0.1 * k,
            lateness_s=0.0,
            work_s=0.002,
            event="ok",
            robot_time_s=1.0 + 0.1 * k,
            x_m=0.0,
            y_m=0.0,
            yaw_rad=0.0,
            from_fix=True,
            v_odom_m_s=0.2,
            w_odom_rad_s=0.0,
        )
        if left_k is not None and right_k is not None:
            row.update(
                v_m_s=0.05 * (left_k + right_k) / 2,
                w_rad_s=0.05 * (right_k - left_k) / 0.3,
                left_rad_s=left_k,
                right_rad_s=right_k,
                saturated=False,
            )
        rows.append(row)
    return rows


def write_log(path: Path, rows: list[dict[str, object]]) -> Path:
    with CycleLog(path) as log:
        for row in rows:
            log.write(row)
    return path


@pytest.mark.parametrize(
    ("name", "rows", "message"),
    [
        ("no-commands.csv", cycle_rows(100), "no commanded wheel speeds (columns left_rad_s"),
        (
            "short.jsonl",
            cycle_rows(8, lambda k: 4.0 + k % 3, lambda k: 4.0),
            "too short: 7 measured windows and 8 commands; expected at least 20 windows",
        ),
        (
            "still.csv",
            cycle_rows(100, lambda k: 4.0, lambda k: 4.0),
            "no excitation: the commanded wheel speeds never change",
        ),
    ],
)
def test_a_log_it_cannot_use_is_one_line_naming_the_file(
    tmp_path: Path, name: str, rows: list[dict[str, object]], message: str
) -> None:
    write_log(tmp_path / name, rows)
    done = run_mactrack("identify", "--log", name, "--out", "robot.toml", cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith(f"mactrack identify: error: log file '{name}': ")
    assert message in lines[0]
    assert not (tmp_path / "robot.toml").exists()


def test_a_missing_log_and_a_bad_delay_are_one_line_each(tmp_path: Path) -> None:
    done = run_mactrack("identify", "--log", "none.csv", "--out", "robot.toml", cwd=tmp_path)
    assert done.returncode == 2
    assert "--log 'none.csv': does not exist" in done.stderr and "Traceback" not in done.stderr
    write_log(tmp_path / "run.csv", cycle_rows(30, lambda k: 4.0 + k % 3, lambda k: 4.0))
    done = run_mactrack(
        "identify", "--log", "run.csv", "--out", "r.toml", "--max-delay", "99", cwd=tmp_path
    )
    assert done.returncode == 2
    assert "argument --max-delay: got '99'; expected an integer from 0 to 50" in done.stderr


def test_a_log_without_odometry_is_refused(tmp_path: Path) -> None:
    rows = cycle_rows(100, lambda k: 4.0 + k % 3, lambda k: 4.0)
    for row in rows:
        row.update(v_odom_m_s=None, w_odom_rad_s=None)
    write_log(tmp_path / "blind.csv", rows)
    done = run_mactrack("identify", "--log", "blind.csv", "--out", "robot.toml", cwd=tmp_path)
    assert done.returncode == 2
    assert "log file 'blind.csv': no wheel odometry (columns v_odom_m_s" in done.stderr


# --------------------------------------------------------------------------- the yaw


def turning_record(ratio: float, heading_noise_rad: float, turns: np.ndarray) -> WheelRecord:
    """Windows of T = 0.1 s whose odometry turned ``turns`` while a compass with white noise
    saw the body turn ``ratio`` of that."""
    rng = np.random.default_rng(3)
    n = len(turns)
    body = np.concatenate([[0.0], np.cumsum(ratio * turns)])
    compass = body + rng.normal(0.0, heading_noise_rad, n + 1)
    t = np.arange(n + 1) * 0.1
    return WheelRecord(
        source="test",
        period_s=0.1,
        command_t_s=t[:-1],
        command=np.zeros((n, 2)),
        window_s=np.column_stack((t[:-1], t[1:])),
        measured=np.zeros((n, 2)),
        heading_change_rad=(np.diff(compass) + math.pi) % math.tau - math.pi,
        odometry_turn_rad=turns,
    )


@pytest.mark.parametrize("ratio", [0.8, 1.0])
def test_the_yaw_shortfall_is_the_bodys_turn_over_the_odometrys(ratio: float) -> None:
    # a figure-eight's turning: 0.3 rad/s one way, then the other, 60 s
    turns = 0.03 * np.sign(np.sin(np.arange(600) * 2 * math.pi / 400))
    fit = fit_yaw(turning_record(ratio, math.radians(1.0), turns))
    assert fit is not None
    assert fit.ratio_std < 0.01
    assert abs(fit.ratio - ratio) < 4 * fit.ratio_std
    assert fit.turn_rad == pytest.approx(np.abs(turns).sum())


def test_no_yaw_shortfall_without_turning_or_without_a_heading() -> None:
    straight = turning_record(0.8, math.radians(1.0), np.full(600, 1e-4))
    assert fit_yaw(straight) is None
    turning = turning_record(0.8, math.radians(1.0), np.full(600, 0.03))
    blind = WheelRecord(**{**vars(turning), "heading_change_rad": np.full(600, math.nan)})
    assert fit_yaw(blind) is None


def test_a_runs_log_gives_its_own_wheels(tmp_path: Path) -> None:
    """The odometry of a robot with r = 0.08 m and l = 0.42 m (not the defaults) turns back
    into its wheel speeds with the geometry its commands were made with."""
    from mactrack.identify import read_record
    from mactrack.kinematics import body_speeds, wheel_speeds

    rng = np.random.default_rng(5)
    rows = cycle_rows(50, lambda k: 4.0, lambda k: 5.0)
    truth = rng.uniform(-8.0, 8.0, size=(50, 2))
    for row, (left, right) in zip(rows, truth, strict=True):
        v, w = rng.uniform(-0.5, 0.5), rng.uniform(-2.0, 2.0)
        left_command, right_command = wheel_speeds(v, w, 0.08, 0.42)
        v_odom, w_odom = body_speeds(left, right, 0.08, 0.42)
        row.update(
            v_m_s=v,
            w_rad_s=w,
            left_rad_s=left_command,
            right_rad_s=right_command,
            v_odom_m_s=v_odom,
            w_odom_rad_s=w_odom,
        )
    record = read_record(write_log(tmp_path / "run.jsonl", rows))
    # the first row's odometry has no window of its own
    assert np.allclose(record.measured, truth[1:], rtol=1e-9, atol=1e-9)
    assert np.allclose(record.window_s[:, 1] - record.window_s[:, 0], 0.1)
    assert record.period_s == pytest.approx(0.1)
