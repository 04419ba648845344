"""``mactrack emulate`` and ``mactrack run`` as a user runs them: subprocesses on real ptys.

The robot side of the ``run`` tests is an emulator in this process, so the tests can see each
frame that reaches the robot, and when.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import re
import signal
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from pty_support import commands_at_robot, mactrack_cli, wait_for

from mactrack.driver.messages import SetWheels, Stop
from mactrack.driver.robot import DuRobo
from mactrack.emulator import EmulatorSpec, FaultSpec, PtyServer

Emulator = Callable[..., PtyServer]

START_POSE = (0.0, 0.0, math.radians(30.0))


def finish(process: subprocess.Popen[str]) -> tuple[int, str, str]:
    stdout, stderr = process.communicate(timeout=60)
    return process.returncode, stdout, stderr


def assert_one_error_line(stderr: str, *fragments: str) -> None:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("mactrack run: error: ")
    assert "Traceback" not in stderr
    for fragment in fragments:
        assert fragment in lines[0]


def start_run(port: str, config: Path, *extra: str) -> subprocess.Popen[str]:
    return mactrack_cli("run", "--port", port, "--config", str(config), *extra)


def test_emulate_serves_until_sigterm_and_removes_its_link(tmp_path: Path) -> None:
    link = tmp_path / "robot"
    process = mactrack_cli("emulate", "--link", str(link), "--garbage", "0.1")
    try:
        # the line the emulator prints once it serves (its link exists a little earlier)
        assert process.stdout is not None
        serving = process.stdout.readline()
        assert serving.startswith(f"emulating a DU ROBO on {link} -> /dev/")
        with DuRobo(str(link)) as robot:
            assert robot.connect(watchdog_s=0.3).ticks_per_rev == 2048
            for _ in range(20):
                robot.set_wheel_speeds(3.0, 3.0)
                robot.read_state()
    finally:
        process.send_signal(signal.SIGTERM)
        returncode, stdout, _ = finish(process)
    assert returncode == 0
    assert "served " in stdout
    assert not link.exists() and not link.is_symlink()


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--garbage", "2"], "argument --garbage: got '2'; expected a number between 0 and 1"),
        (["--watchdog-ms", "-5"], "argument --watchdog-ms: got '-5'"),
        (["--ticks-per-rev", "0"], "argument --ticks-per-rev: got '0'; expected an integer"),
    ],
)
def test_emulate_rejects_bad_arguments(tmp_path: Path, arguments: list[str], message: str) -> None:
    process = mactrack_cli("emulate", "--link", str(tmp_path / "robot"), *arguments)
    returncode, _, stderr = finish(process)
    assert returncode == 2
    assert message in stderr and "Traceback" not in stderr


def test_emulate_does_not_replace_a_file(tmp_path: Path) -> None:
    taken = tmp_path / "taken"
    taken.write_text("keep me")
    returncode, _, stderr = finish(mactrack_cli("emulate", "--link", str(taken)))
    assert returncode == 2
    assert "is not a symbolic link" in stderr and "Traceback" not in stderr
    assert taken.read_text() == "keep me"


def test_run_on_a_missing_port_is_one_clear_line(tmp_path: Path, config: Path) -> None:
    missing = str(tmp_path / "no-robot")
    returncode, _, stderr = finish(start_run(missing, config))
    assert returncode == 1
    assert_one_error_line(stderr, f"port '{missing}'", "No such file or directory")


@pytest.mark.parametrize("duration", ["-1", "0", "nan"])
def test_run_with_a_bad_duration_is_one_clear_line(
    emulator: Emulator, config: Path, duration: str
) -> None:
    server = emulator()
    returncode, _, stderr = finish(start_run(server.port, config, "--duration", duration))
    assert returncode == 2
    assert_one_error_line(stderr, "--duration: got", "expected a positive number of seconds")
    assert server.host_messages(SetWheels) == []


def complete_rows(log_path: Path) -> int:
    """The number of newline-terminated rows in a log file (0 before it exists)."""
    try:
        return log_path.read_text().count("\n")
    except FileNotFoundError:
        return 0


def test_sigterm_sends_stop_to_the_robot(emulator: Emulator, config: Path, tmp_path: Path) -> None:
    server = emulator(EmulatorSpec(start_pose=START_POSE))
    log_path = tmp_path / "run.jsonl"
    process = start_run(server.port, config, "--log", str(log_path))
    # the asserted condition itself: five complete rows in the log (a row is written after
    # the robot's ACK, so counting SET_WHEELS at the robot would race the host's write)
    wait_for(lambda: complete_rows(log_path) >= 5 or process.poll() is not None)
    process.send_signal(signal.SIGTERM)
    returncode, stdout, stderr = finish(process)
    assert returncode == 128 + signal.SIGTERM, stderr
    assert isinstance(server.received[-1].message, Stop)
    assert tuple(server.device.physics.command_rad_s) == (0.0, 0.0)
    assert "ended by SIGTERM" in stdout and "STOP acknowledged" in stdout
    rows = [json.loads(line) for line in log_path.read_text().splitlines()]
    assert len(rows) >= 5
    # every row a whole cycle; a loaded machine may miss a reply (20 ms bound) in one
    assert all(row["event"] in ("ok", "no state", "no ack") for row in rows)
    assert [row["k"] for row in rows] == sorted({row["k"] for row in rows})


@pytest.mark.parametrize("failure", ["mute", "disconnect"])
def test_robot_gone_ends_the_run_non_zero_with_one_line(
    emulator: Emulator, config: Path, failure: str
) -> None:
    server = emulator(EmulatorSpec(start_pose=START_POSE))
    process = start_run(server.port, config)
    wait_for(lambda: len(server.host_messages(SetWheels)) >= 5 or process.poll() is not None)
    gone_at = len(server.received)
    getattr(server, failure)()
    returncode, stdout, stderr = finish(process)
    assert returncode == 1
    if failure == "mute":
        assert_one_error_line(stderr, "gave no valid reply for", "limit 3 periods")
        assert any(isinstance(f.message, Stop) for f in server.received[gone_at:])
        assert "STOP not acknowledged" in stdout
    else:
        assert_one_error_line(stderr, "the link failed")


def test_figure_eight_through_the_emulator_with_skid_and_garbage(
    emulator: Emulator, config: Path, tmp_path: Path
) -> None:
    """12 s of the figure-eight, eta = 0.03 m/s, 2 % of replies behind garbage: the true
    position stays close to the reference once the start transient is over."""
    truth_log = io.StringIO()
    spec = EmulatorSpec(start_pose=START_POSE, faults=FaultSpec(garbage_fraction=0.02), seed=1)
    server = emulator(spec, eta_m_s=lambda t: 0.03, truth_log=truth_log)
    log_path = tmp_path / "run.csv"
    process = start_run(server.port, config, "--duration", "12", "--log", str(log_path))
    returncode, stdout, stderr = finish(process)
    assert returncode == 0, stderr
    truth = {}
    for line in truth_log.getvalue().splitlines():
        sample = json.loads(line)
        truth[round(sample["robot_time_s"] * 1000)] = (sample["x_m"], sample["y_m"])
    with log_path.open() as file:
        rows = list(csv.DictReader(file))
    cycles, planned, skipped = cycle_counts(stdout)
    # one row per cycle run; a cycle that started a whole period late is skipped, not run
    assert planned == 120 and len(rows) == cycles and cycles + skipped == 120
    errors_m = [
        math.hypot(x_m - float(row["x_ref_m"]), y_m - float(row["y_ref_m"]))
        for row in rows
        if row["event"] == "ok" and float(row["t_s"]) >= 5.0
        for x_m, y_m in [truth[round(float(row["robot_time_s"]) * 1000)]]
    ]
    assert len(errors_m) >= 60
    rms_m = math.sqrt(sum(e * e for e in errors_m) / len(errors_m))
    assert rms_m < 0.04, f"rms position error on the truth after 5 s: {rms_m:.4f} m"
    assert isinstance(server.received[-1].message, Stop)
    assert "ended by duration" in stdout


def cycle_counts(stdout: str) -> tuple[int, int, int]:
    """Cycles run, cycles planned and cycles skipped, from the summary ``mactrack run`` prints."""
    ran = re.search(r"^(\d+) of (\d+) cycles of T", stdout, re.MULTILINE)
    skipped = re.search(r"skipped (\d+)$", stdout, re.MULTILINE)
    assert ran is not None and skipped is not None, stdout
    return int(ran[1]), int(ran[2]), int(skipped[1])


def test_motor_fault_stops_the_run_with_one_line(emulator: Emulator, config: Path) -> None:
    server = emulator(
        EmulatorSpec(start_pose=START_POSE, faults=FaultSpec(motor_fault_after_s=1.0))
    )
    returncode, stdout, stderr = finish(start_run(server.port, config))
    assert returncode == 1
    assert_one_error_line(stderr, "motor fault (STATE flags bit1)")
    assert isinstance(server.received[-1].message, Stop)
    assert "STOP acknowledged" in stdout


def test_log_survives_a_crash(emulator: Emulator, config: Path, tmp_path: Path) -> None:
    """SIGKILL (no chance to clean up): every cycle the robot saw is already in the log."""
    server = emulator(EmulatorSpec(start_pose=START_POSE))
    log_path = tmp_path / "run.jsonl"
    process = start_run(server.port, config, "--log", str(log_path))
    wait_for(lambda: commands_at_robot(server) >= 8 or process.poll() is not None)
    process.kill()
    finish(process)
    # the robot has read every frame the host wrote before it died
    wait_for(lambda: server.device.watchdog_tripped)
    commands = commands_at_robot(server)
    rows = [json.loads(line) for line in log_path.read_text().splitlines()]
    commanded = [row for row in rows if row["event"] != "no state"]
    # a row is written after the ACK: only the last command can miss its row
    assert commands - 1 <= len(commanded) <= commands
    assert rows[0]["k"] == 0 and all(a["k"] < b["k"] for a, b in itertools.pairwise(rows))
