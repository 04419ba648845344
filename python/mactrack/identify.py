"""The wheels' lag, the input delay and the yaw shortfall of a robot, fitted to a run's log.

What a log holds (docs/identify.md):

- the commanded wheel speeds, held from the moment each command reached the robot until the
  next (``left_rad_s``, ``right_rad_s`` of a ``mactrack run`` log: what was sent, after the
  scaling into the robot's limit; ``/cmd_vel`` of a bag, turned into wheel speeds with the
  bag's ``r`` and ``l`` and limited as the simulated robot limits it);
- the measured wheel speeds: the encoders' **mean** speed over the window between two
  readings (``v_odom_m_s``, ``w_odom_rad_s`` of a run: the ticks counted between two STATEs
  over the robot's time between them; ``/odom`` of a bag: the mean over the period before);
- the heading measured independently of the wheels (the compass of a run, the measured pose
  of a simulation), for the yaw shortfall.

The model (docs/identify.md): each wheel speed follows its command with a first-order lag of
time constant ``tau`` and a gain ``g``, the command acting ``d`` periods after it was sent
(on a robot, plus a fitted share of its cycle's work time: the controller's step and the
link),

    omega(t + h) = g u + (omega(t) - g u) exp(-h / tau)    while the command u holds,

and a window's measurement is the mean of ``omega`` over the window, integrated exactly. A
window mean is not the speed at its end: fitting the samples as instantaneous speeds would
mistake the mean's own lag of about half a window's worth of response for the wheels'.

The fit: for each delay ``d`` in ``0 .. max_delay`` and each ``tau`` the response is linear in
the gain and in the wheels' unknown speed at the first window, which least squares gives in
closed form; ``tau`` minimises the sum of squared residuals (a grid in ``log tau`` refined by
golden sections); the delay is the one with the least residual. Its standard error comes from
the curvature of the residual at the optimum (Gauss-Newton), the quality line from the share
of the measurements' variance the fit explains and how much worse the next-best delay fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mactrack.errors import ConfigError
from mactrack.kinematics import wheel_speeds

FloatArray = NDArray[np.float64]

#: Largest input delay the fit tries by default [samples].
DEFAULT_MAX_DELAY = 5
#: The range of time constants the fit searches [s] (``[robot] wheel_time_constant`` allows
#: 0 to 1 s; below TAU_MIN the wheels are ideal to any log's resolution).
TAU_MIN_S = 1e-4
TAU_MAX_S = 1.0
#: Fewest measured windows a fit needs.
MIN_WINDOWS = 20
#: The commands must move the wheels by at least this much (standard deviation of the
#: commanded wheel speeds' changes between commands) [rad/s].
MIN_EXCITATION_RAD_S = 1e-3
#: Least span of the odometry's heading for a yaw shortfall [rad].
MIN_TURN_RAD = 1.0
#: The clock of a DU ROBO's STATE wraps after 2^32 ms (docs/protocol.md).
_ROBOT_CLOCK_MODULUS_S = 2**32 / 1000.0


@dataclass(frozen=True)
class WheelRecord:
    """A log read for identification: commands, window means, headings."""

    #: What was read, for messages: ``"log file 'run.csv'"``.
    source: str
    #: Sampling period T [s].
    period_s: float
    #: When each command reached the wheels, before any input delay [s].
    command_t_s: FloatArray
    #: The commanded wheel speeds, left and right [rad/s], one row per command.
    command: FloatArray
    #: Each measurement's window [start, end] [s], one row per window.
    window_s: FloatArray
    #: The encoders' mean wheel speeds over each window, left and right [rad/s].
    measured: FloatArray
    #: The heading's change over each window, measured apart from the wheels [rad] (NaN
    #: where it is not known).
    heading_change_rad: FloatArray
    #: The odometry's turn over each window [rad].
    odometry_turn_rad: FloatArray
    #: How long each command's cycle worked after its STATE (``work_s`` of a run's log):
    #: the command reached the robot within it [s]; None for a simulation, whose commands
    #: act at their stamps.
    command_work_s: FloatArray | None = None


@dataclass(frozen=True)
class LagFit:
    """The fitted first-order wheels: ``tau``, the delay and how well they fit."""

    #: Time constant of the wheels' speed loops [s] (0: ideal to the log's resolution).
    tau_s: float
    #: Its standard error [s] (Gauss-Newton, from the residual's curvature).
    tau_std_s: float
    #: The input delay [samples].
    delay_steps: int
    #: Gains of the left and right wheels (1: they reach the speed commanded).
    gain: tuple[float, float]
    #: RMS of the residual, both wheels [rad/s].
    residual_rms_rad_s: float
    #: Share of the measurements' variance the fit explains.
    r_squared: float
    #: The least residual RMS of each delay tried [rad/s], index = delay.
    delay_residuals_rad_s: tuple[float, ...]
    #: Windows scored.
    windows: int
    #: The share of each cycle's work after its STATE that passed before its command reached
    #: the wheels, fitted (None: the log has no work times; commands act at their stamps).
    transport_share: float | None
    #: That share of the median cycle's work [s].
    transport_s: float | None
    #: Which windows were scored (those of a command with a resent request were not).
    scored: NDArray[np.bool_] = field(repr=False)
    #: The fitted window means, left and right [rad/s], one row per window measured.
    fitted: FloatArray = field(repr=False)
    #: The windows fitted [start, end] [s] and their measurements [rad/s].
    window_s: FloatArray = field(repr=False)
    measured: FloatArray = field(repr=False)
    #: The fitted wheel speeds themselves: times [s] and speeds [rad/s] (left, right).
    trace_t_s: FloatArray = field(repr=False)
    trace_rad_s: FloatArray = field(repr=False)

    @property
    def delay_margin(self) -> float:
        """How much larger the residual of the next-best delay is (inf with one delay)."""
        others = [r for d, r in enumerate(self.delay_residuals_rad_s) if d != self.delay_steps]
        best = self.delay_residuals_rad_s[self.delay_steps]
        return min(others) / best if others and best > 0 else math.inf

    def quality(self) -> str:
        """``good``, ``fair`` or ``poor``, with the reasons when not good."""
        reasons = []
        if self.r_squared < 0.9:
            reasons.append(f"the fit explains {self.r_squared:.0%} of the speeds' variance")
        if self.tau_std_s > max(0.2 * self.tau_s, 0.25e-3):
            reasons.append(f"tau is uncertain by {self.tau_std_s * 1e3:.1f} ms")
        if self.delay_margin < 1.05:
            reasons.append(f"the next delay fits nearly as well ({self.delay_margin:.3f} x)")
        if any(abs(g - 1.0) > 0.1 for g in self.gain):
            reasons.append(
                "the wheels' gain is not 1 (a load or the wrong wheel radius/axle length)"
            )
        if not reasons:
            return "good"
        return ("fair: " if len(reasons) == 1 else "poor: ") + "; ".join(reasons)


@dataclass(frozen=True)
class YawFit:
    """The body's yaw rate over the odometry's (:func:`fit_yaw`)."""

    #: Body yaw rate / odometry yaw rate (1: the body turns as the wheels say).
    ratio: float
    #: Its standard error.
    ratio_std: float
    #: Windows used.
    windows: int
    #: The odometry's total turn over them [rad].
    turn_rad: float


# --------------------------------------------------------------------------- reading logs


def read_record(path: str | Path) -> WheelRecord:
    """The commands, window means and headings of a ``mactrack run`` log (``.csv`` or JSON
    lines) or of a bag of ``mactrack run``, ``simulate`` or ``physics`` (a directory)."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(
            f"--log {str(path)!r}: does not exist; expected a log of mactrack run (.csv, "
            ".jsonl) or a bag directory"
        )
    if path.is_dir():
        return _record_from_bag(path)
    from mactrack.driver.cyclelog import read_cycle_log

    return record_from_cycles(read_cycle_log(path), f"log file {str(path)!r}")


def record_from_cycles(rows: list[dict[str, Any]], source: str) -> WheelRecord:
    """The record of the cycle rows of ``mactrack run`` (:mod:`mactrack.driver.cyclelog`).

    A command reached the wheels at its cycle's STATE time (the robot's clock) plus a share
    of the cycle's work (``work_s``: the controller's step and the command's way to the
    robot, and the ACK's way back), which the fit finds. The
    window of a row's odometry runs from the previous STATE to its own. The measured wheel
    speeds come from the odometry's ``(v, w)`` with the ``r`` and ``l`` the commands were
    computed with, which the rows themselves give (their ``v``, ``w`` and wheel speeds).
    """
    commanded = [r for r in rows if r["left_rad_s"] is not None and r["right_rad_s"] is not None]
    if not commanded:
        raise ConfigError(
            f"{source}: no commanded wheel speeds (columns left_rad_s, right_rad_s); expected "
            "a log of mactrack run with its commands"
        )
    states = [r for r in rows if r["robot_time_s"] is not None]
    if not any(r["v_odom_m_s"] is not None for r in states):
        raise ConfigError(
            f"{source}: no wheel odometry (columns v_odom_m_s, w_odom_rad_s); expected a log "
            "of mactrack run with the encoders' speeds"
        )
    ks = np.array([r["k"] for r in rows], dtype=float)
    ts = np.array([r["t_s"] for r in rows], dtype=float)
    steps = np.diff(ks)
    period_s = float(np.median(np.diff(ts)[steps > 0] / steps[steps > 0])) if len(rows) > 1 else 0.0
    if not period_s > 0:
        raise ConfigError(f"{source}: fewer than 2 cycles; expected a log of a run")
    inverse = _wheel_map(commanded, source)
    robot_t = _unwrapped([r["robot_time_s"] for r in states])
    time_of = {r["k"]: t for r, t in zip(states, robot_t, strict=True)}
    command_t = np.array([time_of[r["k"]] for r in commanded if r["k"] in time_of])
    command = np.array(
        [[r["left_rad_s"], r["right_rad_s"]] for r in commanded if r["k"] in time_of]
    )
    work = np.array(
        [math.nan if r["work_s"] is None else r["work_s"] for r in commanded if r["k"] in time_of]
    )
    known_work = np.isfinite(work)
    work[~known_work] = float(np.median(work[known_work])) if known_work.any() else 0.0
    windows, measured, heading, turn = [], [], [], []
    for previous, row, start, end in zip(states, states[1:], robot_t, robot_t[1:], strict=False):
        if row["v_odom_m_s"] is None or row["w_odom_rad_s"] is None or not end > start:
            continue
        v, w = row["v_odom_m_s"], row["w_odom_rad_s"]
        windows.append((start, end))
        measured.append(inverse @ np.array([v, w]))
        if row["yaw_rad"] is not None and previous["yaw_rad"] is not None:
            heading.append(_wrap(row["yaw_rad"] - previous["yaw_rad"]))
        else:
            heading.append(math.nan)
        turn.append(w * (end - start))
    return WheelRecord(
        source=source,
        period_s=period_s,
        command_t_s=command_t,
        command=command.reshape(-1, 2),
        window_s=np.array(windows, dtype=float).reshape(-1, 2),
        measured=np.array(measured, dtype=float).reshape(-1, 2),
        heading_change_rad=np.array(heading, dtype=float),
        odometry_turn_rad=np.array(turn, dtype=float),
        command_work_s=work if known_work.any() else None,
    )


def _wheel_map(rows: list[dict[str, Any]], source: str) -> FloatArray:
    """The matrix taking ``(v, w)`` to the wheel speeds, as the rows' commands were made
    (``omega_l,r = v / r -+ w l / (2 r)``), by least squares over the unscaled commands;
    the default ``r`` and ``l`` for a part the rows leave undetermined."""
    from mactrack.config import RobotConfig

    robot = RobotConfig()
    over_r = 1.0 / robot.wheel_radius
    half_l_over_r = 0.5 * robot.axle_length / robot.wheel_radius
    plain = [r for r in rows if not r["saturated"] and r["v_m_s"] is not None]
    if plain:
        v = np.array([r["v_m_s"] for r in plain])
        w = np.array([r["w_rad_s"] for r in plain])
        left = np.array([r["left_rad_s"] for r in plain])
        right = np.array([r["right_rad_s"] for r in plain])
        if np.sum(v * v) > 1e-12:
            over_r = float(np.sum((left + right) * v) / (2.0 * np.sum(v * v)))
        if np.sum(w * w) > 1e-12:
            half_l_over_r = float(np.sum((right - left) * w) / (2.0 * np.sum(w * w)))
    if not (over_r > 0 and half_l_over_r > 0):
        raise ConfigError(
            f"{source}: its commands' wheel speeds do not follow from its (v, w) by any wheel "
            "radius and axle length; expected a log of mactrack run"
        )
    return np.array([[over_r, -half_l_over_r], [over_r, half_l_over_r]])


def _unwrapped(times_s: list[float]) -> FloatArray:
    """Robot times carried across the clock's wrap."""
    t = np.array(times_s, dtype=float)
    steps = np.diff(t)
    steps[steps < -_ROBOT_CLOCK_MODULUS_S / 2] += _ROBOT_CLOCK_MODULUS_S
    return np.concatenate([t[:1], t[0] + np.cumsum(steps)])


def _wrap(angle: float) -> float:
    return (angle + math.pi) % math.tau - math.pi


def _bag_values(topic: str, message: Any) -> tuple[float, ...]:
    """What :func:`_record_from_bag` keeps of a message: a command's or the odometry's
    ``(v, w)``, a cycle's work time, a pose's heading."""
    from mactrack.bag.reader import planar_yaw

    if topic == "/cmd_vel":
        return message.twist.linear.x, message.twist.angular.z
    if topic == "/diagnostics":
        return (_diagnostic_work_s(message),)
    if topic == "/odom":
        return message.twist.twist.linear.x, message.twist.twist.angular.z
    return (planar_yaw(message.pose.orientation),)


def _record_from_bag(directory: Path) -> WheelRecord:
    """The record of a mactrack bag: ``/cmd_vel`` at each cycle's stamp, ``/odom``'s twist
    the mean over the window since the previous ``/odom``, ``/mactrack/pose``'s heading."""
    from mactrack.bag import read_bag  # noqa: F401  (the bag extra's friendly error)
    from mactrack.bag.reader import read_rows
    from mactrack.config import RobotConfig
    from mactrack.kinematics import limit_command, limit_wheel_speeds

    source = f"bag {str(directory)!r}"
    topics = ("/cmd_vel", "/odom", "/mactrack/pose", "/diagnostics")
    info, rows = read_rows(directory, topics, _bag_values)
    if not rows["/cmd_vel"]:
        raise ConfigError(f"{source}: no commands (/cmd_vel); expected a bag of a run")
    odometry = np.array(rows["/odom"], dtype=float).reshape(-1, 3)
    odometry = odometry[np.isfinite(odometry).all(axis=1)]
    if len(odometry) == 0:
        raise ConfigError(
            f"{source}: no wheel odometry (/odom with speeds); expected a bag of a robot or "
            "a simulation with wheel encoders"
        )
    r = info.wheel_radius_m or RobotConfig().wheel_radius
    axle = info.axle_length_m or RobotConfig().axle_length
    commands = np.array(rows["/cmd_vel"], dtype=float)
    if info.hardware_id == "simulation":
        # the simulated robot clips each rim speed, then v and w (mactrack.kinematics)
        robot = RobotConfig(
            wheel_radius=r,
            axle_length=axle,
            v_max=info.v_max_m_s or RobotConfig().v_max,
            w_max=info.w_max_rad_s or RobotConfig().w_max,
            wheel_speed_max=info.wheel_speed_max_rad_s,
        )
        body = np.array([limit_command(robot, v, w) for v, w in commands[:, 1:]])
        wheels = np.column_stack(wheel_speeds(body[:, 0], body[:, 1], r, axle))
    else:
        # the driver scales both wheels into the limit (mactrack.driver.loop)
        wheels = np.column_stack(wheel_speeds(commands[:, 1], commands[:, 2], r, axle))
        if info.wheel_speed_max_rad_s is not None:
            limit = info.wheel_speed_max_rad_s
            wheels = np.array([limit_wheel_speeds(a, b, limit)[:2] for a, b in wheels])
    work = None
    if info.hardware_id != "simulation":
        work_at = {t: w for t, w in rows["/diagnostics"] if math.isfinite(w)}
        if work_at:
            work = np.array([work_at.get(t, math.nan) for t in commands[:, 0].tolist()])
            work[~np.isfinite(work)] = float(np.median(list(work_at.values())))
    period_s = info.period_s
    if not (math.isfinite(period_s) and period_s > 0):
        period_s = float(np.median(np.diff(commands[:, 0]))) if len(commands) > 1 else 0.0
    stamps = odometry[:, 0]
    all_stamps = np.array([row[0] for row in rows["/odom"]])
    # each /odom's window starts at the previous /odom's stamp, NaN or not
    starts = np.array(
        [all_stamps[all_stamps < t].max() if np.any(all_stamps < t) else math.nan for t in stamps]
    )
    keep = np.isfinite(starts)
    starts, stamps, odometry = starts[keep], stamps[keep], odometry[keep]
    poses = np.array(rows["/mactrack/pose"], dtype=float).reshape(-1, 2)
    heading_at = dict(zip(poses[:, 0].tolist(), poses[:, 1].tolist(), strict=True))
    heading = np.array(
        [
            _wrap(heading_at[b] - heading_at[a])
            if a in heading_at and b in heading_at
            else math.nan
            for a, b in zip(starts.tolist(), stamps.tolist(), strict=True)
        ]
    )
    measured = np.column_stack(wheel_speeds(odometry[:, 1], odometry[:, 2], r, axle))
    return WheelRecord(
        source=source,
        period_s=period_s,
        command_t_s=commands[:, 0],
        command=wheels,
        window_s=np.column_stack((starts, stamps)),
        measured=measured,
        heading_change_rad=heading,
        odometry_turn_rad=odometry[:, 2] * (stamps - starts),
        command_work_s=work,
    )


def _diagnostic_work_s(message: Any) -> float:
    """``work_s`` of a ``/diagnostics`` message of ``mactrack run`` [s], NaN without one."""
    for status in message.status:
        for pair in status.values:
            if pair.key == "work_s" and pair.value:
                return float(pair.value)
    return math.nan


# --------------------------------------------------------------------------- the lag


def check_record(record: WheelRecord, max_delay: int) -> None:
    """ConfigError naming the log when it cannot identify anything: too few windows, or
    commands that never change."""
    usable = int(np.sum(np.isfinite(record.measured).all(axis=1)))
    needed = max(MIN_WINDOWS, max_delay + 10)
    if len(record.command) == 0 or usable < needed:
        raise ConfigError(
            f"{record.source}: too short: {usable} measured windows and "
            f"{len(record.command)} commands; expected at least {needed} windows (a run of "
            f"{needed * record.period_s:g} s at T = {record.period_s:g} s)"
        )
    changes = np.diff(record.command, axis=0)
    if len(changes) == 0 or float(np.max(np.std(changes, axis=0))) < MIN_EXCITATION_RAD_S:
        raise ConfigError(
            f"{record.source}: no excitation: the commanded wheel speeds never change; "
            "expected a run whose commands move the wheels"
        )


def fit_lag(record: WheelRecord, max_delay: int = DEFAULT_MAX_DELAY) -> LagFit:
    """The first-order wheels that best explain ``record`` (module docs), delays 0 ..
    ``max_delay`` tried; ConfigError for a log that cannot tell."""
    if not (isinstance(max_delay, int) and 0 <= max_delay <= 50):
        raise ConfigError(f"--max-delay: got {max_delay!r}; expected an integer 0 .. 50")
    check_record(record, max_delay)
    keep = np.isfinite(record.measured).all(axis=1)
    windows = record.window_s[keep]
    measured = record.measured[keep]
    work, resent = _work_without_resends(record.command_work_s)

    def timeline(delay: int, share: float) -> _Timeline:
        switch_t = record.command_t_s + delay * record.period_s
        if work is not None:
            switch_t = switch_t + share * work
        return _Timeline(switch_t, record.command, windows, resent)

    def best_tau(line: _Timeline) -> tuple[float, float]:
        """The least mean squared residual over ``tau``, and that ``tau``."""
        tau = _minimise_tau(lambda tau: line.fit(tau, measured)[0])
        return line.fit(tau, measured)[0] / line.count, tau

    first_share = 0.5 if work is not None else 0.0
    costs = [best_tau(timeline(delay, first_share))[0] for delay in range(max_delay + 1)]
    delay = int(np.argmin(costs))
    share = first_share
    if work is not None:
        share = _golden(lambda x: best_tau(timeline(delay, x))[0], 0.0, 1.0, 12)
    line = timeline(delay, share)
    mean_square, tau = best_tau(line)
    costs[delay] = min(costs[delay], mean_square)
    cost, coefficients, fitted = line.fit(tau, measured)
    trace_t, trace = line.trace(max(tau, TAU_MIN_S), coefficients)
    count = line.count
    shifted = None if work is None else (lambda x: timeline(delay, x))
    tau_std = _tau_std(line, tau, share, shifted, measured, cost)
    scored = measured[line.scored]
    variance = float(np.sum((scored - scored.mean(axis=0)) ** 2))
    if tau <= 1.5 * TAU_MIN_S:
        tau = 0.0
    return LagFit(
        tau_s=tau,
        tau_std_s=tau_std,
        delay_steps=delay,
        gain=(float(coefficients[0, 0]), float(coefficients[0, 1])),
        residual_rms_rad_s=math.sqrt(cost / count),
        r_squared=1.0 - cost / variance if variance > 0 else 0.0,
        delay_residuals_rad_s=tuple(math.sqrt(c) for c in costs),
        windows=int(np.sum(line.scored)),
        transport_share=None if work is None else share,
        transport_s=None if work is None else float(share * np.median(work)),
        scored=line.scored,
        fitted=fitted,
        window_s=windows,
        measured=measured,
        trace_t_s=trace_t,
        trace_rad_s=trace,
    )


#: A cycle whose work took more than this many times the median resent a request.
RESENT_WORK_RATIO = 3.0


def _work_without_resends(
    work: FloatArray | None,
) -> tuple[FloatArray | None, NDArray[np.bool_] | None]:
    """The cycles' work with the median in place of any that took longer than
    :data:`RESENT_WORK_RATIO` times it, and which those were: a request resent after a
    lost reply makes a cycle's work say nothing of when its command reached the robot."""
    if work is None:
        return None, None
    typical = float(np.median(work))
    resent = work > RESENT_WORK_RATIO * typical
    return np.where(resent, typical, work), resent


def _golden(cost: Any, low: float, high: float, iterations: int) -> float:
    """The ``x`` in ``[low, high]`` of least ``cost(x)`` by golden sections (the ends
    included)."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    ends = [(cost(low), low), (cost(high), high)]
    a, b = high - ratio * (high - low), low + ratio * (high - low)
    fa, fb = cost(a), cost(b)
    for _ in range(iterations):
        if fa < fb:
            high, b, fb = b, a, fa
            a = high - ratio * (high - low)
            fa = cost(a)
        else:
            low, a, fa = a, b, fb
            b = low + ratio * (high - low)
            fb = cost(b)
    return min([*ends, (fa, a), (fb, b)])[1]


def _minimise_tau(cost: Any) -> float:
    """The ``tau`` in [TAU_MIN_S, TAU_MAX_S] of least ``cost(tau)``: a grid in log tau, then
    golden sections in log tau between its best point's neighbours."""
    grid = np.geomspace(TAU_MIN_S, TAU_MAX_S, 41)
    values = [cost(float(t)) for t in grid]
    best = int(np.argmin(values))
    low = math.log(grid[max(best - 1, 0)])
    high = math.log(grid[min(best + 1, len(grid) - 1)])
    refined = math.exp(_golden(lambda x: cost(math.exp(x)), low, high, 30))
    return refined if cost(refined) <= values[best] else float(grid[best])


def _tau_std(
    line: _Timeline,
    tau: float,
    share: float,
    shifted: Any,
    measured: FloatArray,
    cost: float,
) -> float:
    """Standard error of ``tau``, Gauss-Newton: ``sigma^2 (J^T J)^-1`` with the fitted means'
    sensitivities to ``tau`` (and to the transport share, when it was fitted: ``shifted(x)``
    is the time line with share ``x``) by central differences, gains and start speeds held."""
    coefficients = line.fit(tau, measured)[1]
    step = max(1e-3 * tau, 1e-6)
    low, high = max(tau - step, 0.5 * TAU_MIN_S), tau + step
    columns = [
        (line.fit(high, measured, coefficients)[2] - line.fit(low, measured, coefficients)[2])
        / (high - low)
    ]
    if shifted is not None:
        x_low, x_high = max(share - 0.02, 0.0), min(share + 0.02, 1.0)
        columns.append(
            (
                shifted(x_high).fit(tau, measured, coefficients)[2]
                - shifted(x_low).fit(tau, measured, coefficients)[2]
            )
            / (x_high - x_low)
        )
    jacobian = np.column_stack([c[line.scored].ravel() for c in columns])
    information = jacobian.T @ jacobian
    sigma2 = cost / max(line.count - 4 - len(columns), 1)
    try:
        covariance = sigma2 * np.linalg.inv(information)
    except np.linalg.LinAlgError:
        return math.inf
    variance = float(covariance[0, 0])
    return math.sqrt(variance) if variance > 0 else math.inf


class _Timeline:
    """The commands (switching at ``command_t_s``) and the windows on one time line: the
    first-order response to them, integrated over each window."""

    def __init__(
        self,
        command_t_s: FloatArray,
        command: FloatArray,
        windows: FloatArray,
        uncertain: NDArray[np.bool_] | None = None,
    ):
        start = float(windows[0, 0])
        edges = set(windows.ravel().tolist())
        edges.update(t for t in command_t_s.tolist() if start < t < windows[-1, 1])
        times = sorted(t for t in edges if t >= start)
        order = np.argsort(command_t_s, kind="stable")
        switch_t = command_t_s[order]
        values = command[order]
        # per segment: its length, its command (row of values, -1: none yet, i.e. 0), its
        # window (-1: between windows)
        self._segments: list[tuple[float, int, int]] = []
        self._windows = windows
        window = 0
        for a, b in zip(times, times[1:], strict=False):
            active = int(np.searchsorted(switch_t, a, side="right")) - 1
            while window < len(windows) and windows[window, 1] <= a:
                window += 1
            inside = window if window < len(windows) and windows[window, 0] <= a else -1
            self._segments.append((b - a, active, inside))
        self._values = [tuple(map(float, row)) for row in values]
        #: The windows the fit scores: not those in which a command of uncertain time
        #: (``uncertain``) switched, nor the next.
        self.scored = np.ones(len(windows), dtype=bool)
        if uncertain is not None:
            for t in command_t_s[uncertain].tolist():
                hit = int(np.searchsorted(windows[:, 1], t, side="right"))
                self.scored[hit : hit + 2] = False
        #: The measurements the fit scores (two per scored window).
        self.count = 2 * int(np.sum(self.scored))

    def responses(self, tau: float) -> tuple[FloatArray, FloatArray]:
        """The window means of the response to the commands (gain 1, at rest at the first
        window's start), per wheel, and of the response to a unit start speed."""
        n = len(self._windows)
        forced = np.zeros((n, 2))
        free = np.zeros(n)
        sl = sr = 0.0  # the forced speeds
        s0 = 1.0  # the free speed
        values = self._values
        for h, active, inside in self._segments:
            ul, ur = values[active] if active >= 0 else (0.0, 0.0)
            decay = math.exp(-h / tau)
            share = tau * (1.0 - decay)  # integral of exp(-t / tau) over the segment
            if inside >= 0:
                forced[inside, 0] += ul * h + (sl - ul) * share
                forced[inside, 1] += ur * h + (sr - ur) * share
                free[inside] += s0 * share
            sl = ul + (sl - ul) * decay
            sr = ur + (sr - ur) * decay
            s0 *= decay
        length = self._windows[:, 1] - self._windows[:, 0]
        return forced / length[:, None], free / length

    def trace(
        self, tau: float, coefficients: FloatArray, points: int = 8
    ) -> tuple[FloatArray, FloatArray]:
        """Times [s] and the fitted wheel speeds at them [rad/s] (``points`` per segment):
        the first-order response itself, not its window means."""
        times = [float(self._windows[0, 0])]
        speeds = [coefficients[1].copy()]
        forced = np.zeros(2)
        free = 1.0
        t = times[0]
        fractions = np.arange(1, points + 1) / points
        for h, active, _ in self._segments:
            u = np.array(self._values[active]) if active >= 0 else np.zeros(2)
            for fraction in fractions.tolist():
                decay = math.exp(-fraction * h / tau)
                times.append(t + fraction * h)
                speeds.append(
                    coefficients[0] * (u + (forced - u) * decay) + coefficients[1] * free * decay
                )
            decay = math.exp(-h / tau)
            forced = u + (forced - u) * decay
            free *= decay
            t += h
        return np.array(times), np.array(speeds)

    def fit(
        self, tau: float, measured: FloatArray, fixed: FloatArray | None = None
    ) -> tuple[float, FloatArray, FloatArray]:
        """Sum of squared residuals, the coefficients ``[[gain_l, gain_r], [start_l,
        start_r]]`` and the fitted window means at ``tau`` (coefficients by least squares,
        or ``fixed``)."""
        forced, free = self.responses(tau)
        coefficients = np.empty((2, 2)) if fixed is None else fixed
        fitted = np.empty_like(measured)
        scored = self.scored
        for wheel in range(2):
            basis = np.column_stack((forced[:, wheel], free))
            if fixed is None:
                solution, *_ = np.linalg.lstsq(basis[scored], measured[scored, wheel], rcond=None)
                coefficients[:, wheel] = solution
            fitted[:, wheel] = basis @ coefficients[:, wheel]
        return float(np.sum((measured[scored] - fitted[scored]) ** 2)), coefficients, fitted


# --------------------------------------------------------------------------- the yaw


def fit_yaw(record: WheelRecord) -> YawFit | None:
    """The yaw shortfall (:class:`YawFit`), or None when the log has no independent heading
    or the odometry's heading spans less than :data:`MIN_TURN_RAD`.

    The measured heading (its changes summed, so unwrapped) against the odometry's heading
    (its turns summed), by least squares with an offset: the heading's noise is white on the
    heading itself, not on its changes, so this is the efficient fit, and its standard error
    that of white noise on each reading."""
    keep = np.isfinite(record.heading_change_rad) & np.isfinite(record.odometry_turn_rad)
    heading = np.concatenate([[0.0], np.cumsum(record.heading_change_rad[keep])])
    odometry = np.concatenate([[0.0], np.cumsum(record.odometry_turn_rad[keep])])
    if len(odometry) < 4 or float(np.ptp(odometry)) < MIN_TURN_RAD:
        return None
    spread = odometry - odometry.mean()
    information = float(np.sum(spread * spread))
    ratio = float(np.sum(spread * (heading - heading.mean())) / information)
    residual = heading - heading.mean() - ratio * spread
    sigma2 = float(np.sum(residual**2)) / (len(odometry) - 2)
    turned = float(np.sum(np.abs(record.odometry_turn_rad[keep])))
    return YawFit(ratio, math.sqrt(sigma2 / information), int(np.sum(keep)), turned)


# --------------------------------------------------------------------------- the output


@dataclass(frozen=True)
class Identified:
    """Everything ``mactrack identify`` finds in a log."""

    record: WheelRecord
    lag: LagFit
    yaw: YawFit | None

    def lines(self) -> list[str]:
        """The report as a few lines of text."""
        lag = self.lag
        record = self.record
        lines = [
            f"{record.source}: {len(lag.measured)} windows of T = {record.period_s:g} s"
            + (
                ""
                if lag.windows == len(lag.measured)
                else f", {lag.windows} scored (not those after a cycle of over 3x the median work)"
            ),
            f"  wheel lag: tau = {lag.tau_s * 1e3:.1f} ms +- {lag.tau_std_s * 1e3:.1f} ms, "
            f"input delay {lag.delay_steps} samples, gains {lag.gain[0]:.3f} (left) "
            f"{lag.gain[1]:.3f} (right)",
            f"  residual: rms {lag.residual_rms_rad_s:.4f} rad/s, R^2 {lag.r_squared:.4f}; "
            "rms by delay "
            + ", ".join(f"{d}: {r:.4f}" for d, r in enumerate(lag.delay_residuals_rad_s)),
            f"  quality: {lag.quality()}",
        ]
        if lag.transport_share is not None and lag.transport_s is not None:
            lines.insert(
                2,
                f"  command transport: {lag.transport_share:.2f} of each cycle's work time "
                f"(median {lag.transport_s * 1e3:.1f} ms) before its command acted, fitted",
            )
        if self.yaw is None:
            lines.append(
                "  yaw shortfall: not known (no heading apart from the wheels, or too little "
                "turning)"
            )
        else:
            lines.append(
                f"  yaw shortfall: the body turns {self.yaw.ratio:.3f} +- "
                f"{self.yaw.ratio_std:.3f} of the odometry's turn ({self.yaw.windows} "
                f"windows, {self.yaw.turn_rad:.1f} rad turned)"
            )
        return lines


def identify(path: str | Path, max_delay: int = DEFAULT_MAX_DELAY) -> Identified:
    """Reads the log at ``path`` and fits its wheels' lag, delay and yaw shortfall."""
    record = read_record(path)
    return Identified(record, fit_lag(record, max_delay), fit_yaw(record))


def identified_changes(result: Identified) -> dict[str, dict[str, Any]]:
    """The configuration keys the fit sets: ``{section: {key: value}}``."""
    return {
        "robot": {"wheel_time_constant": round(min(result.lag.tau_s, TAU_MAX_S), 6)},
        "controller": {"delay_steps": result.lag.delay_steps},
    }


def identified_toml(result: Identified, base: Any | None = None) -> str:
    """The fitted keys as TOML that ``--config`` takes, the report as comments on top:
    ``base`` (a :class:`~mactrack.config.Config`) with them changed, else them alone with
    the default ``[path]`` (a configuration names its path)."""
    changes = identified_changes(result)
    if base is not None:
        data = base.with_changes(changes).to_dict()
    else:
        data = {**changes, "path": {"kind": "figure8"}}
    header = ["# mactrack identify"] + ["# " + line.strip() for line in result.lines()]
    if base is None:
        header.append("# [path] is the default figure-eight: put the path to track there")
    return "\n".join(header) + "\n\n" + toml_text(data)


def toml_text(data: dict[str, dict[str, Any]]) -> str:
    """TOML of ``{section: {key: value}}`` (values as :func:`~mactrack.config.to_dict` gives
    them: numbers, strings, booleans, lists, and the tables of ``[[skid.terms]]``)."""
    from mactrack.config_reference import toml_value

    out: list[str] = []
    for section, keys in data.items():
        tables = {
            k: v for k, v in keys.items() if isinstance(v, list) and v and isinstance(v[0], dict)
        }
        out.append(f"[{section}]")
        out += [f"{key} = {toml_value(value)}" for key, value in keys.items() if key not in tables]
        out.append("")
        for key, items in tables.items():
            for item in items:
                out.append(f"[[{section}.{key}]]")
                out += [f"{k} = {toml_value(v)}" for k, v in item.items()]
                out.append("")
    return "\n".join(out)
