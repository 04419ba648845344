"""``mactrack physics``: the figure-eight on a MuJoCo robot whose skid comes from the contacts,
on floors of several frictions."""

from __future__ import annotations

import argparse
import json
import math
import statistics
from pathlib import Path
from typing import Any

from mactrack.config import load_config
from mactrack.errors import MactrackError
from mactrack.scenarios import scenario_config

#: The configuration run when ``--config`` is not given.
DEFAULT_SCENARIO = "fig8-noslip"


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
        help="track the path on a MuJoCo robot whose skid comes from the contacts",
        description=(
            "Runs the path (default: the fig8-noslip scenario) on a rigid-body robot in "
            "MuJoCo (free base, two wheels on velocity-controlled motors, a frictionless "
            "caster) on a floor of each friction, with the MAC controller's skid modes "
            "'ignore' and 'estimate' and Kanayama's law. The skid is measured from the motion "
            "(seed eq. 5), not prescribed: [skid] is not used. Writes OUT/physics.json and, "
            "per friction, the paths and the skid velocity as PNG. Needs mujoco (the "
            "'physics' extra)."
        ),
    )
    parser.add_argument("--friction", type=_friction, nargs="+", metavar="MU",
                        help="floor friction coefficient(s) (default: 1.0 0.3 0.1 0.05)")
    parser.add_argument("--config", type=Path, metavar="FILE",
                        help=f"configuration (TOML; default: the {DEFAULT_SCENARIO} scenario)")
    parser.add_argument("--out", type=Path, default=Path("physics-out"), metavar="DIR",
                        help="directory for physics.json and the figures (default: physics-out)")
    parser.add_argument("--rolling-start", action="store_true",
                        help="start moving at the reference speeds of t = 0 instead of at rest")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``mactrack physics``."""
    try:
        from mactrack.physics import DEFAULT_FRICTIONS, physics_row, run_sweep
        from mactrack.physics.plots import save_physics_figures
        from mactrack.physics.sweep import format_run, realtime_factor
    except ModuleNotFoundError as missing:
        if missing.name != "mujoco":
            raise
        raise MactrackError(
            "mujoco is not installed; install the physics extra: pip install 'mactrack[physics]'"
        ) from None
    config = load_config(args.config) if args.config else scenario_config(DEFAULT_SCENARIO)
    frictions = tuple(args.friction) if args.friction else DEFAULT_FRICTIONS
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    runs = run_sweep(config, frictions, rolling_start=args.rolling_start,
                     progress=lambda r: print(format_run(r), flush=True))
    by_friction: dict[float, list[Any]] = {}
    for r in runs:
        by_friction.setdefault(r.friction, []).append(r.result)
    for figure in save_physics_figures(by_friction, out):
        print(f"  wrote {figure}", flush=True)
    physics_path = out / "physics.json"
    rows = [physics_row(r) for r in runs]
    physics_path.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    speed = statistics.median(realtime_factor(r.result) for r in runs)
    print(f"median speed {speed:.0f}x real time over {len(runs)} runs")
    print(f"wrote {physics_path}")
    return 0
