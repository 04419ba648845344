"""The configuration file (TOML) of docs/scenarios.md: loading, validation, typed access.

Every run — the command-line tool, the simulator, the benchmarks, the tests — goes through
:func:`load_config` or :func:`config_from_dict`. Units are SI (m, s, rad, m/s, rad/s) except
keys ending in ``_deg``. Unknown sections and keys, wrong types and out-of-range values raise
:class:`~mactrack.errors.ConfigError` with a message that names the key, its value and what
is allowed, e.g. ``controller.epsilon = 1.5: expected a number with 0 <= epsilon < 1, or
absent for its default``.

Each key is a dataclass field whose metadata (:func:`_spec`) holds its kind, its check, what
is allowed and a one-line ``doc``; :mod:`mactrack.config_reference` writes the reference
(``mactrack config --defaults``, docs/configuration.md) from them. A configuration file must
name its path: a file without a ``[path]`` section with a ``kind`` is an error (data given in
Python takes the defaults of what it leaves out, the figure-eight among them).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mactrack._core import settings_problem, settings_schema
from mactrack.errors import ConfigError

# --------------------------------------------------------------------------- field helpers


def _spec(
    default: Any, kind: str, check: Callable[[Any], bool] | None, expected: str, doc: str = ""
) -> Any:
    """A dataclass field whose metadata says how the loader checks it (``kind``, ``check``,
    ``expected``: what is allowed, with the unit in brackets) and what it means (``doc``)."""
    return field(
        default=default,
        metadata={"kind": kind, "check": check, "expected": expected, "doc": doc},
    )


def _positive(x: float) -> bool:
    return x > 0


def _non_negative(x: float) -> bool:
    return x >= 0


def _any(_: Any) -> bool:
    return True


# --------------------------------------------------------------------------- sections


#: Every controller setting, by name (``mactrack._core.settings_schema``): the Rust core
#: owns their defaults, units, ranges and descriptions; the ``[robot]``, ``[controller]`` and
#: ``[estimator]`` sections below are those settings, key for key.
SETTINGS_SCHEMA: dict[str, dict[str, Any]] = {entry["name"]: entry for entry in settings_schema()}

#: The loader's type check for each kind of owned setting.
_OWNED_KINDS = {
    "number": "float",
    "optional number": "float?",
    "integer": "int",
    "flag": "bool",
    "numbers3": "floats:3",
}


def _owned(name: str) -> Any:
    """A dataclass field for the controller setting ``name``: default, kind and description
    from the Rust settings owner; its range is checked there too (:func:`settings_problem`)."""
    entry = SETTINGS_SCHEMA[name]
    kind = (
        "choice:" + ",".join(entry["choices"])
        if entry["kind"] == "choice"
        else _OWNED_KINDS[entry["kind"]]
    )
    return field(
        default=entry["default"],
        metadata={
            "kind": kind,
            "check": None,
            "expected": entry["expected"],
            "doc": entry["doc"],
            "unit": entry["unit"],
        },
    )


@dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: geometry and limits of the differential-drive robot."""

    wheel_radius: float = _owned("wheel_radius")
    axle_length: float = _owned("axle_length")
    c: float = _owned("c")
    v_max: float = _owned("v_max")
    w_max: float = _owned("w_max")
    wheel_speed_max: float | None = _owned("wheel_speed_max")
    accel_max: float | None = _owned("accel_max")
    angular_accel_max: float | None = _owned("angular_accel_max")
    wheel_time_constant: float | None = _owned("wheel_time_constant")
    friction: float | None = _owned("friction")


@dataclass(frozen=True)
class ControllerConfig:
    """``[controller]``: the MAC law (seed §4) and where its skid velocity comes from."""

    T: float = _owned("T")
    order: int = _owned("order")
    epsilon: float | None = _owned("epsilon")
    output: str = _owned("output")
    pose_weights: tuple[float, float, float] = _owned("pose_weights")
    reference: str = _owned("reference")
    prediction: str = _owned("prediction")
    crab: bool = _owned("crab")
    lateral_time_constant: float | None = _owned("lateral_time_constant")
    skid: str = _owned("skid")
    skid_rate: str = _owned("skid_rate")
    delay_steps: int = _owned("delay_steps")
    rho: float = _owned("rho")
    max_iterations: int = _owned("max_iterations")
    step_tolerance: float = _owned("step_tolerance")


@dataclass(frozen=True)
class EstimatorConfig:
    """``[estimator]``: the online skid estimator (``controller.skid = "estimate"``).

    The measurement noise defaults to the ``[sensors]`` section when it is present; without
    either the estimator learns it from the poses.
    """

    position_noise: float | None = _owned("position_noise")
    heading_noise_deg: float | None = _owned("heading_noise_deg")
    eta_noise: float = _owned("eta_noise")
    eta_rate_noise: float = _owned("eta_rate_noise")
    eta_jerk_noise: float = _owned("eta_jerk_noise")
    position_process_noise: float = _owned("position_process_noise")
    heading_process_noise: float = _owned("heading_process_noise")
    use_imu: bool = _owned("use_imu")
    gyro_noise: float | None = _owned("gyro_noise")
    accel_noise: float | None = _owned("accel_noise")
    gyro_bias_walk: float = _owned("gyro_bias_walk")
    accel_bias_walk: float = _owned("accel_bias_walk")
    eta_jerk_noise_with_imu: float = _owned("eta_jerk_noise_with_imu")
    grip_hold_time: float = _owned("grip_hold_time")
    wheel_bias_time_constant: float = _owned("wheel_bias_time_constant")


#: The configuration sections whose keys are controller settings.
OWNED_SECTIONS = ("robot", "controller", "estimator")


@dataclass(frozen=True)
class PathConfig:
    """``[path]``: the reference path; each kind reads its own keys, the others are errors."""

    kind: str = _spec(
        "figure8",
        "choice:figure8,circle,line,waypoints,polyline",
        None,
        "",
        "the path's shape (required in a file); each kind reads its own keys",
    )
    size: float = _spec(
        2.0, "float", _positive, "a number > 0 [m]", "figure8: half-width A; circle: radius"
    )
    period: float = _spec(40.0, "float", _positive, "a number > 0 [s]", "one lap")
    speed: float = _spec(
        0.4, "float", _positive, "a number > 0 [m/s]", "speed along the path, by arc length"
    )
    heading_deg: float = _spec(
        45.0,
        "float",
        _any,
        "a finite number [deg]",
        "direction from sim.start, counter-clockwise from x",
    )
    points: tuple[tuple[float, float], ...] = _spec(
        (),
        "points",
        lambda p: len(p) >= 2,
        "a list of at least 2 points [[x, y], ...] [m]",
        "the points in the world frame (give points or file)",
    )
    file: Path | None = _spec(
        None,
        "file",
        None,
        "a CSV file name, relative to the configuration file",
        "the points from a CSV file, columns x, y [m], a header row allowed (instead of points)",
    )
    closed: bool = _spec(
        False,
        "bool",
        None,
        "true or false",
        "true: a loop back to the first point, run round and round; false: the reference "
        "stands at the last point from the end of the path on",
    )
    tension: float = _spec(
        5.0,
        "float",
        _non_negative,
        "a number >= 0",
        "0: the cubic spline (natural, or periodic when closed); larger keeps the curve nearer "
        "the straight lines between the points where they turn sharply, turning tighter there "
        "(through corners, a polyline is what is drawn)",
    )
    corner_radius: float = _spec(
        0.5, "float", _positive, "a number > 0 [m]", "radius of the arcs that round the corners"
    )
    timing: str = _spec(
        "own",
        "choice:own,traction",
        None,
        "",
        "own: the path's own timing (period, or speed); traction: its geometry run as fast as "
        "the robot's limits and the floor's grip allow, never faster than its own timing, from "
        "rest to rest on an open path (mactrack.traction, docs/physics.md)",
    )
    grip_share: float = _spec(
        0.35,
        "float",
        lambda share: 0 < share <= 1,
        "a number with 0 < grip_share <= 1",
        "timing = traction: the share of robot.friction x g [m/s^2] the path may ask for at H, "
        "along and across it together; the default leaves room for a caster that carries part "
        "of the weight, the wheel forces that turn a centre of mass ahead of the axle, and the "
        "controller's corrections (docs/physics.md)",
    )


#: The keys of the timing, which every path kind uses.
TIMING_KEYS = ("timing", "grip_share")
#: The keys each path kind uses (``kind`` aside).
PATH_KEYS = {
    "figure8": ("size", "period", *TIMING_KEYS),
    "circle": ("size", "period", *TIMING_KEYS),
    "line": ("speed", "heading_deg", *TIMING_KEYS),
    "waypoints": ("points", "file", "speed", "closed", "tension", *TIMING_KEYS),
    "polyline": ("points", "file", "speed", "corner_radius", "closed", *TIMING_KEYS),
}

#: What each path kind is (the reference and ``mactrack config --defaults`` print these).
PATH_KINDS = {
    "figure8": "the lemniscate of Gerono through the origin, x = A sin(W t), "
    "y = A sin(W t) cos(W t), W = 2 pi / period (seed §5.1)",
    "circle": "a counter-clockwise circle of radius size through the origin, heading +x at t = 0",
    "line": "a straight line from sim.start at speed along heading_deg, without end",
    "waypoints": "a smooth curve through the points (a cubic spline with tension, curvature "
    "continuous), run at speed",
    "polyline": "straight lines between the points, each corner rounded by an arc of "
    "corner_radius, run at speed; a closed loop starts on its first line, where the arc of "
    "the first point ends",
}


@dataclass(frozen=True)
class SkidTerm:
    """One term of ``[skid].terms``; eta(t) is the sum of the terms (docs/scenarios.md)."""

    kind: str
    value: float = 0.0
    amplitude: float = 0.0
    omega: float = 0.0
    phase: float = 0.0
    times: tuple[float, ...] = ()
    values: tuple[float, ...] = ()
    file: Path | None = None


@dataclass(frozen=True)
class SkidConfig:
    """``[skid]``: the skid velocity eta(t) [m/s] of the plant, a sum of terms, which acts in
    full while the wheels move and fades out as they stop (docs/scenarios.md)."""

    terms: tuple[SkidTerm, ...] = ()
    full_speed: float = _spec(
        0.05,
        "float",
        _non_negative,
        "a number >= 0 [m/s]",
        "wheel rim speed above which eta acts in full; below it eta fades in proportion, to 0 "
        "at standstill, so a standing robot stays put; 0: eta acts at any speed",
    )


@dataclass(frozen=True)
class SensorsConfig:
    """``[sensors]``: what the controller sees of the true pose (absent: the true pose)."""

    position_noise: float = _spec(
        0.005, "float", _non_negative, "a number >= 0 [m]", "std of the position fix, per axis"
    )
    heading_noise_deg: float = _spec(
        0.5, "float", _non_negative, "a number >= 0 [deg]", "std of the heading"
    )
    seed: int = _spec(1, "int", _non_negative, "an integer >= 0", "seed of the noise")
    #: ``[sensors.imu]``: the robot's IMU, absent without one.
    imu: ImuConfig | None = None


@dataclass(frozen=True)
class ImuConfig:
    """``[sensors.imu]``: an IMU at H (DU ROBO protocol 1.1): gyro and accelerometer window
    means over each period of the true motion, with noise, biases and their random walks
    (absent: no IMU; present, the estimator fuses it unless estimator.use_imu = false)."""

    accel_noise: float = _spec(
        0.01,
        "float",
        _non_negative,
        "a number >= 0 [m/s^2]",
        "std of the accelerometer's window mean, per axis",
    )
    gyro_noise: float = _spec(
        0.002, "float", _non_negative, "a number >= 0 [rad/s]", "std of the gyro's window mean"
    )
    accel_bias: tuple[float, float] = _spec(
        (0.0, 0.0),
        "floats:2",
        None,
        "2 numbers [bx, by] [m/s^2]",
        "the accelerometer's bias at the start, forward and left",
    )
    gyro_bias: float = _spec(0.0, "float", _any, "a finite number [rad/s]", "the gyro's bias")
    accel_bias_walk: float = _spec(
        0.0,
        "float",
        _non_negative,
        "a number >= 0 [m/s^2/sqrt(s)]",
        "density of the accelerometer biases' random walk (0: constant biases)",
    )
    gyro_bias_walk: float = _spec(
        0.0,
        "float",
        _non_negative,
        "a number >= 0 [rad/s/sqrt(s)]",
        "density of the gyro bias' random walk (0: a constant bias)",
    )


@dataclass(frozen=True)
class PlantConfig:
    """``[plant]``: the simulated robot."""

    delay_steps: int = _spec(
        0,
        "int",
        lambda d: 0 <= d <= 50,
        "an integer with 0 <= delay_steps <= 50",
        "input delay of the simulated robot [samples]; tell the law with controller.delay_steps",
    )
    substeps: int = _spec(
        20,
        "int",
        lambda n: 1 <= n <= 1000,
        "an integer with 1 <= substeps <= 1000",
        "RK4 substeps per sampling period",
    )
    wheel_time_constant: float = _spec(
        0.0,
        "float",
        lambda tau: 0 <= tau <= 1,
        "a number with 0 <= wheel_time_constant <= 1 [s] (0: ideal wheels)",
        "time constant of the simulated wheels' speed loops (first order); tell the "
        "controller with robot.wheel_time_constant",
    )


@dataclass(frozen=True)
class SimConfig:
    """``[sim]``: duration and start pose."""

    duration: float = _spec(80.0, "float", _positive, "a number > 0 [s]", "length of the run")
    start: tuple[float, float] = _spec(
        (0.0, 0.0), "floats:2", None, "2 numbers [x, y] [m]", "start position of H"
    )
    start_heading_deg: float = _spec(
        30.0, "float", _any, "a finite number [deg]", "start heading, counter-clockwise from x"
    )


@dataclass(frozen=True)
class MetricsConfig:
    """``[metrics]``: how the errors of a run are summed up (docs/scenarios.md)."""

    settle_time: float = _spec(
        10.0,
        "float",
        _non_negative,
        "a number >= 0 [s]",
        'the "settled" metrics leave out the first settle_time seconds',
    )


@dataclass(frozen=True)
class Config:
    """A validated configuration: one attribute per section."""

    robot: RobotConfig = RobotConfig()
    controller: ControllerConfig = ControllerConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    path: PathConfig = PathConfig()
    skid: SkidConfig = SkidConfig()
    sensors: SensorsConfig | None = None
    plant: PlantConfig = PlantConfig()
    sim: SimConfig = SimConfig()
    metrics: MetricsConfig = MetricsConfig()
    #: The file this configuration was read from, if any.
    source: Path | None = None

    @property
    def steps(self) -> int:
        """The number of sampling periods in the run: ``round(sim.duration / controller.T)``."""
        return int(round(self.sim.duration / self.controller.T))

    def with_changes(self, changes: Mapping[str, Mapping[str, Any]]) -> Config:
        """A copy with ``{section: {key: value}}`` changed, validated like a file.

        ``[skid]`` is replaced as a whole. A new ``path.kind`` starts the path afresh (the old
        kind's keys are dropped), and ``path.points`` and ``path.file`` replace each other.
        """
        data = self.to_dict()
        for section, keys in changes.items():
            data.setdefault(section, {})
            if section == "skid":
                data[section] = dict(keys)
                continue
            if section == "path":
                if keys.get("kind", data[section].get("kind")) != data[section].get("kind"):
                    data[section] = {}
                for given, other in (("points", "file"), ("file", "points")):
                    if given in keys:
                        data[section].pop(other, None)
            data[section].update(keys)
        return config_from_dict(
            data, base_dir=self.source.parent if self.source else None, source=self.source
        )

    def to_dict(self) -> dict[str, Any]:
        """The configuration as TOML-shaped data (paths as strings, tuples as lists)."""
        data: dict[str, Any] = {}
        for section in SECTIONS:
            value = getattr(self, section)
            if value is None:
                continue
            if section == "skid":
                data["skid"] = {
                    "terms": [_term_to_dict(t) for t in value.terms],
                    "full_speed": value.full_speed,
                }
            elif section == "path":
                keys = ("kind",) + PATH_KEYS[value.kind]
                data["path"] = {
                    k: _plain(getattr(value, k))
                    for k in keys
                    if getattr(value, k) not in (None, ())
                }
            else:
                data[section] = {
                    f.name: _plain(getattr(value, f.name))
                    for f in dataclasses.fields(value)
                    if getattr(value, f.name) is not None
                }
                if section == "sensors" and value.imu is not None:
                    data[section]["imu"] = {
                        f.name: _plain(getattr(value.imu, f.name))
                        for f in dataclasses.fields(value.imu)
                    }
        return data


#: The sections of a configuration and their dataclasses.
SECTIONS: dict[str, type] = {
    "robot": RobotConfig,
    "controller": ControllerConfig,
    "estimator": EstimatorConfig,
    "path": PathConfig,
    "skid": SkidConfig,
    "sensors": SensorsConfig,
    "plant": PlantConfig,
    "sim": SimConfig,
    "metrics": MetricsConfig,
}

#: The tables inside sections (``[sensors.imu]``) and their dataclasses.
SUBSECTIONS: dict[str, type] = {"sensors.imu": ImuConfig}

#: The keys of each skid term kind, with their defaults (None: required).
SKID_TERM_KEYS: dict[str, dict[str, Any]] = {
    "constant": {"value": None},
    "sine": {"amplitude": None, "omega": None, "phase": 0.0},
    "steps": {"times": None, "values": None},
    "csv": {"file": None},
}

#: What each skid term kind adds to eta(t), with the units of its keys.
SKID_TERM_DOCS = {
    "constant": "value [m/s] at all times",
    "sine": "amplitude [m/s] sin(omega [rad/s] t + phase [rad]); phase defaults to 0",
    "steps": "piecewise constant: values [m/s] holds before times[0] [s], then after each "
    "time (one more value than times)",
    "csv": "the table of file, columns t [s] and eta [m/s] (a header row allowed), linear "
    "between rows and held beyond them; relative to the configuration file",
}

# --------------------------------------------------------------------------- loading


def load_config(path: str | Path) -> Config:
    """Reads and validates a TOML configuration file.

    Relative file names inside it (a skid ``csv`` term) are resolved against the file's
    directory. Raises :class:`ConfigError` naming the offending key.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} does not exist") from None
    except OSError as error:
        raise ConfigError(f"config file {str(path)!r} cannot be read: {error.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
    if "path" not in data:
        raise ConfigError(
            f"{path}: no [path] section: a run needs its reference path, e.g. [path] "
            'kind = "figure8" (mactrack config --defaults lists every key)'
        )
    if isinstance(data["path"], Mapping) and "kind" not in data["path"]:
        raise ConfigError(
            f"{path}: path.kind is missing: expected one of "
            + ", ".join(repr(k) for k in PATH_KEYS)
        )
    return config_from_dict(data, base_dir=path.parent, source=path.resolve())


def config_from_toml(text: str, base_dir: Path | None = None) -> Config:
    """Validates configuration text in TOML (absent sections take their defaults; only
    :func:`load_config` insists on a ``[path]``)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"not valid TOML: {error}") from None
    return config_from_dict(data, base_dir=base_dir)


def config_from_dict(
    data: Mapping[str, Any], base_dir: Path | None = None, source: Path | None = None
) -> Config:
    """Validates TOML-shaped data (``{section: {key: value}}``) into a :class:`Config`."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"a configuration is a table of sections, got {type(data).__name__}")
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ConfigError(f"unknown section [{unknown[0]}]: expected one of {', '.join(SECTIONS)}")
    sections: dict[str, Any] = {}
    for name, cls in SECTIONS.items():
        raw = data.get(name)
        if raw is None:
            continue
        if not isinstance(raw, Mapping):
            raise ConfigError(f"[{name}] must be a table of keys, got {raw!r}")
        if name == "skid":
            sections[name] = _skid_section(raw, base_dir)
        elif name == "sensors":
            sections[name] = _sensors_section(raw, base_dir)
        else:
            if name == "path":
                _check_path_keys(raw)
            sections[name] = _section(name, cls, raw, base_dir)
            if name == "path":
                _check_path_points(raw)
    config = Config(source=source, **sections)
    _check_across_sections(config)
    return config


def _section(name: str, cls: type, raw: Mapping[str, Any], base_dir: Path | None) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls) if f.metadata}
    unknown = sorted(set(raw) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key {name}.{unknown[0]}: expected one of {', '.join(fields)}")
    values = {key: _value(f"{name}.{key}", raw[key], fields[key].metadata, base_dir) for key in raw}
    return cls(**values)


def _value(key: str, value: Any, meta: Mapping[str, Any], base_dir: Path | None = None) -> Any:
    """Type-checks and range-checks one value by its field's metadata; a ``file`` is resolved
    against ``base_dir``, the configuration file's directory."""
    kind: str = meta["kind"]
    check = meta["check"]
    expected: str = meta["expected"]
    if kind == "file":
        return _existing_file(key, value, base_dir)
    if kind.startswith("choice:"):
        options = kind.split(":", 1)[1].split(",")
        if value not in options:
            raise ConfigError(
                f"{key} = {value!r}: expected one of {', '.join(repr(o) for o in options)}"
            )
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{key} = {value!r}: expected {expected}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} = {value!r}: expected {expected}")
    elif kind in ("float", "float?"):
        value = _number(key, value, expected)
    elif kind.startswith("floats:"):
        count = int(kind.split(":")[1])
        if not isinstance(value, list | tuple) or len(value) != count:
            raise ConfigError(f"{key} = {value!r}: expected {expected}")
        value = tuple(_number(key, v, expected) for v in value)
    elif kind == "points":
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{key} = {value!r}: expected {expected}")
        points = []
        for point in value:
            if not isinstance(point, list | tuple) or len(point) != 2:
                raise ConfigError(f"{key} = {value!r}: expected {expected}")
            points.append((_number(key, point[0], expected), _number(key, point[1], expected)))
        value = tuple(points)
    if check is not None and not check(value):
        raise ConfigError(f"{key} = {_plain(value)!r}: expected {expected}")
    return value


def _number(key: str, value: Any, expected: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{key} = {value!r}: expected {expected}")
    number = float(value)
    if not math.isfinite(number):
        raise ConfigError(f"{key} = {value!r}: expected {expected}")
    return number


def _check_path_keys(raw: Mapping[str, Any]) -> None:
    """A ``[path]`` uses only its kind's keys."""
    kind = raw.get("kind", PathConfig.kind)
    if kind not in PATH_KEYS:
        return  # the choice check reports it
    used = PATH_KEYS[kind]
    for key in raw:
        if key != "kind" and key in PATH_KEYS_ALL and key not in used:
            raise ConfigError(
                f"path.{key} is not used by path.kind = {kind!r} (its keys: {', '.join(used)})"
            )


def _check_path_points(raw: Mapping[str, Any]) -> None:
    """A path drawn through points has them: ``points`` or ``file``, one of the two."""
    kind = raw.get("kind", PathConfig.kind)
    if "points" in PATH_KEYS[kind]:
        given = [key for key in ("points", "file") if key in raw]
        if len(given) != 1:
            raise ConfigError(
                f"path.kind = {kind!r} needs its points: expected either points = [[x, y], ...] "
                f'or file = "points.csv", got {" and ".join(given) or "neither"}'
            )


PATH_KEYS_ALL = {key for keys in PATH_KEYS.values() for key in keys}


def _sensors_section(raw: Mapping[str, Any], base_dir: Path | None) -> SensorsConfig:
    """``[sensors]`` with its ``[sensors.imu]`` table, if any."""
    keys = {k: v for k, v in raw.items() if k != "imu"}
    sensors: SensorsConfig = _section("sensors", SensorsConfig, keys, base_dir)
    if "imu" not in raw:
        return sensors
    imu = raw["imu"]
    if not isinstance(imu, Mapping):
        raise ConfigError(f"[sensors.imu] must be a table of keys, got {imu!r}")
    return dataclasses.replace(sensors, imu=_section("sensors.imu", ImuConfig, imu, base_dir))


def _skid_section(raw: Mapping[str, Any], base_dir: Path | None) -> SkidConfig:
    names = [f.name for f in dataclasses.fields(SkidConfig)]
    unknown = sorted(set(raw) - set(names))
    if unknown:
        raise ConfigError(f"unknown key skid.{unknown[0]}: expected one of {', '.join(names)}")
    terms = raw.get("terms", [])
    if not isinstance(terms, list):
        raise ConfigError(f"skid.terms = {terms!r}: expected a list of tables")
    keys = _section("skid", SkidConfig, {k: v for k, v in raw.items() if k != "terms"}, base_dir)
    return dataclasses.replace(
        keys, terms=tuple(_skid_term(i, t, base_dir) for i, t in enumerate(terms))
    )


def _skid_term(index: int, raw: Any, base_dir: Path | None) -> SkidTerm:
    where = f"skid.terms[{index}]"
    if not isinstance(raw, Mapping):
        raise ConfigError(
            f'{where} = {raw!r}: expected a table such as {{ kind = "constant", value = 0.03 }}'
        )
    kind = raw.get("kind")
    if kind not in SKID_TERM_KEYS:
        raise ConfigError(
            f"{where}.kind = {kind!r}: expected one of "
            + ", ".join(repr(k) for k in SKID_TERM_KEYS)
        )
    keys = SKID_TERM_KEYS[kind]
    unknown = sorted(set(raw) - set(keys) - {"kind"})
    if unknown:
        raise ConfigError(
            f"unknown key {where}.{unknown[0]} for kind = {kind!r}: expected {', '.join(keys)}"
        )
    missing = [k for k, default in keys.items() if default is None and k not in raw]
    if missing:
        raise ConfigError(f"{where} (kind = {kind!r}) needs {missing[0]}")
    values = {k: raw.get(k, default) for k, default in keys.items()}
    if kind in ("constant", "sine"):
        n = {k: _number(f"{where}.{k}", v, "a finite number") for k, v in values.items()}
        if kind == "constant":
            return SkidTerm(kind=kind, value=n["value"])
        return SkidTerm(kind=kind, amplitude=n["amplitude"], omega=n["omega"], phase=n["phase"])
    if kind == "steps":
        times = _number_list(f"{where}.times", values["times"])
        levels = _number_list(f"{where}.values", values["values"])
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ConfigError(f"{where}.times = {list(times)}: expected increasing times [s]")
        if len(levels) != len(times) + 1:
            raise ConfigError(
                f"{where}.values has {len(levels)} entries: expected len(times) + 1 = "
                f"{len(times) + 1} (the level before the first time, then after each)"
            )
        return SkidTerm(kind=kind, times=times, values=levels)
    return SkidTerm(kind=kind, file=_existing_file(f"{where}.file", values["file"], base_dir))


def _existing_file(key: str, file: Any, base_dir: Path | None) -> Path:
    """The file a key names, resolved against the configuration file's directory."""
    if not isinstance(file, str) or not file:
        raise ConfigError(f"{key} = {file!r}: expected a file name")
    path = Path(file)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if not path.is_file():
        raise ConfigError(f"{key} = {file!r}: no such file ({path})")
    return path.resolve()


def _number_list(key: str, value: Any) -> tuple[float, ...]:
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{key} = {value!r}: expected a list of numbers")
    return tuple(_number(key, v, "a list of finite numbers") for v in value)


def controller_settings(config: Config) -> dict[str, Any]:
    """The controller settings of ``config``: its ``[robot]``, ``[controller]`` and
    ``[estimator]`` keys, one to one (the keywords of :class:`mactrack.MacController`)."""
    return {
        f.name: getattr(getattr(config, section), f.name)
        for section in OWNED_SECTIONS
        for f in dataclasses.fields(getattr(config, section))
    }


def _check_across_sections(config: Config) -> None:
    problem = settings_problem(controller_settings(config))
    if problem is not None:
        key, message = problem
        raise ConfigError(f"{SETTINGS_SCHEMA[key]['section']}.{message}")
    if config.metrics.settle_time >= config.sim.duration:
        raise ConfigError(
            f"metrics.settle_time = {config.metrics.settle_time}: expected less than "
            f"sim.duration = {config.sim.duration} [s]"
        )
    if config.steps < 1:
        raise ConfigError(
            f"sim.duration = {config.sim.duration}: expected at least one sampling period "
            f"controller.T = {config.controller.T} [s]"
        )


def _term_to_dict(term: SkidTerm) -> dict[str, Any]:
    keys = SKID_TERM_KEYS[term.kind]
    out: dict[str, Any] = {"kind": term.kind}
    for key in keys:
        out[key] = _plain(getattr(term, key))
    return out


def _plain(value: Any) -> Any:
    """TOML-shaped copies: tuples become lists, paths strings."""
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return copy.copy(value)
