"""``mactrack run --bag`` against the emulator on a real pty, the bag read back with rosbags'
reader; and ``mactrack plot`` on the logs of a robot run and of a simulation."""

from __future__ import annotations

import csv
import math
import signal
import time
from collections.abc import Callable
from pathlib import Path

import matplotlib.image
import numpy as np
from bagread import CYCLE_TOPICS, read_topics, stamp_s
from imaging import assert_real_png
from pty_support import wait_for
from test_commands import START_POSE, complete_rows, cycle_counts, finish, start_run

from mactrack.bag import read_bag
from mactrack.cli import main
from mactrack.driver.cyclelog import read_cycle_log
from mactrack.driver.messages import Stop
from mactrack.emulator import EmulatorSpec, PtyServer
from mactrack.metrics import tracking_errors
from mactrack.plots import plot_controls, plot_errors, tracked_heading_error
from mactrack.scenarios import scenario_config
from mactrack.series import series_from_cycles

Emulator = Callable[..., PtyServer]


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open() as file:
        return list(csv.DictReader(file))


def logged_run(
    emulator: Emulator, config: Path, bag: Path, log: Path, duration_s: int
) -> tuple[PtyServer, str]:
    """``mactrack run --log LOG --bag BAG`` for ``duration_s`` on an emulated robot that skids
    at 0.03 m/s; the robot and the run's summary."""
    server = emulator(EmulatorSpec(start_pose=START_POSE), eta_m_s=lambda t: 0.03)
    arguments = ["--duration", str(duration_s), "--log", str(log), "--bag", str(bag)]
    returncode, stdout, stderr = finish(start_run(server.port, config, *arguments))
    assert returncode == 0, stderr
    return server, stdout


def test_run_writes_one_message_per_cycle_on_each_cycle_topic(
    emulator: Emulator, config: Path, tmp_path: Path
) -> None:
    bag, log = tmp_path / "run-bag", tmp_path / "run.csv"
    server, stdout = logged_run(emulator, config, bag, log, 3)
    # a cycle that starts a whole period late (a loaded machine) is skipped, not run
    cycles, planned, skipped = cycle_counts(stdout)
    assert planned == 30 and cycles + skipped == 30 and cycles >= 25
    rows = csv_rows(log)
    assert len(rows) == cycles and all(row["event"] == "ok" for row in rows)
    topics = read_topics(bag)
    for topic in CYCLE_TOPICS:
        assert len(topics[topic]) == cycles, topic
    assert "/mactrack/truth" not in topics  # a robot knows no truth
    (_, path), *more = topics["/mactrack/path"]
    assert not more and len(path.poses) == 31

    # stamped with the robot's clock; the messages carry the cycle rows' values
    for topic in CYCLE_TOPICS:
        robot_times = [float(row["robot_time_s"]) for row in rows]
        np.testing.assert_allclose([stamp_s(m) for _, m in topics[topic]], robot_times, atol=1e-9)
    poses = [m.pose for _, m in topics["/mactrack/pose"]]
    for row, pose in zip(rows, poses, strict=True):
        assert pose.position.x == float(row["x_m"]) and pose.position.y == float(row["y_m"])
        yaw = 2 * math.atan2(pose.orientation.z, pose.orientation.w)
        assert math.isclose(yaw, float(row["yaw_rad"]), abs_tol=1e-12)
    for row, (_, twist) in zip(rows, topics["/cmd_vel"], strict=True):
        assert (twist.twist.linear.x, twist.twist.angular.z) == (
            float(row["v_m_s"]),
            float(row["w_rad_s"]),
        )
    for row, (_, odom) in zip(rows, topics["/odom"], strict=True):
        assert odom.twist.twist.linear.x == float(row["v_odom_m_s"])
        assert odom.pose.pose.position.x == float(row["x_m"])
    skid = np.array([(m.vector.x, m.vector.y, m.vector.z) for _, m in topics["/mactrack/skid"]])
    np.testing.assert_array_equal(skid[:, 0], [float(row["eta_m_s"]) for row in rows])
    assert np.all(np.isnan(skid[:, 2]))
    # the emulator's 0.03 m/s, estimated: the estimate rises towards it over the 3 s
    early, late = np.mean(skid[:10, 0]), np.mean(skid[-10:, 0])
    assert early < late and abs(late - 0.03) < 0.015, (early, late)
    for row, (_, array) in zip(rows, topics["/diagnostics"], strict=True):
        status = array.status[0]
        values = {kv.key: kv.value for kv in status.values}
        assert status.hardware_id == server.port
        assert values["solve_status"] == row["solve_status"] == status.message
        assert values["iterations"] == row["solve_iterations"]
        assert float(values["lateness_s"]) == float(row["lateness_s"])


def test_sigterm_sends_stop_before_the_bag_is_finished(
    emulator: Emulator, config: Path, tmp_path: Path
) -> None:
    server = emulator(EmulatorSpec(start_pose=START_POSE))
    bag, log = tmp_path / "run-bag", tmp_path / "run.jsonl"
    process = start_run(server.port, config, "--log", str(log), "--bag", str(bag))
    wait_for(lambda: complete_rows(log) >= 5 or process.poll() is not None)
    process.send_signal(signal.SIGTERM)
    returncode, stdout, stderr = finish(process)
    assert returncode == 128 + signal.SIGTERM, stderr
    assert isinstance(server.received[-1].message, Stop)
    # the emulator stamps frames with this process's monotonic clock; the bag's metadata is
    # written last, when the bag is closed
    wall_minus_monotonic_s = time.time() - time.monotonic()
    stop_s = server.host_messages(Stop)[-1].time_s + wall_minus_monotonic_s
    assert stop_s <= (bag / "metadata.yaml").stat().st_mtime
    cycles = complete_rows(log)
    topics = read_topics(bag)
    assert cycles >= 5
    for topic in CYCLE_TOPICS:
        assert len(topics[topic]) == cycles, topic


def test_run_refuses_an_existing_bag_before_touching_the_robot(
    emulator: Emulator, config: Path, tmp_path: Path
) -> None:
    server = emulator(EmulatorSpec(start_pose=START_POSE))
    taken = tmp_path / "taken"
    taken.mkdir()
    returncode, _, stderr = finish(start_run(server.port, config, "--bag", str(taken)))
    assert returncode == 2
    assert stderr.strip() == (
        f"mactrack run: error: --bag {str(taken)!r}: exists already; expected a directory that "
        "does not exist yet (a bag is never overwritten)"
    )
    assert server.received == []


def figures(log: Path, out: Path) -> dict[str, Path]:
    """``mactrack plot LOG --out OUT``: the figures it wrote, by what they show."""
    assert main(["plot", str(log), "--out", str(out)]) == 0
    stem = log.name if log.is_dir() else log.stem
    written = sorted(out.iterdir())
    assert all(p.name.startswith(f"{stem}-") for p in written)
    return {p.name[len(stem) + 1 :]: p for p in written}


def test_plot_draws_the_same_figures_for_a_robot_run_and_a_simulation(
    emulator: Emulator, config: Path, tmp_path: Path
) -> None:
    bag, log = tmp_path / "robot-bag", tmp_path / "robot.csv"
    logged_run(emulator, config, bag, log, 4)
    source = scenario_config("fig8-skid").source
    sim_bag = tmp_path / "sim-bag"
    assert (
        main(
            [
                "simulate",
                "--config",
                str(source),
                "--out",
                str(tmp_path / "sim"),
                "--bag",
                str(sim_bag),
            ]
        )
        == 0
    )

    from_csv = figures(log, tmp_path / "csv")
    from_bag = figures(bag, tmp_path / "bag")
    from_sim = figures(sim_bag, tmp_path / "simfig")
    expected = {"path.png", "controls.png", "errors.png", "eta.png"}
    assert set(from_csv) == set(from_bag) == set(from_sim) == expected
    for figure_set in (from_csv, from_bag, from_sim):
        for path in figure_set.values():
            assert_real_png(path)
    # a 4 s robot run and an 80 s simulation are different pictures
    for name in expected:
        robot = matplotlib.image.imread(from_bag[name])
        sim = matplotlib.image.imread(from_sim[name])
        assert robot.shape != sim.shape or not np.array_equal(robot, sim), name
    # the CSV and the bag of one run give the same series to draw
    from_rows = series_from_cycles(read_cycle_log(log), "robot")
    from_messages = read_bag(bag)
    assert not from_messages.pose_is_true and from_messages.eta_true is None
    for field in ("pose", "reference", "command", "eta_used"):
        np.testing.assert_allclose(
            getattr(from_messages, field), getattr(from_rows, field), atol=1e-12, err_msg=field
        )


def test_the_panels_of_a_robot_log_say_what_the_log_does_not_know(
    emulator: Emulator, config: Path, tmp_path: Path
) -> None:
    """A 4 s run with a settle time of 5 s: the bag knows the settle time, the wheels and the
    crab setting, the CSV log none of them; each panel draws what its log has and says what it
    lacks."""
    bag, log = tmp_path / "robot-bag", tmp_path / "robot.csv"
    logged_run(emulator, config, bag, log, 4)
    from_rows = series_from_cycles(read_cycle_log(log), "robot")
    from_bag = read_bag(bag)

    # the wheel speeds the loop sent (the robot's INFO) are those of the bag's /cmd_vel
    # through the configured wheels (the same as the emulator's)
    assert from_rows.wheel_speeds is not None and from_bag.wheel_speeds is not None
    not_saturated = np.array(
        [row["saturated"] is False for row in read_cycle_log(log) if row["v_m_s"] is not None]
    )
    assert np.count_nonzero(not_saturated) >= 30
    np.testing.assert_allclose(
        from_bag.wheel_speeds[not_saturated], from_rows.wheel_speeds[not_saturated], atol=1e-9
    )

    bag_errors, csv_errors = plot_errors([from_bag]), plot_errors([from_rows])
    texts = [t.get_text() for t in bag_errors.axes[1].texts]
    assert len(texts) == 1 and texts[0].startswith("the run ended at t = 3.")
    assert texts[0].endswith("before settle_time = 5 s")
    assert bag_errors.axes[2].get_ylabel() == "heading error [deg]\n(crab included)"
    assert csv_errors.axes[1].get_title() == "no settle_time in the log: the whole run"
    assert csv_errors.axes[2].get_ylabel() == "heading error [deg]\n(crab not in the log)"
    # with the crab angle of the estimated skid the heading error is not the path's
    raw = tracking_errors(from_bag.pose, from_bag.reference)["heading"]
    assert np.max(np.abs(tracked_heading_error(from_bag) - raw)) > math.radians(2.0)
    np.testing.assert_allclose(tracked_heading_error(from_rows), raw, atol=1e-12)
    for series, name in ((from_bag, "bag"), (from_rows, "csv")):
        controls = plot_controls([series])
        errors = plot_errors([series])
        for fig, what in ((controls, "controls"), (errors, "errors")):
            path = tmp_path / f"{name}-{what}.png"
            fig.savefig(path, dpi=80)
            assert_real_png(path)
        assert controls.axes[2].get_title(loc="right") == (
            "no wheel_speed_max (not set, or not in the log)"
        )


def test_plot_of_a_missing_log_is_one_clear_line(tmp_path: Path, capsys) -> None:
    missing = tmp_path / "nothing.csv"
    assert main(["plot", str(missing), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip() == (
        f"mactrack plot: error: LOG {str(missing)!r}: does not exist; expected a log of mactrack "
        "run (.csv, .jsonl) or a bag directory"
    )


def test_a_log_that_cannot_be_written_ends_the_run_after_stop(
    emulator: Emulator, config: Path
) -> None:
    """/dev/full takes the log's rows until the log thread flushes them: the next cycle ends
    the run, STOP first, with one line."""
    server = emulator(EmulatorSpec(start_pose=START_POSE))
    returncode, stdout, stderr = finish(start_run(server.port, config, "--log", "/dev/full"))
    assert returncode == 1
    lines = stderr.strip().splitlines()
    assert lines == [
        "mactrack run: error: log '/dev/full': cannot write it (No space left on device)"
    ], stderr
    assert isinstance(server.received[-1].message, Stop)
    assert "STOP acknowledged" in stdout


def test_plot_of_a_log_that_is_not_one_names_the_line(tmp_path: Path, capsys) -> None:
    log = tmp_path / "notes.jsonl"
    log.write_text('{"k": 0, "t_s": 0.0}\nthis is not a cycle row\n')
    assert main(["plot", str(log), "--out", str(tmp_path / "out")]) == 2
    assert (
        capsys.readouterr()
        .err.strip()
        .startswith(f"mactrack plot: error: log file {str(log)!r}, line 2: not JSON")
    )
