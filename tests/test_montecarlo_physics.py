"""Monte Carlo studies on the MuJoCo robot (docs/montecarlo.md): a ``[physics]`` section makes
the runs physics runs; the drawn friction and build reach the MuJoCo model and change what the
robot does; bad ``[physics]`` keys and draws are refused naming them; ``mactrack montecarlo``
gives the same rows serially and on a LocalCluster, and the worst run replays in
``mactrack physics``."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from commandline import run_mactrack

from mactrack.errors import ConfigError
from mactrack.montecarlo import load_study, run_study

mujoco = pytest.importorskip("mujoco", reason="MuJoCo comes with the physics extra")

from mactrack.physics.build import RobotBuild  # noqa: E402
from mactrack.physics.plant import MujocoPlant  # noqa: E402
from mactrack.physics.report import path_demand  # noqa: E402

#: fig8-fast-flying (24 s lap, rolling start) cut to 8 s, the robot's build drawn.
STUDY = """
[physics]
case = "fig8-fast-flying"

[sim]
duration = 8.0

[metrics]
settle_time = 2.0

[randomize]
seed = 5
"physics.friction" = { uniform = [0.3, 1.0] }
"physics.body_mass_kg" = { uniform = [6.0, 10.0] }
"physics.speed_loop_time_constant_s" = { uniform = [0.02, 0.06] }
"physics.contact_time_constant_s" = { choice = [0.02, 0.04] }
"""


def _study(tmp_path: Path, text: str = STUDY) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


def _floor_and_base(plant: MujocoPlant) -> tuple[int, int]:
    model = plant.model
    return (
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor"),
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base"),
    )


def test_drawn_build_keys_reach_the_mujoco_model(tmp_path: Path) -> None:
    study = load_study(_study(tmp_path))
    assert study.physics
    default = RobotBuild()
    for index in range(3):
        config, values = study.config(index)
        world = study.world_with(values, config, f"run {index}")
        plant = MujocoPlant(config, world.friction, world.build)
        floor, base = _floor_and_base(plant)
        model = plant.model
        # the MJCF holds 6 significant digits
        assert model.geom_friction[floor][0] == pytest.approx(values["physics.friction"], 1e-5)
        assert model.body_mass[base] == pytest.approx(values["physics.body_mass_kg"], 1e-5)
        solref = model.geom_solref[floor][0]
        assert solref == pytest.approx(values["physics.contact_time_constant_s"], 1e-5)
        # the wheel loop's gain is the wheel's inertia over the drawn lag
        lag = values["physics.speed_loop_time_constant_s"]
        r = config.robot.wheel_radius
        mass = values["physics.body_mass_kg"] + 2 * default.wheel_mass_kg
        inertia = 0.5 * (default.wheel_mass_kg + mass) * r**2
        assert model.actuator_gainprm[0][0] == pytest.approx(inertia / lag, 1e-5)
    # the case's start and the rest of the build
    assert world.rolling_start and world.build.caster_offset_m == default.caster_offset_m


def test_a_drawn_friction_decides_whether_the_robot_slides(tmp_path: Path) -> None:
    text = STUDY.replace("{ uniform = [0.3, 1.0] }", "{ choice = [0.05, 1.0] }")
    text = text.replace("duration = 8.0", "duration = 12.0")
    study = load_study(_study(tmp_path, text))
    config, _ = study.config(0)
    demand = path_demand(config).com_acceleration_m_s2
    grip = {mu: RobotBuild().grip_acceleration(config.robot, mu) for mu in (0.05, 1.0)}
    # the path asks C for more than a floor of 0.05 gives, and for a fraction of 1.0's
    assert grip[0.05] < demand < 0.5 * grip[1.0]
    rows = run_study(study, 6)
    by_friction = {mu: [r for r in rows if r["physics.friction"] == mu] for mu in (0.05, 1.0)}
    assert by_friction[0.05] and by_friction[1.0] and not any(r["error"] for r in rows)
    slid = min(r["rms_eta_settled"] for r in by_friction[0.05])
    gripped = max(r["rms_eta_settled"] for r in by_friction[1.0])
    assert slid > 5 * gripped
    assert min(r["max_pos_settled"] for r in by_friction[0.05]) > 5 * max(
        r["max_pos_settled"] for r in by_friction[1.0]
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("", '"physics.mass" = { uniform = [5.0, 9.0] }\n'), "randomize.physics.mass"),
        (("", '"physics.case" = { choice = ["fig8-rest"] }\n'), "randomize.physics.case"),
        (
            ("{ uniform = [6.0, 10.0] }", "{ uniform = [-2.0, -1.0] }"),
            "physics.body_mass_kg = -1.",
        ),
        (("{ uniform = [0.3, 1.0] }", "{ choice = [0.0] }"), "physics.friction = 0.0"),
        (
            ("", '"skid.terms[0].value" = { uniform = [0.0, 0.1] }\n'),
            "randomize.skid.terms[0].value: the physics makes its own skid",
        ),
        (
            ("", '"plant.wheel_time_constant" = { uniform = [0.0, 0.1] }\n'),
            "physics.speed_loop_time_constant_s",
        ),
        (('case = "fig8-fast-flying"', 'case = "fig8-nowhere"'), "physics.case = 'fig8-nowhere'"),
        (('case = "fig8-fast-flying"', 'case = "fig8-rest"\nmass = 3'), "unknown key physics.mass"),
        (
            ('case = "fig8-fast-flying"', 'case = "fig8-rest"\ntimestep_s = 0.008'),
            "physics.timestep_s = 0.008: expected controller.T = 0.1",
        ),
        (
            ('case = "fig8-fast-flying"', 'case = "fig8-rest"\ncom_offset_m = 0.3'),
            "physics.caster_offset_m = 0.22: expected beyond the centre of mass",
        ),
        (
            ('case = "fig8-fast-flying"', 'case = "fig8-rest"\nrolling_start = "yes"'),
            "physics.rolling_start = 'yes': expected true or false",
        ),
    ],
)
def test_bad_physics_keys_and_draws_are_named(
    tmp_path: Path, change: tuple[str, str], message: str
) -> None:
    old, new = change
    text = STUDY + new if old == "" else STUDY.replace(old, new)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace(".", r"\.")):
        load_study(_study(tmp_path, text))


def test_a_kinematic_study_refuses_physics_keys(tmp_path: Path) -> None:
    text = '[path]\nkind = "figure8"\n[randomize]\n"physics.friction" = { uniform = [0.1, 1] }\n'
    with pytest.raises(ConfigError, match=r"randomize\.physics\.friction: the study has no"):
        load_study(_study(tmp_path, text))


def _rows(out: Path) -> list[dict[str, str]]:
    table = out / "runs.parquet" if (out / "runs.parquet").exists() else out / "runs.csv"
    if table.suffix == ".csv":
        with table.open() as file:
            return list(csv.DictReader(file))
    import pyarrow.parquet as pq

    return [{k: str(v) for k, v in row.items()} for row in pq.read_table(table).to_pylist()]


def test_command_rows_serial_and_on_a_local_cluster_are_the_same(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    path = _study(tmp_path)
    common = ("montecarlo", "--config", str(path), "--runs", "6", "--no-progress")
    serial = run_mactrack(*common, "--out", "serial", cwd=tmp_path)
    assert serial.returncode == 0, serial.stderr
    shipped = run_mactrack(
        *common, "--workers", "2", "--chunk", "2", "--out", "cluster", cwd=tmp_path
    )
    assert shipped.returncode == 0, shipped.stderr
    rows = _rows(tmp_path / "serial")
    assert rows == _rows(tmp_path / "cluster")
    assert [int(row["run"]) for row in rows] == list(range(6))
    assert all(row["error"] == "" for row in rows)
    settled = [float(row["rms_pos_settled"]) for row in rows]
    assert len(set(settled)) == 6 and all(np.isfinite(settled))  # each run its own world
    summary = json.loads((tmp_path / "cluster" / "summary.json").read_text())
    assert summary["where"] == "LocalCluster of 2 workers" and summary["runs"] == 6
    # the worst run, written out with its [physics] table, replays in `mactrack physics`
    worst = max(rows, key=lambda row: float(row["rms_pos_settled"]))
    replay = tmp_path / "serial" / "worst" / f"run-{int(worst['run']):06d}.toml"
    done = run_mactrack("physics", "--config", str(replay), "--out", "replay", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    replayed = json.loads((tmp_path / "replay" / "physics.json").read_text())
    assert {row["parameters"]["friction"] for row in replayed} == {float(worst["physics.friction"])}
    # the study ran the configuration's controller, which estimates the skid
    estimate = next(row for row in replayed if row["controller"] == "mac-estimate")
    assert estimate["rms_pos_settled"] == pytest.approx(float(worst["rms_pos_settled"]), 1e-12)


def test_command_refuses_threads_for_a_physics_study(tmp_path: Path) -> None:
    done = run_mactrack(
        "montecarlo", "--config", str(_study(tmp_path)), "--runs", "2", "--threads", "2",
        "--out", "mc", "--no-progress", cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 2
    assert "threads = 2: a physics study runs in the Python loop" in done.stderr


def test_the_documented_physics_study_runs(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[1]
    page = (root / "docs" / "montecarlo.md").read_text(encoding="utf-8")
    section = page[page.index("## Physics studies") :]
    block = section[
        section.index("```toml\n") + 8 : section.index("```\n", section.index("```toml"))
    ]
    documented = load_study(_study(tmp_path, block))
    bench = root / "benches" / "montecarlo-physics-fig8-fast.toml"
    # the page shows the bench's study, its draws as they are
    assert {d.key: d for d in documented.draws}.items() <= {
        d.key: d for d in load_study(bench).draws
    }.items()
    done = run_mactrack(
        "montecarlo", "--config", str(bench), "--runs", "2", "--out", "mcp", "--no-progress",
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert [row["error"] for row in _rows(tmp_path / "mcp")] == ["", ""]
