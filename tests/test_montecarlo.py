"""Monte Carlo studies (docs/montecarlo.md): the draws of ``[randomize]`` depend only on
``(seed, run)``, bad sections are refused naming the key, ``mactrack montecarlo`` writes its
rows, summary, figures and the worst runs' configurations, which ``mactrack simulate``
replays to the same metrics; the same rows on threads and on Dask clusters (a LocalCluster,
and a ``dask scheduler`` with two ``dask worker`` processes, a study on the MuJoCo robot
among them when mujoco is installed)."""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from commandline import run_mactrack
from PIL import Image

from mactrack.errors import ConfigError
from mactrack.montecarlo import load_study, run_study, study_from_dict

STUDY = """
[path]
kind = "figure8"
size = 2.0
period = 40.0

[skid]
terms = [
  { kind = "constant", value = 0.03 },
  { kind = "sine", amplitude = 0.05, omega = 0.5, phase = 0.0 },
]

[sensors]
position_noise = 0.005
heading_noise_deg = 0.5
seed = 1

[sim]
duration = 24.0
start_heading_deg = 30.0

[metrics]
settle_time = 8.0

[randomize]
seed = 11
"skid.terms[1].amplitude" = { uniform = [0.0, 0.08] }
"skid.terms[1].omega" = { uniform = [0.2, 1.0] }
"sensors.seed" = { integers = [0, 1000000] }
"sim.start_heading_deg" = { normal = [30.0, 10.0] }
"robot.c" = { choice = [0.08, 0.1, 0.12] }
"""

#: A short study on the MuJoCo robot (tests/test_montecarlo_physics.py has more).
PHYSICS_STUDY = """
[physics]
case = "fig8-fast-flying"

[sim]
duration = 6.0

[metrics]
settle_time = 2.0

[randomize]
"physics.friction" = { uniform = [0.3, 1.0] }
"physics.body_mass_kg" = { uniform = [6.0, 10.0] }
"""


def _study(tmp_path: Path, text: str = STUDY, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_each_run_draws_from_its_own_seed(tmp_path: Path) -> None:
    study = load_study(_study(tmp_path))
    first = [study.parameters(i) for i in range(200)]
    # the same (seed, i) gives the same values, in any order of asking
    assert [study.parameters(i) for i in reversed(range(200))][::-1] == first
    assert len({p["sensors.seed"] for p in first}) > 190
    amplitudes = np.array([p["skid.terms[1].amplitude"] for p in first])
    assert amplitudes.min() >= 0.0 and amplitudes.max() <= 0.08
    # 200 uniform draws on [0, 0.08]: mean 0.04 within 4 standard errors
    assert abs(amplitudes.mean() - 0.04) < 4 * 0.08 / math.sqrt(12 * 200)
    headings = np.array([p["sim.start_heading_deg"] for p in first])
    assert abs(headings.mean() - 30.0) < 4 * 10.0 / math.sqrt(200)
    assert {p["robot.c"] for p in first} == {0.08, 0.1, 0.12}
    config, values = study.config(3)
    assert config.skid.terms[1].amplitude == values["skid.terms[1].amplitude"]
    assert config.sensors is not None and config.sensors.seed == values["sensors.seed"]
    assert config.robot.c == values["robot.c"]
    # another study seed, other draws
    other = load_study(_study(tmp_path, STUDY.replace("seed = 11", "seed = 12")))
    assert other.parameters(0) != first[0]


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('"robot.nonsense" = { uniform = [0, 1] }', "robot.nonsense"),
        ('"skid.terms[5].amplitude" = { uniform = [0, 1] }', "randomize.skid.terms[5].amplitude"),
        ('"skid.terms[1].height" = { uniform = [0, 1] }', "randomize.skid.terms[1].height"),
        ('"robot.c" = { uniform = [1, 0] }', "randomize.robot.c.uniform"),
        ('"robot.c" = { normal = [0.1, -1] }', "randomize.robot.c.normal"),
        ('"robot.c" = { gaussian = [0.1, 1] }', "randomize.robot.c"),
        ('"plant.delay_steps" = { integers = [0.5, 3] }', "randomize.plant.delay_steps.integers"),
        ('"controller.epsilon" = { choice = [0.5, 2.0] }', "controller.epsilon"),
        ("nothing = 1", "randomize.nothing"),
    ],
)
def test_a_bad_randomize_key_is_named(tmp_path: Path, line: str, message: str) -> None:
    text = STUDY.replace('"robot.c" = { choice = [0.08, 0.1, 0.12] }', line)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace(".", r"\.")):
        # controller.epsilon = 2.0 is drawn by some run: every run's draws are checked
        study = load_study(_study(tmp_path, text))
        for i in range(20):
            study.config(i)


def test_a_study_needs_its_randomize_section() -> None:
    with pytest.raises(ConfigError, match=r"\[randomize\]"):
        study_from_dict({"path": {"kind": "figure8"}})


def test_rows_are_the_same_on_one_thread_two_threads_and_in_any_chunks(tmp_path: Path) -> None:
    study = load_study(_study(tmp_path))
    serial = run_study(study, 12, threads=1, chunk_size=12)
    threaded = run_study(study, 12, threads=2, chunk_size=5)
    assert serial == threaded
    assert [row["run"] for row in serial] == list(range(12))
    assert all(row["error"] == "" for row in serial)


def test_montecarlo_command_writes_its_outputs_and_the_worst_run_replays(tmp_path: Path) -> None:
    path = _study(tmp_path)
    done = run_mactrack(
        "montecarlo", "--config", str(path), "--runs", "30", "--threads", "2", "--out", "mc",
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    out = tmp_path / "mc"
    table = out / "runs.parquet" if (out / "runs.parquet").exists() else out / "runs.csv"
    if table.suffix == ".csv":
        with table.open() as file:
            rows = list(csv.DictReader(file))
    else:
        import pyarrow.parquet as pq

        rows = pq.read_table(table).to_pylist()
    assert len(rows) == 30
    assert {"run", "skid.terms[1].amplitude", "rms_pos_settled", "solver_failures"} <= set(rows[0])
    summary = json.loads((out / "summary.json").read_text())
    settled = [float(row["rms_pos_settled"]) for row in rows]
    stats = summary["metrics"]["rms_pos_settled"]
    assert stats["max"] == pytest.approx(max(settled), rel=1e-12)
    assert stats["p50"] == pytest.approx(float(np.percentile(settled, 50)), rel=1e-12)
    assert stats["p50"] <= stats["p95"] <= stats["p99"] <= stats["max"]
    assert summary["runs"] == 30 and summary["errors"] == 0 and summary["runs_per_s"] > 0
    for name in ("cdf-rms_pos_settled.png", "hist-rms_pos_settled.png"):
        image = np.asarray(Image.open(out / name).convert("L"))
        assert image.shape[0] > 100 and image.std() > 10  # drawn, not blank
    worst = sorted((out / "worst").glob("run-*.toml"))
    assert len(worst) == 5
    worst_run = max(rows, key=lambda row: float(row["rms_pos_settled"]))
    replay = out / "worst" / f"run-{int(worst_run['run']):06d}.toml"
    assert replay in worst
    again = run_mactrack("simulate", "--config", str(replay), "--out", "replay", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    metrics = json.loads((tmp_path / "replay" / "metrics.json").read_text())[0]
    assert metrics["rms_pos_settled"] == pytest.approx(float(worst_run["rms_pos_settled"]), 1e-12)


def test_montecarlo_command_refuses_bad_arguments(tmp_path: Path) -> None:
    path = _study(tmp_path)
    done = run_mactrack(
        "montecarlo", "--config", str(path), "--runs", "0", "--out", "mc", cwd=tmp_path
    )
    assert done.returncode == 2 and "--runs = 0" in done.stderr
    bad = _study(tmp_path, STUDY.replace("{ uniform = [0.0, 0.08] }", "{ uniform = [0.08] }"))
    done = run_mactrack(
        "montecarlo", "--config", str(bad), "--runs", "3", "--out", "mc", cwd=tmp_path
    )
    assert done.returncode == 2
    assert "randomize.skid.terms[1].amplitude.uniform" in done.stderr


distributed = pytest.importorskip("distributed")


def test_rows_on_a_local_cluster_are_the_serial_rows(tmp_path: Path) -> None:
    study = load_study(_study(tmp_path))
    serial = run_study(study, 10, threads=1)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        shipped = run_study(study, 10, client=client, chunk_size=3)
    assert shipped == serial


def _dask_command(name: str) -> list[str]:
    script = Path(sys.executable).with_name("dask")
    if script.exists():
        return [str(script), name]
    found = shutil.which("dask")
    if found is None:
        pytest.skip("no dask command")
    return [found, name]


def test_rows_through_a_scheduler_and_two_worker_processes(tmp_path: Path) -> None:
    scheduler_file = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    processes = [
        subprocess.Popen(
            [*_dask_command("scheduler"), "--host", "127.0.0.1", "--port", "0",
             "--scheduler-file", str(scheduler_file), "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        )
    ]  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not scheduler_file.exists() or not scheduler_file.read_text().strip():
            assert time.monotonic() < deadline, "the scheduler wrote no address"
            assert processes[0].poll() is None, "the scheduler stopped"
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        for _ in range(2):
            processes.append(
                subprocess.Popen(
                    [*_dask_command("worker"), address, "--nworkers", "1", "--nthreads", "1",
                     "--no-dashboard"],
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                )
            )  # fmt: skip
        with distributed.Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
            assert len(client.scheduler_info()["workers"]) == 2
            study = load_study(_study(tmp_path))
            shipped = run_study(study, 10, client=client, chunk_size=2)
            where = client.run(os.getpid)
        assert len(set(where.values())) == 2
        assert shipped == run_study(study, 10, threads=1)
        # and through the command line
        done = run_mactrack(
            "montecarlo", "--config", str(tmp_path / "study.toml"), "--runs", "6",
            "--scheduler", address, "--out", "mc", "--no-progress", cwd=tmp_path,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert json.loads((tmp_path / "mc" / "summary.json").read_text())["runs"] == 6
        if importlib.util.find_spec("mujoco") is not None:
            physics = load_study(_study(tmp_path, PHYSICS_STUDY, "physics.toml"))
            with distributed.Client(address, timeout="60s") as client:
                shipped = run_study(physics, 4, client=client, chunk_size=1)
            assert shipped == run_study(physics, 4)
            assert len({row["rms_pos_settled"] for row in shipped}) == 4
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
