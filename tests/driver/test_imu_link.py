"""DU ROBO protocol 1.1's IMU over real pseudo-terminals: the codec's IMU frame, the probe at
connect, a 1.1 robot's IMU means reaching the controller and the run log, and a version-1
robot (which answers GET_IMU with ERROR code 2) run exactly as before."""

from __future__ import annotations

import math
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bagread import read_topics
from numpy.typing import NDArray
from pty_support import mactrack_cli, wait_for
from test_commands import START_POSE, finish, start_run

from mactrack.driver.codec import DuRoboCodec, encode_frame
from mactrack.driver.cyclelog import CycleLog, read_cycle_log
from mactrack.driver.loop import LoopSettings, MacLoop
from mactrack.driver.messages import (
    Direction,
    ErrorCode,
    GetImu,
    GetState,
    Imu,
    Ping,
    Received,
    Rejected,
    RejectReason,
    SetWatchdog,
    SetWheels,
    Stop,
)
from mactrack.driver.robot import DuRobo
from mactrack.emulator import EmulatorSpec, ImuSpec, PtyServer, RobotPhysics, RobotSpec
from mactrack.emulator.imu import EmulatedImu
from mactrack.errors import LinkError

Emulator = Callable[..., PtyServer]
#: The command of every cycle: a steady left turn.
V, W = 0.2, 0.5
ETA = 0.03
#: Biases of the emulated IMU: gyro [rad/s], accelerometer x, y [m/s^2].
BIAS_G, BIAS_AX, BIAS_AY = 0.005, 0.03, -0.02


class StraightLine:
    """A reference the scripted controller does not look at."""

    def pose(self, t: Any) -> NDArray[np.float64]:
        t = np.asarray(t, dtype=float)
        return np.stack([0.2 * t, np.zeros_like(t), np.zeros_like(t)], axis=-1)


class RecordingController:
    """Turns at (V, W) and records the keywords of every step."""

    sigma = 1
    last_skid = None
    last_report = None

    def __init__(self) -> None:
        self.calls: list[dict[str, Any]] = []

    def step(self, pose, reference_now, reference_next, eta=None, **keywords):  # type: ignore[no-untyped-def]
        self.calls.append(keywords)
        return V, W


def test_the_imu_frame_round_trips_and_a_version_1_codec_knows_it_not() -> None:
    imu = Imu(12.345, 0.1, -0.503, 0.045, 0.08, 100, False, True)
    frame = DuRoboCodec().encode(imu, 7)
    assert len(frame) == 7 + 16
    events = DuRoboCodec().decoder(Direction.ROBOT_TO_HOST).feed(frame, 0.0)
    assert events == [Received(7, imu)]
    old = DuRoboCodec("1")
    with pytest.raises(ValueError, match="version 1 of the protocol"):
        old.encode(GetImu(), 3)
    request = encode_frame(0x06, 3, b"")
    assert old.decoder(Direction.HOST_TO_ROBOT).feed(request, 0.0) == [
        Rejected(3, RejectReason.UNKNOWN_TYPE)
    ]
    assert RejectReason.UNKNOWN_TYPE.error_code == ErrorCode.UNKNOWN_TYPE
    with pytest.raises(ValueError, match="version: got '2'"):
        DuRoboCodec("2")


def test_the_emulated_imu_reads_a_turn_by_the_protocol_s_definitions() -> None:
    """Physics of a steady turn with a constant skid to the right: gyro w, a_x = w eta,
    a_y = w v; and the first window, from rest, holds the speed's change over it."""
    robot = RobotSpec(motor_time_constant_s=0.0)
    physics = RobotPhysics(robot, lambda t: ETA, (0.0, 0.0, 0.0))
    imu = EmulatedImu(ImuSpec(gyro_noise_rad_s=0.0, accel_noise_m_s2=0.0), physics, None)  # type: ignore[arg-type]
    left, right = (V - W * 0.15) / 0.05, (V + W * 0.15) / 0.05
    physics.set_command(left, right)
    physics.advance(0.1)
    window, gyro, accel_x, accel_y = imu.true_means()
    assert window == pytest.approx(0.1)
    assert accel_x == pytest.approx(V / 0.1 + W * ETA, rel=1e-9)  # from rest to V at once
    physics.advance(0.35)
    window, gyro, accel_x, accel_y = imu.true_means()
    assert window == pytest.approx(0.25)
    assert gyro == pytest.approx(W, rel=1e-12)
    assert accel_x == pytest.approx(W * ETA, rel=1e-9)
    assert accel_y == pytest.approx(W * V, rel=1e-9)


def _run(server: PtyServer, tmp_path: Path, seconds: float = 1.5):  # type: ignore[no-untyped-def]
    robot = DuRobo(server.port, reply_timeout_s=0.05, retries=2)
    controller = RecordingController()
    log_path = tmp_path / "run.csv"
    try:
        with CycleLog(log_path) as log:
            summary = MacLoop(
                robot, controller, StraightLine(), LoopSettings(0.1, seconds), [log]
            ).run()
    finally:
        robot.close()
    assert summary.error is None and summary.ended_by == "duration"
    return robot, controller, summary, read_cycle_log(log_path)


def test_a_1_1_robot_s_imu_reaches_the_controller_and_the_log(
    emulator: Emulator, tmp_path: Path
) -> None:
    spec = EmulatorSpec(
        robot=RobotSpec(motor_time_constant_s=0.0),
        imu=ImuSpec(
            gyro_noise_rad_s=0.0,
            accel_noise_m_s2=0.0,
            gyro_bias_rad_s=BIAS_G,
            accel_bias_m_s2=(BIAS_AX, BIAS_AY),
        ),
        seed=5,
    )
    server = emulator(spec, eta_m_s=lambda t: ETA)
    robot, controller, summary, rows = _run(server, tmp_path)
    assert robot.has_imu and summary.has_imu
    # the probe, then one per cycle with STATE (more where a lost reply was asked again)
    assert len(server.host_messages(GetImu)) >= 1 + summary.cycles - summary.missed_states
    # the first cycle's window began at connect; from the third the turn is steady
    handed = [call["imu"] for call in controller.calls]
    assert handed[0] is None
    steady = [imu for imu in handed[2:] if imu is not None]
    assert summary.imu_cycles >= len(steady) >= len(handed) - 4
    for gyro, accel_x, accel_y in steady:
        # the wire carries milli-units
        assert gyro == pytest.approx(W + BIAS_G, abs=1.5e-3)
        assert accel_x == pytest.approx(W * ETA + BIAS_AX, abs=1.5e-3)
        assert accel_y == pytest.approx(W * V + BIAS_AY, abs=1.5e-3)
    logged = [row for row in rows if row["event"] == "ok"]
    assert all(row["imu_window_s"] is not None for row in logged)
    # a window of about a period with samples (a GET_IMU asked again after a lost reply
    # answers the short window since the first)
    full = [
        row for row in logged[2:] if row["imu_samples"] and abs(row["imu_window_s"] - 0.1) < 0.05
    ]
    assert len(full) >= len(logged) - 4
    assert [row["gyro_z_rad_s"] for row in full] == pytest.approx(
        [W + BIAS_G] * len(full), abs=1.5e-3
    )
    assert any("IMU: its means reached the controller" in line for line in summary.lines())


@pytest.mark.parametrize("protocol", ["1", "1.1"])
def test_a_robot_without_an_imu_runs_as_before(
    emulator: Emulator, tmp_path: Path, protocol: str
) -> None:
    """A version-1 robot (GET_IMU is an unknown type to it) and a 1.1 robot without an IMU
    both answer the probe with ERROR code 2; the loop then sends what it always sent and
    steps the controller without an IMU."""
    server = emulator(EmulatorSpec(protocol=protocol, seed=6))
    robot, controller, summary, rows = _run(server, tmp_path, seconds=1.0)
    assert robot.has_imu is False and not summary.has_imu
    assert summary.link.error_replies == 1
    probes = server.host_messages(GetImu)
    if protocol == "1":  # dropped by the robot's decoder, answered with ERROR 2
        assert probes == [] and [r.reason for r in server.rejected] == [RejectReason.UNKNOWN_TYPE]
    else:
        assert len(probes) == 1 and server.rejected == []
    kinds = [type(frame.message) for frame in server.received]
    after_connect = kinds[kinds.index(SetWatchdog) + 1 :]
    assert set(after_connect) <= {GetState, SetWheels, Stop, GetImu}
    assert after_connect.count(GetImu) == (1 if protocol == "1.1" else 0)  # the probe only
    assert kinds[: kinds.index(SetWatchdog)] == [Ping, Stop]
    assert all("imu" not in call for call in controller.calls)
    assert all(row["gyro_z_rad_s"] is None for row in rows)
    assert not any("IMU" in line for line in summary.lines())
    with pytest.raises(LinkError, match="has no IMU"):
        robot.read_imu()


def test_a_version_1_robot_with_an_imu_is_refused() -> None:
    with pytest.raises(ValueError, match="protocol version 1 has no IMU"):
        EmulatorSpec(protocol="1", imu=ImuSpec())
    assert math.isfinite(ImuSpec().accel_noise_m_s2)


def test_mactrack_run_fuses_the_imu_and_logs_it_in_the_log_and_the_bag(
    emulator: Emulator, config: Path, tmp_path: Path
) -> None:
    """``mactrack run`` with the MAC controller on a 1.1 robot with an IMU that skids at
    0.03 m/s: every cycle's IMU reply is in the log and in the bag's ``/diagnostics``, and the
    estimate of the skid finds the emulator's."""
    imu = ImuSpec(gyro_bias_rad_s=BIAS_G, accel_bias_m_s2=(BIAS_AX, BIAS_AY))
    server = emulator(EmulatorSpec(start_pose=START_POSE, imu=imu, seed=7), eta_m_s=lambda t: ETA)
    bag, log = tmp_path / "run-bag", tmp_path / "run.csv"
    arguments = ["--duration", "4", "--log", str(log), "--bag", str(bag)]
    returncode, stdout, stderr = finish(start_run(server.port, config, *arguments))
    assert returncode == 0, stderr
    assert "IMU: its means reached the controller in" in stdout
    rows = [row for row in read_cycle_log(log) if row["event"] == "ok"]
    # every cycle read the IMU; its samples are the window's at 1 kHz (the first cycle's window
    # began at the probe on connecting, and may be shorter than a sample)
    assert len(rows) >= 30 and all(row["imu_samples"] is not None for row in rows)
    for row in rows:
        assert abs(row["imu_samples"] - 1000.0 * row["imu_window_s"]) <= 1.0, row
    topics = read_topics(bag)
    logged = {}
    for _, array in topics["/diagnostics"]:
        values = {kv.key: kv.value for kv in array.status[0].values}
        logged[float(values["lateness_s"])] = float(values["gyro_z_rad_s"])
    assert [logged[row["lateness_s"]] for row in rows] == [row["gyro_z_rad_s"] for row in rows]
    late = [row["eta_m_s"] for row in rows[-10:]]
    assert abs(float(np.mean(late)) - ETA) < 0.015


@pytest.mark.parametrize(
    ("arguments", "has_imu"),
    [(["--imu", "--imu-bias", "0.01", "0.02", "-0.03"], True), (["--protocol", "1"], False)],
)
def test_mactrack_emulate_serves_a_robot_with_an_imu_or_of_version_1(
    tmp_path: Path, arguments: list[str], has_imu: bool
) -> None:
    link = tmp_path / "robot"
    process = mactrack_cli("emulate", "--link", str(link), *arguments)
    try:
        assert process.stdout is not None
        assert process.stdout.readline().startswith(f"emulating a DU ROBO on {link}")
        with DuRobo(str(link)) as robot:
            robot.connect(watchdog_s=0.3)
            assert robot.has_imu is has_imu
            if has_imu:
                readings = []
                # a window that holds IMU samples (one right after the probe may hold none)
                wait_for(lambda: readings.append(robot.read_imu()) or readings[-1].samples > 0)
                # standing still: the gyro's bias, within the noise of a short window
                assert readings[-1].gyro_z_rad_s == pytest.approx(0.01, abs=0.05)
    finally:
        process.send_signal(signal.SIGTERM)
        returncode, _, _ = finish(process)
    assert returncode == 0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--protocol", "1", "--imu"], "--protocol 1: a version-1 robot has no IMU"),
        (["--imu-bias", "0.1", "0.2"], "argument --imu-bias: expected 3 arguments"),
        (["--protocol", "2"], "argument --protocol: invalid choice: '2'"),
    ],
)
def test_mactrack_emulate_rejects_bad_imu_arguments(
    tmp_path: Path, arguments: list[str], message: str
) -> None:
    process = mactrack_cli("emulate", "--link", str(tmp_path / "robot"), *arguments)
    returncode, _, stderr = finish(process)
    assert returncode == 2
    assert message in stderr and "Traceback" not in stderr
