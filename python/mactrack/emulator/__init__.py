"""An emulated DU ROBO on a pseudo-terminal, for running the driver and the MAC loop without
the lab robot (docs/protocol.md; seed eq. 6 for its motion)."""

from mactrack.emulator.device import DEFAULT_WATCHDOG_S, DuRoboDevice, EmulatorSpec, TruthSample
from mactrack.emulator.faults import FaultSpec
from mactrack.emulator.imu import ImuSpec
from mactrack.emulator.physics import RobotPhysics, RobotSpec
from mactrack.emulator.sensors import SensorSpec
from mactrack.emulator.server import HostFrame, PtyServer

__all__ = [
    "DEFAULT_WATCHDOG_S",
    "DuRoboDevice",
    "EmulatorSpec",
    "FaultSpec",
    "HostFrame",
    "ImuSpec",
    "PtyServer",
    "RobotPhysics",
    "RobotSpec",
    "SensorSpec",
    "TruthSample",
]
