"""``mactrack identify`` on the logs of ``mactrack run`` driving the emulated DU ROBO over a
real pseudo-terminal: the emulator's first-order motors (``RobotSpec.motor_time_constant_s``)
come out of the run's CSV log and of its bag."""

from __future__ import annotations

import math
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from imaging import assert_real_png
from pty_support import mactrack_cli

from mactrack import load_config
from mactrack.emulator import EmulatorSpec, FaultSpec, PtyServer, RobotSpec

Emulator = Callable[..., PtyServer]

START_POSE = (0.0, 0.0, math.radians(30.0))


def finish(process: subprocess.Popen[str]) -> tuple[int, str, str]:
    stdout, stderr = process.communicate(timeout=300)
    return process.returncode, stdout, stderr


@pytest.mark.parametrize(
    ("motor_time_constant_s", "drop_fraction"),
    [
        (RobotSpec().motor_time_constant_s, 0.0),
        # one reply in 20 lost: their cycles resend a request and their work times say
        # nothing of when the command reached the robot
        (RobotSpec().motor_time_constant_s, 0.05),
        (0.08, 0.0),
    ],
)
def test_the_emulators_motors_come_out_of_a_runs_log(
    emulator: Emulator,
    config: Path,
    tmp_path: Path,
    motor_time_constant_s: float,
    drop_fraction: float,
) -> None:
    spec = EmulatorSpec(
        robot=RobotSpec(motor_time_constant_s=motor_time_constant_s),
        faults=FaultSpec(drop_fraction=drop_fraction),
        start_pose=START_POSE,
    )
    server = emulator(spec)
    log, bag = tmp_path / "run.csv", tmp_path / "run-bag"
    run = mactrack_cli(
        "run",
        "--port",
        server.port,
        "--config",
        str(config),
        "--duration",
        "20",
        "--log",
        str(log),
        "--bag",
        str(bag),
    )
    returncode, stdout, stderr = finish(run)
    # a loaded machine may skip a cycle or miss a reply: the fit takes the windows as they are
    assert returncode == 0, stderr
    for source, out in ((log, tmp_path / "from-log.toml"), (bag, tmp_path / "from-bag.toml")):
        returncode, stdout, stderr = finish(
            mactrack_cli("identify", "--log", str(source), "--out", str(out))
        )
        assert returncode == 0, stderr
        identified = load_config(out)
        assert identified.controller.delay_steps == 0, stdout
        tau = identified.robot.wheel_time_constant
        assert tau is not None
        assert abs(tau - motor_time_constant_s) <= 0.2 * motor_time_constant_s, stdout
        # the emulated body turns as its wheels say; its compass has 1 deg of noise
        shortfall = next(line for line in stdout.splitlines() if "yaw shortfall" in line)
        assert float(shortfall.split("turns ")[1].split()[0]) == pytest.approx(1.0, abs=0.02)
        assert_real_png(out.with_name(out.stem + "-identify.png"))
