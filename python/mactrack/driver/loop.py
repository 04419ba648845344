"""The real-time MAC loop on a DU ROBO: one control cycle every sampling period T.

Cycle ``k`` is due at ``t0 + k T``.  It reads STATE, fuses it into the pose of H
(:mod:`mactrack.driver.odometry`), asks the controller for ``(v, w)`` towards the reference at
``(k + sigma) T`` (seed eq. 20-25), turns that into wheel speeds with the robot's ``r`` and
``l`` (seed eq. 2-3), scales them into the robot's limit and sends SET_WHEELS. On a robot with
an IMU (protocol 1.1, probed at connect) each cycle also reads IMU after STATE and hands the
controller its means over the last period when the window holds data and lasted about one
period (``imu``); a robot without one (ERROR code 2 at connect) is run as before.

Deadline accounting: a cycle's lateness is how long after its due time it started; a cycle is
late when it finished after the next one was due; when a whole period was missed the loop
skips to the current period rather than running a backlog.  A cycle without STATE sends no
command (the robot's watchdog, set to a few periods at connect, stops the motors if this
goes on); when no valid reply came for ``robot_gone_periods`` periods the run ends with a
LinkError, and a port that fails (a device unplugged) ends it at once.  Whatever ends the
run (its duration, SIGINT/SIGTERM, an error), STOP is sent before the loop returns or raises,
and only then are the logs closed, with stop signals held so that neither is cut short.
Each cycle's row goes to every log (:class:`~mactrack.driver.cyclelog.CycleSink`: CSV or JSON
lines, a ROS 2 bag) through a :class:`~mactrack.driver.logthread.LogThread`, which writes them
in the middle of each period, while the loop sleeps; the summary says what logging cost the
loop and the thread per cycle.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from mactrack._core import SolveReport
from mactrack.driver.cyclelog import CYCLE_FIELDS, CycleSink
from mactrack.driver.logthread import LogThread
from mactrack.driver.messages import AckStatus, Info
from mactrack.driver.odometry import PoseEstimate, PoseEstimator
from mactrack.driver.robot import CommandError, DuRobo, LinkStats, NoReplyError
from mactrack.driver.shutdown import StopRequested, stop_signals_raise
from mactrack.errors import ConfigError, LinkError, MactrackError
from mactrack.kinematics import limit_wheel_speeds, wheel_speeds
from mactrack.paths import ReferencePath

_DISABLED_ACKS_LIMIT = 3


class RobotFault(MactrackError):
    """The robot reports that it cannot drive (motor fault, motors kept disabled)."""


class Controller(Protocol):
    """What the loop needs from a tracking controller (``mactrack.MacController``)."""

    @property
    def sigma(self) -> int:
        """Relative order: the reference is taken ``sigma`` periods ahead."""
        ...

    def step(
        self,
        pose: NDArray[np.float64],
        reference_now: NDArray[np.float64],
        reference_next: NDArray[np.float64],
        eta: float | None = None,
        odometry: tuple[float, float] | None = None,
        has_position: bool = True,
        imu: tuple[float, float, float] | None = None,
    ) -> tuple[float, float]:
        """``(v [m/s], w [rad/s])`` for the measured ``pose`` ``[x, y, theta]``, with the
        wheels' ``odometry`` over the last period, whether the pose came from a fix and the
        IMU's means ``(gyro_z, accel_x, accel_y)`` over the last period, if any."""
        ...

    @property
    def last_skid(self) -> tuple[float, float] | None:
        """The skid the last step used, ``(eta [m/s], eta_rate [m/s^2])``, if it reports one."""
        ...

    @property
    def last_report(self) -> SolveReport | None:
        """How the last step's solve (eq. 24) ended, if it reports it."""
        ...


@dataclass(frozen=True)
class LoopSettings:
    """Timing and safety settings of a run."""

    #: Sampling period T [s].
    period_s: float
    #: How long to track [s].
    duration_s: float
    #: Angle from the world's north to magnetic north, positive east [rad] (odometry module).
    declination_rad: float = 0.0
    #: Watchdog timeout set at connect, in periods.
    watchdog_periods: float = 3.0
    #: The run ends when no valid reply came for this many periods.
    robot_gone_periods: float = 3.0
    #: How long to wait for the first position fix before moving [s].
    first_fix_timeout_s: float = 1.0
    #: Errors "after settle" leave out the first seconds [s].
    settle_time_s: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "period_s",
            "duration_s",
            "watchdog_periods",
            "robot_gone_periods",
            "first_fix_timeout_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{name}: got {value!r}; expected a positive number")
        if not math.isfinite(self.declination_rad):
            raise ConfigError(
                f"declination_rad: got {self.declination_rad!r}; expected a finite angle"
            )

    @property
    def cycles(self) -> int:
        """Number of control cycles in ``duration_s``."""
        return max(1, round(self.duration_s / self.period_s))


@dataclass
class RunSummary:
    """What happened in one run."""

    port: str
    period_s: float
    planned_cycles: int
    cycles: int = 0
    skipped_cycles: int = 0
    late_cycles: int = 0
    lateness_s: list[float] = field(default_factory=list)
    missed_states: int = 0
    missed_acks: int = 0
    saturated_cycles: int = 0
    clipped_acks: int = 0
    watchdog_trips: int = 0
    fix_cycles: int = 0
    #: Whether the robot has an IMU (it answered GET_IMU at connect).
    has_imu: bool = False
    #: Cycles whose IMU means reached the controller; cycles without an IMU reply.
    imu_cycles: int = 0
    missed_imus: int = 0
    #: How long handing each cycle's row to the logs took the loop [s].
    log_write_s: list[float] = field(default_factory=list)
    #: How long writing each row to every log took the log thread [s].
    log_thread_s: list[float] = field(default_factory=list)
    position_errors_m: list[float] = field(default_factory=list)
    settled_errors_m: list[float] = field(default_factory=list)
    link: LinkStats = field(default_factory=LinkStats)
    info: Info | None = None
    ended_by: str = "not started"
    stop_acknowledged: bool = False
    stop_signal: int | None = None
    error: MactrackError | None = None

    @property
    def exit_status(self) -> int:
        """0 for a full run, 128 + signum when a signal ended it, the error's code after one."""
        if self.error is not None:
            return self.error.exit_code
        if self.stop_signal is not None:
            return 128 + self.stop_signal
        return 0

    def lateness_ms(self) -> dict[str, float]:
        """Median, p99 and max of the cycle lateness [ms] (NaN without cycles)."""
        if not self.lateness_s:
            return {"median": math.nan, "p99": math.nan, "max": math.nan}
        lateness = np.asarray(self.lateness_s) * 1e3
        return {
            "median": float(np.median(lateness)),
            "p99": float(np.percentile(lateness, 99)),
            "max": float(lateness.max()),
        }

    def lines(self) -> list[str]:
        """The summary as a few lines of text."""
        lateness = self.lateness_ms()
        link = self.link
        lines = []
        if self.info is not None:
            info = self.info
            lines.append(
                f"robot: firmware {info.firmware}, wheel radius {info.wheel_radius_m:.4f} m, "
                f"axle length {info.axle_length_m:.4f} m, {info.ticks_per_rev} ticks/rev, "
                f"wheel-speed limit {info.wheel_speed_max_rad_s:.3f} rad/s"
            )
        lines += [
            f"{self.cycles} of {self.planned_cycles} cycles of T = {self.period_s:.3f} s on "
            f"{self.port}; ended by {self.ended_by}",
            f"  lateness: median {lateness['median']:.2f} ms, p99 {lateness['p99']:.2f} ms, "
            f"max {lateness['max']:.2f} ms; late cycles {self.late_cycles}, "
            f"skipped {self.skipped_cycles}",
            f"  link: {link.requests} requests, {link.attempts - link.requests} resent, "
            f"{link.timeouts} timeouts, {link.error_replies} ERROR replies, "
            f"{link.rejected_frames} rejected frames, {link.stray_replies} stray replies; "
            f"cycles without STATE {self.missed_states}, without ACK {self.missed_acks}",
            f"  commands: {self.saturated_cycles} scaled into the wheel-speed limit, "
            f"{self.clipped_acks} clipped by the robot, {self.watchdog_trips} STATEs with the "
            f"watchdog tripped; position fixes in {self.fix_cycles} cycles",
        ]
        if self.has_imu:
            lines.append(
                f"  IMU: its means reached the controller in {self.imu_cycles} cycles; "
                f"cycles without an IMU reply {self.missed_imus}"
            )
        if self.log_write_s:
            loop_us = np.asarray(self.log_write_s) * 1e6
            thread_us = np.asarray(self.log_thread_s or [math.nan]) * 1e6
            lines.append(
                f"  logging: the loop {np.median(loop_us):.1f} us per cycle (p99 "
                f"{np.percentile(loop_us, 99):.1f}, max {loop_us.max():.1f}), the log thread "
                f"{np.median(thread_us):.0f} us (max {thread_us.max():.0f})"
            )
        if self.position_errors_m:
            settled = _rms(self.settled_errors_m)
            lines.append(
                f"  measured position vs reference: rms {_rms(self.position_errors_m):.4f} m, "
                f"max {max(self.position_errors_m):.4f} m, rms after settle {settled:.4f} m"
            )
        lines.append("  STOP acknowledged" if self.stop_acknowledged else "  STOP not acknowledged")
        return lines


def _rms(values: Sequence[float]) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values else math.nan


class MacLoop:
    """Runs ``controller`` on ``robot`` along ``path`` at the period of ``settings``, one row
    per cycle to each of ``logs``, which it closes when the run ends."""

    def __init__(
        self,
        robot: DuRobo,
        controller: Controller,
        path: ReferencePath,
        settings: LoopSettings,
        logs: Sequence[CycleSink] = (),
    ) -> None:
        self.robot = robot
        self.controller = controller
        self.path = path
        self.settings = settings
        self.logs = tuple(logs)
        self._log_thread: LogThread | None = None
        self.summary = RunSummary(robot.port, settings.period_s, settings.cycles, link=robot.stats)
        self._disabled_acks = 0

    def run(self) -> RunSummary:
        """Connect, track for the settings' duration, send STOP; the summary says how it went.

        An error a user can meet (link, robot fault, bad command) ends the run and is kept in
        ``summary.error`` after STOP was sent; other exceptions propagate, also after STOP.
        The logs are closed after STOP; a signal that arrives meanwhile is recorded, not
        raised.
        """
        summary = self.summary
        with stop_signals_raise() as signals:
            try:
                if self.logs:
                    self._log_thread = LogThread(self.logs, self.settings.period_s)
                self._connect_and_track()
            except StopRequested as stop:
                summary.ended_by = str(stop)
                summary.stop_signal = stop.signum
            except MactrackError as error:
                summary.ended_by = "error"
                summary.error = error
            finally:
                signals.hold()
                summary.stop_acknowledged = self._send_stop()
                self._close_logs()
        if summary.stop_signal is None and signals.received:
            summary.stop_signal = signals.received[0]
        return summary

    def _close_logs(self) -> None:
        """Write the queued rows and close every log; a log that failed becomes the run's
        error if it has none."""
        thread, self._log_thread = self._log_thread, None
        if thread is None:
            return
        try:
            thread.close()
        except MactrackError as error:
            if self.summary.error is None:
                self.summary.error = error
        finally:
            self.summary.log_thread_s = thread.write_s

    def _send_stop(self) -> bool:
        """STOP, trying as the client's retries allow; whether the robot acknowledged it."""
        try:
            self.robot.stop()
        except LinkError:
            return False
        return True

    def _connect_and_track(self) -> None:
        settings = self.settings
        robot = self.robot
        info = robot.connect(settings.watchdog_periods * settings.period_s)
        self.summary.info = info
        self.summary.has_imu = bool(robot.has_imu)
        estimator = PoseEstimator(
            info, settings.declination_rad, robot.codec.encoder_modulus, robot.codec.clock_modulus_s
        )
        self._wait_first_fix(estimator)
        self.summary.ended_by = "duration"
        period_s = settings.period_s
        start_s = time.monotonic()
        if self._log_thread is not None:
            self._log_thread.schedule(start_s)
        k = 0
        while k < settings.cycles:
            due_s = start_s + k * period_s
            now_s = time.monotonic()
            if now_s < due_s:
                time.sleep(due_s - now_s)
                now_s = time.monotonic()
            elif now_s >= due_s + period_s:
                # the cycles whose time has passed, but none beyond the run's end
                skip = min(math.floor((now_s - due_s) / period_s), settings.cycles - k)
                self.summary.skipped_cycles += skip
                k += skip
                if k >= settings.cycles:
                    break
                due_s = start_s + k * period_s
            self._cycle(k, due_s, now_s, estimator)
            k += 1

    def _wait_first_fix(self, estimator: PoseEstimator) -> None:
        """Read STATE until it carries a position fix; the loop needs absolute positions."""
        deadline_s = time.monotonic() + self.settings.first_fix_timeout_s
        while estimator.update(self.robot.read_state()) is None:
            if time.monotonic() > deadline_s:
                raise LinkError(
                    f"port {self.robot.port!r}: no position fix (STATE flags bit3) within "
                    f"{self.settings.first_fix_timeout_s:g} s; the MAC loop needs the absolute "
                    "position"
                )
            time.sleep(self.settings.period_s / 10.0)

    def _cycle(self, k: int, due_s: float, start_s: float, estimator: PoseEstimator) -> None:
        """Cycle ``k``: STATE, controller, SET_WHEELS, log row, accounting."""
        summary = self.summary
        settings = self.settings
        period_s = settings.period_s
        lateness_s = start_s - due_s
        summary.cycles += 1
        summary.lateness_s.append(lateness_s)
        t_s = k * period_s
        row: dict[str, Any] = dict.fromkeys(CYCLE_FIELDS)
        row.update(k=k, t_s=t_s, lateness_s=lateness_s)
        try:
            state = self.robot.read_state()
        except NoReplyError:
            summary.missed_states += 1
            self._finish_row(row, "no state", start_s, due_s)
            self._check_robot_alive()
            return
        if state.motor_fault:
            raise RobotFault(
                f"port {self.robot.port!r}: the robot reports a motor fault (STATE flags bit1)"
            )
        summary.watchdog_trips += state.watchdog_tripped
        estimate = estimator.update(state)
        assert estimate is not None, "the estimator has had its first fix"
        summary.fix_cycles += estimate.from_fix
        sigma = self.controller.sigma
        reference = self.path.pose(
            np.array([t_s, t_s + (sigma - 1) * period_s, t_s + sigma * period_s])
        )
        pose = np.array([estimate.x_m, estimate.y_m, estimate.yaw_rad])
        odometry = (estimate.v_m_s, estimate.w_rad_s)
        if self.robot.has_imu:
            imu = self._read_imu(row, k)
            command = self.controller.step(
                pose,
                reference[1],
                reference[2],
                odometry=odometry,
                has_position=estimate.from_fix,
                imu=imu,
            )
        else:
            command = self.controller.step(
                pose, reference[1], reference[2], odometry=odometry, has_position=estimate.from_fix
            )
        v_m_s, w_rad_s = (float(u) for u in command)
        self._record_pose(row, state.robot_time_s, estimate, reference[0], t_s)
        self._record_step(row)
        left_rad_s, right_rad_s, saturated = self._wheel_command(v_m_s, w_rad_s)
        summary.saturated_cycles += saturated
        row.update(
            v_m_s=v_m_s,
            w_rad_s=w_rad_s,
            left_rad_s=left_rad_s,
            right_rad_s=right_rad_s,
            saturated=saturated,
        )
        try:
            status = self.robot.set_wheel_speeds(left_rad_s, right_rad_s)
        except NoReplyError:
            summary.missed_acks += 1
            self._finish_row(row, "no ack", start_s, due_s)
            self._check_robot_alive()
            return
        row["ack"] = int(status)
        self._finish_row(row, "ok", start_s, due_s)
        self._account_ack(status)

    def _read_imu(self, row: dict[str, Any], k: int) -> tuple[float, float, float] | None:
        """IMU after STATE, into the row; its means for the controller when they hold data over
        a window of about one period (not the first cycle's, which began at connect)."""
        try:
            reading = self.robot.read_imu()
        except NoReplyError:
            self.summary.missed_imus += 1
            return None
        row.update(
            imu_window_s=reading.window_s,
            gyro_z_rad_s=reading.gyro_z_rad_s,
            accel_x_m_s2=reading.accel_x_m_s2,
            accel_y_m_s2=reading.accel_y_m_s2,
            imu_samples=reading.samples,
        )
        period_s = self.settings.period_s
        if k == 0 or not reading.usable or abs(reading.window_s - period_s) > 0.5 * period_s:
            return None
        self.summary.imu_cycles += 1
        return (reading.gyro_z_rad_s, reading.accel_x_m_s2, reading.accel_y_m_s2)

    def _wheel_command(self, v_m_s: float, w_rad_s: float) -> tuple[float, float, bool]:
        """Wheel speeds for ``(v, w)`` within the robot's limit; CommandError if not finite."""
        if not (math.isfinite(v_m_s) and math.isfinite(w_rad_s)):
            raise CommandError(
                f"the controller gave (v, w) = ({v_m_s!r}, {w_rad_s!r}); expected finite "
                "numbers (the robot was sent STOP)"
            )
        info = self.robot.info
        left_rad_s, right_rad_s = wheel_speeds(
            v_m_s, w_rad_s, info.wheel_radius_m, info.axle_length_m
        )
        return limit_wheel_speeds(left_rad_s, right_rad_s, self.robot.wheel_speed_limit_rad_s)

    def _record_pose(
        self,
        row: dict[str, Any],
        robot_time_s: float,
        estimate: PoseEstimate,
        reference: NDArray[np.float64],
        t_s: float,
    ) -> None:
        error_m = math.hypot(estimate.x_m - reference[0], estimate.y_m - reference[1])
        self.summary.position_errors_m.append(error_m)
        if t_s >= self.settings.settle_time_s:
            self.summary.settled_errors_m.append(error_m)
        row.update(
            robot_time_s=robot_time_s,
            x_m=estimate.x_m,
            y_m=estimate.y_m,
            yaw_rad=estimate.yaw_rad,
            from_fix=estimate.from_fix,
            v_odom_m_s=estimate.v_m_s,
            w_odom_rad_s=estimate.w_rad_s,
            x_ref_m=float(reference[0]),
            y_ref_m=float(reference[1]),
            yaw_ref_rad=float(reference[2]),
        )

    def _record_step(self, row: dict[str, Any]) -> None:
        """The skid the controller used and how its solve ended, as far as it reports them."""
        skid = self.controller.last_skid
        if skid is not None:
            row.update(eta_m_s=skid[0], eta_rate_m_s2=skid[1])
        report = self.controller.last_report
        if report is not None:
            row.update(
                solve_status=report.status,
                solve_iterations=report.iterations,
                solve_residual=report.residual,
            )

    def _finish_row(self, row: dict[str, Any], event: str, start_s: float, due_s: float) -> None:
        end_s = time.monotonic()
        row.update(event=event, work_s=end_s - start_s)
        if end_s > due_s + self.settings.period_s:
            self.summary.late_cycles += 1
        if self._log_thread is not None:
            before_s = time.perf_counter()
            self._log_thread.write(row)
            self.summary.log_write_s.append(time.perf_counter() - before_s)

    def _account_ack(self, status: AckStatus) -> None:
        if status == AckStatus.CLIPPED:
            self.summary.clipped_acks += 1
        if status == AckStatus.MOTORS_DISABLED:
            self._disabled_acks += 1
            if self._disabled_acks >= _DISABLED_ACKS_LIMIT:
                raise RobotFault(
                    f"port {self.robot.port!r}: the robot kept its motors disabled (ACK status 2) "
                    f"for {_DISABLED_ACKS_LIMIT} cycles"
                )
        else:
            self._disabled_acks = 0

    def _check_robot_alive(self) -> None:
        """LinkError when no valid reply came for ``robot_gone_periods`` periods."""
        settings = self.settings
        silent_s = time.monotonic() - (self.robot.last_reply_s or 0.0)
        limit_s = settings.robot_gone_periods * settings.period_s
        if silent_s > limit_s:
            raise LinkError(
                f"port {self.robot.port!r}: the robot gave no valid reply for {silent_s:.2f} s "
                f"(limit {settings.robot_gone_periods:g} periods of {settings.period_s:g} s)"
            )
