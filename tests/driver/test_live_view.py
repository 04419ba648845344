"""``mactrack run --foxglove PORT``: the run served live over a WebSocket, watched by a client
on localhost speaking Foxglove's protocol, the messages decoded by rosbags."""

from __future__ import annotations

import csv
import json
import math
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from bagread import TYPESTORE
from pty_support import PATIENCE_S
from test_commands import START_POSE, cycle_counts, finish, start_run
from websockets.exceptions import ConnectionClosedOK
from websockets.sync.client import connect

from mactrack.emulator import EmulatorSpec, PtyServer

Emulator = Callable[..., PtyServer]
#: Foxglove's WebSocket subprotocol, and the opcode of a message frame.
SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01
WATCHED = ("/mactrack/pose", "/cmd_vel", "/diagnostics")


def test_a_client_on_localhost_sees_every_cycle_live(
    emulator: Emulator, config: Path, tmp_path: Path
) -> None:
    server = emulator(EmulatorSpec(start_pose=START_POSE), eta_m_s=lambda t: 0.03)
    log = tmp_path / "run.csv"
    process = start_run(
        server.port, config, "--duration", "4", "--log", str(log), "--foxglove", "0"
    )
    assert process.stdout is not None
    first = process.stdout.readline()  # printed before the robot is connected
    assert first.startswith("foxglove: serving the run on ws://127.0.0.1:"), first
    url = first.split()[-1]
    received: dict[str, list[tuple[int, object]]] = {topic: [] for topic in WATCHED}
    # everything the server sends until the run ends and closes it, kept as it comes and
    # decoded after: this process also serves the emulated robot, whose replies must not wait
    channels: dict[int, dict] = {}
    frames: list[bytes] = []
    with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=PATIENCE_S) as client:
        try:
            while True:
                frame = client.recv(timeout=PATIENCE_S)
                if isinstance(frame, bytes):
                    frames.append(frame)
                    continue
                message = json.loads(frame)
                if message["op"] == "advertise":
                    watched = [c for c in message["channels"] if c["topic"] in WATCHED]
                    channels.update({c["id"]: c for c in watched})
                    subscriptions = [{"id": c["id"], "channelId": c["id"]} for c in watched]
                    client.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
        except ConnectionClosedOK:
            pass
    for frame in frames:
        opcode, subscription, log_time_ns = struct.unpack_from("<BIQ", frame)
        assert opcode == MESSAGE_DATA
        channel = channels[subscription]
        assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg"
        decoded = TYPESTORE.deserialize_cdr(frame[13:], channel["schemaName"])
        received[channel["topic"]].append((log_time_ns, decoded))
    returncode, stdout, stderr = finish(process)
    assert returncode == 0, stderr
    with log.open() as file:
        rows = list(csv.DictReader(file))
    # a cycle that starts a whole period late (a loaded machine) is skipped, not run
    cycles, planned, skipped = cycle_counts(stdout)
    assert planned == 40 and len(rows) == cycles and cycles + skipped == 40
    # every cycle from the first subscribed one on, in order, with the run's values
    poses = received["/mactrack/pose"]
    assert poses and received["/cmd_vel"] and received["/diagnostics"]
    by_time = {round(float(row["robot_time_s"]) * 1000): row for row in rows}
    seen = [round(t / 1e6) for t, _ in poses]
    expected = [ms for ms in sorted(by_time) if ms >= seen[0]]
    # the last cycle's message races the server's stop at the end of the run (foxglove-sdk
    # stops without draining what is queued): on a loaded machine it may not go out
    assert seen in (expected, expected[:-1])
    for log_time_ns, message in poses:
        row = by_time[round(log_time_ns / 1e6)]
        pose = message.pose  # type: ignore[attr-defined]
        assert (pose.position.x, pose.position.y) == (float(row["x_m"]), float(row["y_m"]))
        yaw = 2 * math.atan2(pose.orientation.z, pose.orientation.w)
        assert math.isclose(yaw, float(row["yaw_rad"]), abs_tol=1e-12)
    commands = {t: m.twist for t, m in received["/cmd_vel"]}  # type: ignore[attr-defined]
    for log_time_ns, twist in commands.items():
        row = by_time[round(log_time_ns / 1e6)]
        assert (twist.linear.x, twist.angular.z) == (float(row["v_m_s"]), float(row["w_rad_s"]))
    statuses = [m.status[0] for _, m in received["/diagnostics"]]  # type: ignore[attr-defined]
    assert all(s.hardware_id == server.port for s in statuses)


def test_a_bad_port_is_one_clear_line(emulator: Emulator, config: Path) -> None:
    server = emulator(EmulatorSpec(start_pose=START_POSE))
    returncode, _, stderr = finish(start_run(server.port, config, "--foxglove", "70000"))
    assert returncode == 2
    assert "argument --foxglove: got '70000'; expected a port from 0 to 65535" in stderr
    assert "Traceback" not in stderr and server.received == []


def test_without_foxglove_sdk_the_option_names_the_extra(emulator: Emulator, config: Path) -> None:
    server = emulator(EmulatorSpec(start_pose=START_POSE))
    script = (
        "import sys; sys.modules['foxglove'] = None\n"
        "from mactrack.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    arguments = ["run", "--port", server.port, "--config", str(config), "--foxglove", "0"]
    result = subprocess.run(
        [sys.executable, "-c", script, *arguments], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 1
    assert result.stderr.strip() == (
        "mactrack run: error: the Foxglove view needs foxglove-sdk, which is not installed; "
        "install the live extra: pip install 'mactrack[live]'"
    )
    assert server.received == []
