"""``mactrack physics``: figure-eights on a MuJoCo robot whose skid comes from the contacts,
on floors of several frictions."""

from __future__ import annotations

import argparse
import math
import statistics
from pathlib import Path
from typing import Any

from mactrack.commands.bags import add_bag_argument, check_new_bag, run_bag_name
from mactrack.commands.checks import add_strict_argument, check_before_run
from mactrack.errors import ConfigError, MactrackError
from mactrack.experiments import Progress, Run, run_jobs
from mactrack.reports import console_line, write_rows
from mactrack.sim import SimResult


def _friction(text: str) -> float:
    """An argparse type: a Coulomb friction coefficient, a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"got {text!r}; expected a number > 0")
    return value


def register(subparsers: Any) -> None:
    """Adds the ``physics`` subcommand."""
    parser = subparsers.add_parser(
        "physics",
        description=(
            "Runs paths on a rigid-body robot in MuJoCo (free base, two wheels on "
            "velocity-controlled motors, a frictionless caster) on a floor of each friction, "
            "with the MAC controller's skid modes 'ignore' and 'estimate' and Kanayama's law. "
            "The skid is measured from the motion (seed eq. 5), not prescribed: [skid] is not "
            "used. By default runs the cases fig8-flying, fig8-fast-flying and fig8-rest; "
            "fig8-fast-noisy and fig8-fast-noisy-imu (noisy sensors without and with an IMU) "
            "when named. "
            "Writes OUT/physics.json (one row per run), OUT/physics.md (the table) and, per "
            "case and friction, the paths and the skid velocity as PNG. A configuration of "
            "--config is checked before the run as simulate checks it; its [physics] section, "
            "if any (a Monte Carlo run's, docs/montecarlo.md), gives the robot's build, the "
            "start and the friction (unless --friction). Needs mujoco (the 'physics' extra)."
        ),
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--case", nargs="+", metavar="NAME", help="which built-in cases (default: the first three)"
    )
    source.add_argument(
        "--config", type=Path, metavar="FILE", help="a configuration (TOML) instead of the cases"
    )
    parser.add_argument(
        "--rolling-start",
        action="store_true",
        help="with --config: start moving at the reference speeds of t = 0 instead of at rest",
    )
    parser.add_argument(
        "--friction",
        type=_friction,
        nargs="+",
        metavar="MU",
        help="floor friction coefficient(s) (default: 1.0 0.3 0.1 0.05)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("physics-out"),
        metavar="DIR",
        help="directory for physics.json, physics.md and the figures (default: physics-out)",
    )
    add_strict_argument(parser)
    add_bag_argument(
        parser, "each run (DIR/CASE-muMU-CONTROLLER, one bag per case, friction and controller)"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``mactrack physics``."""
    try:
        from mactrack.physics import DEFAULT_FRICTIONS, physics_jobs
        from mactrack.physics.cases import PHYSICS_CASES
        from mactrack.physics.plots import save_physics_figures
        from mactrack.physics.report import physics_table
        from mactrack.physics.world import PhysicsWorld, load_world_config
    except ModuleNotFoundError as missing:
        if missing.name != "mujoco":
            raise
        raise MactrackError(
            "mujoco is not installed; install the physics extra: pip install 'mactrack[physics]'"
        ) from None
    given: PhysicsWorld | None = None
    if args.config is not None:
        config, given = load_world_config(args.config)
        # the skid comes from the contacts: [skid] is not run, so it is not checked
        check_before_run(config.with_changes({"skid": {}}), "physics", args.strict)
        start = args.rolling_start or (given is not None and given.rolling_start)
        sources = [(args.config.stem, config, start)]
    else:
        if args.rolling_start:
            raise ConfigError("--rolling-start applies to --config; each case has its own start")
        names = args.case or [name for name, case in PHYSICS_CASES.items() if case.default]
        unknown = [name for name in names if name not in PHYSICS_CASES]
        if unknown:
            raise ConfigError(f"--case {unknown[0]!r}: expected one of {', '.join(PHYSICS_CASES)}")
        sources = [
            (name, PHYSICS_CASES[name].config(), PHYSICS_CASES[name].rolling_start)
            for name in names
        ]
    frictions = (
        tuple(args.friction)
        if args.friction
        else (given.friction,)
        if given is not None
        else DEFAULT_FRICTIONS
    )
    check_new_bag(args.bag)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        job
        for case, config, rolling_start in sources
        for job in physics_jobs(
            config,
            frictions,
            build=given.build if given is not None else None,
            rolling_start=rolling_start,
            case=case,
        )
    ]
    progress = Progress(line=_line)
    runs = list(run_jobs(jobs, progress))
    progress.close()
    for case, _, _ in sources:
        by_friction: dict[float, list[SimResult]] = {}
        for finished in runs:
            if finished.row["case"] == case:
                friction = finished.row["parameters"]["friction"]
                by_friction.setdefault(friction, []).append(finished.result)
        for figure in save_physics_figures(by_friction, out, case):
            print(f"  wrote {figure}", flush=True)
        if args.bag is not None:
            from mactrack.bag import write_simulation_bag

            for friction, results in by_friction.items():
                for result in results:
                    name = run_bag_name(case, friction, result.label)
                    print(f"  wrote {write_simulation_bag(result, args.bag / name, name)}")
    physics_path = write_rows(out / "physics.json", [finished.row for finished in runs])
    table_path = out / "physics.md"
    table_path.write_text(physics_table(runs), encoding="utf-8")
    speed = statistics.median(finished.row["realtime_factor"] for finished in runs)
    print(f"median speed {speed:.0f}x real time over {len(runs)} runs")
    print(f"wrote {physics_path}")
    print(f"wrote {table_path}")
    return 0


def _line(finished: Run) -> str:
    """The console line of a run, with the skid it measured and its speed."""
    row = finished.row
    return (
        f"{console_line(row)}  rms_eta_settled {row['rms_eta_settled'] * 1e3:7.2f} mm/s"
        f"  {row['realtime_factor']:4.0f}x real time"
    )
