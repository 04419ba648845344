"""``mactrack emulate``: serve an emulated DU ROBO on a pseudo-terminal."""

from __future__ import annotations

import argparse
import dataclasses
import math
import signal
from collections.abc import Callable
from contextlib import ExitStack
from types import FrameType
from typing import Any

from mactrack.emulator import EmulatorSpec, FaultSpec, ImuSpec, PtyServer, RobotSpec, SensorSpec
from mactrack.emulator.device import DEFAULT_WATCHDOG_S
from mactrack.errors import ConfigError


def _number(low: float, high: float = math.inf) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[low, high]``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and low <= value <= high):
            expected = (
                f"a number between {low:g} and {high:g}"
                if math.isfinite(high)
                else f"a number >= {low:g}"
            )
            raise argparse.ArgumentTypeError(f"got {text!r}; expected {expected}")
        return value

    return parse


def _count(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``[low, high]``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"got {text!r}; expected an integer {low}..{high}")
        return value

    return parse


def register(subparsers: Any) -> None:
    """Add the ``emulate`` subcommand."""
    parser = subparsers.add_parser(
        "emulate",
        description=(
            "Create a pseudo-terminal that behaves as a DU ROBO (seed eq. 6 with skid, motor "
            "lag, encoders, compass, position fix, watchdog, optional faults) and make PATH a "
            "symbolic link to it, so that `mactrack run --port PATH` can open it. Serves until "
            "SIGINT/SIGTERM or --duration."
        ),
    )
    parser.add_argument("--link", required=True, metavar="PATH", help="symbolic link to create")
    parser.add_argument(
        "--config",
        metavar="FILE",
        help="take wheel radius, axle length, wheel-speed limit, start pose and skid (with "
        "[skid] full_speed) from FILE",
    )
    parser.add_argument(
        "--eta",
        type=_number(-10.0, 10.0),
        metavar="M_S",
        help="constant skid velocity [m/s] (overrides the config's [skid])",
    )
    parser.add_argument(
        "--start",
        type=_number(-1e6, 1e6),
        nargs=3,
        metavar=("X", "Y", "HEADING_DEG"),
        help="start pose (default: the config's [sim], else 0 0 0)",
    )
    parser.add_argument("--seed", type=_count(0, 2**32 - 1), default=0, help="noise seed")
    parser.add_argument(
        "--duration",
        type=_number(0.0),
        metavar="S",
        help="serve this long [s] (default: until stopped)",
    )
    parser.add_argument(
        "--truth-log", metavar="FILE", help="JSON lines of the true pose at every STATE reply"
    )
    robot = parser.add_argument_group("robot")
    robot.add_argument("--ticks-per-rev", type=_count(1, 0xFFFF), default=RobotSpec.ticks_per_rev)
    robot.add_argument(
        "--motor-lag",
        type=_number(0.0, 10.0),
        metavar="S",
        default=RobotSpec.motor_time_constant_s,
        help="motor time constant [s]",
    )
    robot.add_argument(
        "--watchdog-ms",
        type=_number(0.0, 0xFFFF),
        metavar="MS",
        default=DEFAULT_WATCHDOG_S * 1e3,
        help="watchdog at power-on [ms]",
    )
    sensors = parser.add_argument_group("sensors")
    sensors.add_argument(
        "--compass-noise-deg",
        type=_number(0.0, 180.0),
        default=SensorSpec.compass_noise_deg,
        metavar="DEG",
    )
    sensors.add_argument(
        "--declination-deg",
        type=_number(-180.0, 180.0),
        default=SensorSpec.declination_deg,
        metavar="DEG",
        help="magnetic north's angle east of the world's north",
    )
    sensors.add_argument(
        "--fix-noise",
        type=_number(0.0, 10.0),
        default=SensorSpec.fix_noise_m,
        metavar="M",
        help="std of the position fix per axis [m]",
    )
    sensors.add_argument(
        "--fix-period",
        type=_number(0.0, 3600.0),
        metavar="S",
        default=SensorSpec.fix_period_s,
        help="one fix per S seconds (0: a fix with every STATE)",
    )
    sensors.add_argument(
        "--encoder-offset",
        type=_count(0, 0xFFFF),
        metavar="TICKS",
        default=SensorSpec.encoder_offset_ticks,
        help="encoder count at start",
    )
    imu = parser.add_argument_group("IMU (protocol 1.1)")
    imu.add_argument(
        "--imu",
        action="store_true",
        help="the robot has an IMU at H (GET_IMU answers its means); implied by a --config "
        "with [sensors.imu], whose noise and biases it then takes",
    )
    imu.add_argument(
        "--imu-noise",
        type=_number(0.0, 100.0),
        nargs=2,
        metavar=("GYRO_RAD_S", "ACCEL_M_S2"),
        help=f"std of a 0.1 s mean (default {ImuSpec.gyro_noise_rad_s:g} rad/s, "
        f"{ImuSpec.accel_noise_m_s2:g} m/s^2)",
    )
    imu.add_argument(
        "--imu-bias",
        type=_number(-10.0, 10.0),
        nargs=3,
        metavar=("GYRO_RAD_S", "AX_M_S2", "AY_M_S2"),
        help="the IMU's biases (default 0 0 0)",
    )
    imu.add_argument(
        "--protocol",
        choices=("1", "1.1"),
        default="1.1",
        help="the protocol version the robot speaks; a version-1 robot knows no GET_IMU "
        "(default 1.1)",
    )
    faults = parser.add_argument_group("faults")
    faults.add_argument(
        "--garbage",
        type=_number(0.0, 1.0),
        default=0.0,
        metavar="P",
        help="share of replies preceded by garbage bytes",
    )
    faults.add_argument(
        "--drop", type=_number(0.0, 1.0), default=0.0, metavar="P", help="share of replies not sent"
    )
    faults.add_argument(
        "--late",
        type=_number(0.0, 1.0),
        default=0.0,
        metavar="P",
        help="share of replies sent late",
    )
    faults.add_argument(
        "--late-delay",
        type=_number(0.0, 60.0),
        default=FaultSpec.late_delay_s,
        metavar="S",
        help="delay of a late reply [s]",
    )
    for name, what in (
        ("--mute-after", "stop answering"),
        ("--disconnect-after", "close the link"),
        ("--motor-fault-after", "disable the motors with a fault"),
    ):
        faults.add_argument(
            name,
            type=_number(0.0),
            metavar="S",
            help=f"{what} S seconds after the host's first frame",
        )
    parser.set_defaults(handler=emulate)


def _imu_spec(args: argparse.Namespace, from_config: ImuSpec | None) -> ImuSpec | None:
    """The IMU of ``--imu``, ``--imu-noise`` and ``--imu-bias`` (over the config's)."""
    given = args.imu or args.imu_noise is not None or args.imu_bias is not None
    if not given and from_config is None:
        return None
    if args.protocol == "1":
        raise ConfigError(
            "--protocol 1: a version-1 robot has no IMU; expected --protocol 1.1 with --imu, "
            "--imu-noise, --imu-bias or a config's [sensors.imu]"
        )
    spec = from_config or ImuSpec()
    if args.imu_noise is not None:
        spec = dataclasses.replace(
            spec, gyro_noise_rad_s=args.imu_noise[0], accel_noise_m_s2=args.imu_noise[1]
        )
    if args.imu_bias is not None:
        gyro, accel_x, accel_y = args.imu_bias
        spec = dataclasses.replace(spec, gyro_bias_rad_s=gyro, accel_bias_m_s2=(accel_x, accel_y))
    return spec


def _config_imu(path: str) -> ImuSpec | None:
    """The IMU of a config file's ``[sensors.imu]``, if any."""
    from mactrack import load_config

    sensors = load_config(path).sensors
    if sensors is None or sensors.imu is None:
        return None
    imu = sensors.imu
    return ImuSpec(
        gyro_noise_rad_s=imu.gyro_noise,
        accel_noise_m_s2=imu.accel_noise,
        gyro_bias_rad_s=imu.gyro_bias,
        accel_bias_m_s2=imu.accel_bias,
    )


def _from_config(
    path: str, constant_eta: bool
) -> tuple[RobotSpec, tuple[float, float, float], Callable[[float], float] | None]:
    """Robot build, start pose and (unless ``constant_eta``) skid profile of a config file."""
    from mactrack import load_config

    config = load_config(path)
    robot = RobotSpec(
        wheel_radius_m=config.robot.wheel_radius,
        axle_length_m=config.robot.axle_length,
        wheel_speed_max_rad_s=(
            RobotSpec.wheel_speed_max_rad_s
            if config.robot.wheel_speed_max is None
            else config.robot.wheel_speed_max
        ),
        skid_full_speed_m_s=config.skid.full_speed,
    )
    x_m, y_m = config.sim.start
    start = (float(x_m), float(y_m), math.radians(config.sim.start_heading_deg))
    if constant_eta:
        return robot, start, None
    from mactrack.skid import skid_from_config

    profile = skid_from_config(config)
    return robot, start, lambda t: float(profile.eta(t))


def _constant(value_m_s: float) -> Callable[[float], float]:
    """A skid profile that is ``value_m_s`` at all times."""
    return lambda t: value_m_s


def emulate(args: argparse.Namespace) -> int:
    """Handler of ``mactrack emulate``; returns the exit status."""
    robot = RobotSpec()
    start = (0.0, 0.0, 0.0)
    eta_m_s = _constant(0.0 if args.eta is None else args.eta)
    if args.config is not None:
        robot, start, profile = _from_config(args.config, constant_eta=args.eta is not None)
        eta_m_s = profile or eta_m_s
    if args.start is not None:
        x_m, y_m, heading_deg = args.start
        start = (x_m, y_m, math.radians(heading_deg))
    spec = EmulatorSpec(
        robot=dataclasses.replace(
            robot, ticks_per_rev=args.ticks_per_rev, motor_time_constant_s=args.motor_lag
        ),
        sensors=SensorSpec(
            compass_noise_deg=args.compass_noise_deg,
            declination_deg=args.declination_deg,
            fix_noise_m=args.fix_noise,
            fix_period_s=args.fix_period,
            encoder_offset_ticks=args.encoder_offset,
        ),
        faults=FaultSpec(
            garbage_fraction=args.garbage,
            drop_fraction=args.drop,
            late_fraction=args.late,
            late_delay_s=args.late_delay,
            mute_after_s=args.mute_after,
            disconnect_after_s=args.disconnect_after,
            motor_fault_after_s=args.motor_fault_after,
        ),
        watchdog_s=args.watchdog_ms / 1e3,
        start_pose=start,
        seed=args.seed,
        imu=_imu_spec(args, _config_imu(args.config) if args.config is not None else None),
        protocol=args.protocol,
    )
    with ExitStack() as stack:
        truth_log = None
        if args.truth_log is not None:
            try:
                truth_log = stack.enter_context(open(args.truth_log, "w", encoding="utf-8"))
            except OSError as error:
                raise ConfigError(
                    f"--truth-log: cannot write {args.truth_log!r} ({error.strerror}); "
                    "expected a writable file path"
                ) from None
        server = stack.enter_context(PtyServer(spec, eta_m_s, args.link, truth_log))

        def request_stop(signum: int, frame: FrameType | None) -> None:
            server.request_stop()

        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, request_stop)
        print(f"emulating a DU ROBO on {args.link} -> {server.slave_path}", flush=True)
        server.serve(args.duration)
        print(
            f"served {len(server.received)} frames from the host, dropped "
            f"{len(server.rejected)} bad ones",
            flush=True,
        )
    return 0
