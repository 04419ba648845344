"""mactrack: Model Algorithm Control (MAC) path tracking for differential-drive robots that
skid, with a Rust core.

The main entry points:

- :func:`load_config` / :func:`scenario_config`: a validated configuration (docs/scenarios.md).
- :class:`MacController`: the controller (seed §4), ``from_config`` and ``step``.
- the paths: :class:`Figure8`, :class:`Circle`, :class:`Line`, :class:`Waypoints`,
  :class:`Polyline`, or any :class:`Curve` timed by a :class:`SpeedProfile` (:class:`CurvePath`).
- :func:`check_feasibility`: what a run asks of the robot, against its limits.
- :func:`simulate`: a closed-loop run with its time series and metrics; :func:`simulate_batch`:
  many runs' metrics on all cores (docs/montecarlo.md).
- :func:`taylor_step`: the Taylor-series ZOH discretization ``Phi_T^M`` of seed eq. 6.
- :func:`settings_schema`: every controller setting with its unit, default and range.
"""

from mactrack._core import (
    SolveReport,
    __version__,
    exact_step,
    plant_step,
    settings_schema,
    taylor_step,
)
from mactrack.closed_loop import simulate_batch
from mactrack.config import Config, load_config
from mactrack.controller import MacController
from mactrack.errors import ConfigError, LinkError, MactrackError
from mactrack.feasibility import FeasibilityReport, check_feasibility
from mactrack.paths import (
    Circle,
    ConstantSpeed,
    Curve,
    CurvePath,
    Figure8,
    Line,
    LineArcCurve,
    Polyline,
    ReferencePath,
    SpeedProfile,
    SplineCurve,
    Waypoints,
    path_from_config,
)
from mactrack.scenarios import SCENARIO_NAMES, scenario_config
from mactrack.sim import SimResult, simulate
from mactrack.skid import SkidProfile, skid_from_config

__all__ = [
    "SCENARIO_NAMES",
    "Circle",
    "Config",
    "ConfigError",
    "ConstantSpeed",
    "Curve",
    "CurvePath",
    "FeasibilityReport",
    "Figure8",
    "Line",
    "LineArcCurve",
    "LinkError",
    "MacController",
    "MactrackError",
    "Polyline",
    "ReferencePath",
    "SimResult",
    "SkidProfile",
    "SolveReport",
    "SpeedProfile",
    "SplineCurve",
    "Waypoints",
    "__version__",
    "check_feasibility",
    "exact_step",
    "load_config",
    "path_from_config",
    "plant_step",
    "scenario_config",
    "settings_schema",
    "simulate",
    "simulate_batch",
    "skid_from_config",
    "taylor_step",
]
