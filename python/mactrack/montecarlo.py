"""Monte Carlo studies (docs/montecarlo.md): a configuration with a ``[randomize]`` section,
run ``N`` times with its draws, each run in the Rust closed loop on the kinematic plant, or,
when the file has a ``[physics]`` section (:mod:`mactrack.physics.world`), in the Python loop on
the MuJoCo robot.

``[randomize]`` maps a configuration key (``section.key``, or ``skid.terms[i].key`` for a
term of the skid profile) to a draw, one of::

    "skid.terms[1].amplitude" = { uniform = [0.0, 0.08] }   # low, high
    "sim.start_heading_deg" = { normal = [30.0, 10.0] }     # mean, standard deviation
    "robot.c" = { choice = [0.05, 0.1, 0.2] }               # one of the values
    "sensors.seed" = { integers = [0, 1000000] }            # an integer, both ends included
    "physics.friction" = { uniform = [0.05, 1.0] }          # a key of [physics]

and ``seed`` (an integer >= 0, default 0). Run ``i`` draws its values, in the section's order,
from ``numpy.random.default_rng(SeedSequence([seed, i]))``: its values depend only on
``(seed, i)``, so a study run serially, on threads or on a Dask cluster gives the same rows.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mactrack.closed_loop import run_batch, run_spec
from mactrack.config import SECTIONS, Config, config_from_dict
from mactrack.errors import ConfigError, MactrackError
from mactrack.metrics import METRIC_KEYS

if TYPE_CHECKING:
    from mactrack.physics.world import PhysicsWorld

#: The draws a key can take, with what each needs.
DRAWS = {
    "uniform": "[low, high] with low <= high",
    "normal": "[mean, std] with std >= 0",
    "choice": "a non-empty list of values",
    "integers": "[low, high], integers with low <= high (both included)",
}
#: The metrics a study's rows hold (the compute time is left out: it is not the same on two
#: machines, and rows must be).
ROW_METRICS = tuple(key for key in METRIC_KEYS if key != "step_time_us")
#: Runs shipped together to a Dask worker by default: a kinematic run takes milliseconds, a
#: physics run a good part of a second.
KINEMATIC_CHUNK = 250
PHYSICS_CHUNK = 4
#: The metrics drawn as a CDF and a histogram.
FIGURE_METRICS = ("rms_pos_settled", "max_pos_settled", "rms_heading_settled", "control_effort")

#: Why a physics study draws no ``[skid]`` key, and the other keys it does not run.
NO_SKID_IN_PHYSICS = (
    "the physics makes its own skid ([skid] is not used): expected a key of another section, "
    "e.g. physics.friction"
)
UNUSED_BY_PHYSICS = {
    "skid.full_speed": NO_SKID_IN_PHYSICS,
    "plant.substeps": "the physics steps by physics.timestep_s: expected physics.timestep_s",
    "plant.wheel_time_constant": "the physics' wheels lag by "
    "physics.speed_loop_time_constant_s: expected that key",
}

_TERM_KEY = re.compile(r"^skid\.terms\[(\d+)\]\.(\w+)$")
_SECTION_KEY = re.compile(r"^(\w+)\.(\w+)$")


@dataclass(frozen=True)
class Draw:
    """One key of ``[randomize]`` and its distribution."""

    key: str
    kind: str
    values: tuple[Any, ...]

    def sample(self, rng: np.random.Generator) -> Any:
        """A value from ``rng``."""
        if self.kind == "uniform":
            return float(rng.uniform(self.values[0], self.values[1]))
        if self.kind == "normal":
            return float(rng.normal(self.values[0], self.values[1]))
        if self.kind == "integers":
            return int(rng.integers(self.values[0], self.values[1], endpoint=True))
        return self.values[int(rng.integers(len(self.values)))]


@dataclass(frozen=True)
class Study:
    """A base configuration (as TOML-shaped data, with its ``[physics]`` table in a physics
    study) and the draws of ``[randomize]``."""

    base: dict[str, Any]
    draws: tuple[Draw, ...]
    seed: int = 0
    base_dir: Path | None = None

    @property
    def physics(self) -> bool:
        """Whether the runs are on the MuJoCo robot (the base has ``[physics]``)."""
        return "physics" in self.base

    def parameters(self, index: int) -> dict[str, Any]:
        """The values run ``index`` draws, by key."""
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, index]))
        return {draw.key: draw.sample(rng) for draw in self.draws}

    def config(self, index: int) -> tuple[Config, dict[str, Any]]:
        """Run ``index``'s configuration and its drawn values."""
        values = self.parameters(index)
        return self.config_with(values, f"run {index}"), values

    def config_with(self, values: Mapping[str, Any], where: str) -> Config:
        """The base configuration with ``values`` set, validated as a file is."""
        data = apply_values(self.base, values)
        data.pop("physics", None)
        try:
            return config_from_dict(data, base_dir=self.base_dir)
        except ConfigError as error:
            raise ConfigError(f"{where} of the study: {error}") from None

    def world_with(self, values: Mapping[str, Any], config: Config, where: str) -> PhysicsWorld:
        """The ``[physics]`` world of a physics study with ``values`` set, checked against
        the run's ``config``."""
        from mactrack.physics.world import world_from_dict

        try:
            return world_from_dict(apply_values(self.base, values)["physics"], config)
        except ConfigError as error:
            raise ConfigError(f"{where} of the study: {error}") from None


def apply_values(base: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of TOML-shaped ``base`` with each ``key = value`` set."""
    data = {section: dict(keys) for section, keys in base.items()}
    if "skid" in data:
        data["skid"]["terms"] = [dict(term) for term in data["skid"].get("terms", [])]
    for key, value in values.items():
        term = _TERM_KEY.match(key)
        if term:
            data["skid"]["terms"][int(term.group(1))][term.group(2)] = value
        else:
            section, name = key.split(".")
            data.setdefault(section, {})[name] = value
    return data


def load_study(path: str | Path) -> Study:
    """Reads a configuration file with a ``[randomize]`` section (see the module docs); the
    rest is checked as :func:`mactrack.load_config` checks a file, and one draw of every key
    is tried. Errors name the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
    return study_from_dict(data, base_dir=path.parent)


def study_from_dict(data: Mapping[str, Any], base_dir: Path | None = None) -> Study:
    """A :class:`Study` from TOML-shaped data with a ``[randomize]`` section."""
    data = dict(data)
    randomize = data.pop("randomize", None)
    if not isinstance(randomize, Mapping):
        raise ConfigError(
            "a Monte Carlo study needs a [randomize] section: keys such as "
            '"skid.terms[0].amplitude" = { uniform = [0.0, 0.08] } (docs/montecarlo.md)'
        )
    physics = "physics" in data
    if physics:
        data = _physics_data(data)
    base = config_from_dict(
        {s: keys for s, keys in data.items() if s != "physics"}, base_dir=base_dir
    )
    if physics:
        from mactrack.physics.world import world_from_dict

        world_from_dict(data["physics"], base)  # the base's own world, before any draw
    seed = randomize.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"randomize.seed = {seed!r}: expected an integer >= 0")
    draws = tuple(
        _draw(key, spec, base, physics) for key, spec in randomize.items() if key != "seed"
    )
    if not draws:
        raise ConfigError("[randomize] draws nothing: expected at least one key with a draw")
    tables = base.to_dict()
    if physics:
        tables["physics"] = dict(data["physics"])
    study = Study(tables, draws, seed, base_dir)
    config, values = study.config(0)  # every key applies, one draw of each is a valid run
    if physics:
        study.world_with(values, config, "run 0")
    return study


def _physics_data(data: Mapping[str, Any]) -> dict[str, Any]:
    """Study data with its ``physics.case`` resolved (:func:`~mactrack.physics.world.resolve_case`);
    a missing ``mujoco`` is an error that says which extra to install."""
    try:
        from mactrack.physics.world import resolve_case
    except ModuleNotFoundError as missing:
        if missing.name != "mujoco":
            raise
        raise MactrackError(
            "a study with [physics] runs on MuJoCo, which is not installed; install the physics "
            "extra: pip install 'mactrack[physics]'"
        ) from None
    return resolve_case(data)


def _draw(key: str, spec: Any, base: Config, physics: bool) -> Draw:
    where = f"randomize.{key!s}"
    term = _TERM_KEY.match(key)
    if term and physics:
        raise ConfigError(f"{where}: {NO_SKID_IN_PHYSICS}")
    if term:
        index, name = int(term.group(1)), term.group(2)
        terms = base.skid.terms
        if index >= len(terms):
            raise ConfigError(
                f"{where}: skid.terms has {len(terms)} terms: expected an index below {len(terms)}"
            )
        if name == "kind" or not hasattr(terms[index], name):
            raise ConfigError(f"{where}: skid.terms[{index}] has no key {name!r}")
    elif key.startswith("physics."):
        if not physics:
            raise ConfigError(
                f"{where}: the study has no [physics] section: expected one (e.g. [physics] "
                'case = "fig8-fast-flying") to run on MuJoCo, or a key of another section'
            )
        from mactrack.physics.world import WORLD_KEYS

        if key.removeprefix("physics.") not in WORLD_KEYS:
            raise ConfigError(
                f"{where}: expected physics.<key> with a key of {', '.join(WORLD_KEYS)}"
            )
    elif physics and key in UNUSED_BY_PHYSICS:
        raise ConfigError(f"{where}: {UNUSED_BY_PHYSICS[key]}")
    else:
        match = _SECTION_KEY.match(key)
        if (
            not match
            or match.group(1) not in SECTIONS
            or match.group(1) == "skid"
            and (match.group(2) != "full_speed")
        ):
            raise ConfigError(
                f"{where}: expected section.key (one of the sections "
                f"{', '.join([*SECTIONS, 'physics'])}) or skid.terms[i].key"
            )
        if match.group(1) == "sensors" and base.sensors is None:
            raise ConfigError(f"{where}: the configuration has no [sensors] to randomize")
    if not isinstance(spec, Mapping) or len(spec) != 1 or next(iter(spec)) not in DRAWS:
        raise ConfigError(
            f"{where} = {spec!r}: expected one draw, e.g. {{ uniform = [0.0, 1.0] }}: "
            + "; ".join(f"{kind} = {what}" for kind, what in DRAWS.items())
        )
    kind, values = next(iter(spec.items()))
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where}.{kind} = {values!r}: expected {DRAWS[kind]}")
    if kind in ("uniform", "normal", "integers"):
        numbers = all(
            not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
            for v in values
        )
        ok = len(values) == 2 and numbers
        if ok and kind == "uniform":
            ok = values[0] <= values[1]
        if ok and kind == "normal":
            ok = values[1] >= 0
        if ok and kind == "integers":
            ok = all(isinstance(v, int) for v in values) and values[0] <= values[1]
        if not ok:
            raise ConfigError(f"{where}.{kind} = {values!r}: expected {DRAWS[kind]}")
    return Draw(key, kind, tuple(values))


# --------------------------------------------------------------------------- running


def run_chunk(
    study: Study, indices: Sequence[int], threads: int | None = 1
) -> list[dict[str, Any]]:
    """The rows of the runs ``indices`` of ``study``: the run's index, its drawn values, its
    metrics (:data:`ROW_METRICS`, and in a physics study the measured skid) and ``error``
    (empty, or why the run stopped). Kinematic runs go on ``threads`` threads of the Rust
    loop, physics runs one after the other here (``threads`` must be 1 or None). What a Dask
    worker runs for a chunk."""
    if study.physics:
        if threads not in (None, 1):
            raise ConfigError(
                f"threads = {threads}: a physics study runs in the Python loop, one run at a "
                "time in a process; expected 1, or a Dask cluster (--workers) for more"
            )
        return [_physics_row(study, index) for index in indices]
    drawn = [study.config(i) for i in indices]
    results = run_batch([run_spec(config) for config, _ in drawn], threads=threads)
    return [
        _row(index, values, result["metrics"], result["error"] or "", ROW_METRICS)
        for index, (_, values), result in zip(indices, drawn, results, strict=True)
    ]


def _physics_row(study: Study, index: int) -> dict[str, Any]:
    """The row of run ``index`` of a physics study, on the MuJoCo robot."""
    from mactrack.physics.world import SKID_ROW_METRICS, run_metrics

    config, values = study.config(index)
    world = study.world_with(values, config, f"run {index}")
    keys = (*ROW_METRICS, *SKID_ROW_METRICS)
    try:
        metrics = run_metrics(config, world)
    except MactrackError as error:
        return _row(index, values, None, str(error), keys)
    return _row(index, values, metrics, "", keys)


def _row(
    index: int,
    values: Mapping[str, Any],
    metrics: Mapping[str, Any] | None,
    error: str,
    keys: Sequence[str],
) -> dict[str, Any]:
    """A row: the run's index, its drawn values, its metrics of ``keys`` (NaN when it has
    none) and ``error``."""
    row: dict[str, Any] = {"run": index, **values}
    for key in keys:
        row[key] = (metrics or {}).get(key, math.nan)
    row["error"] = error
    return row


def chunks(runs: int, size: int) -> list[list[int]]:
    """``range(runs)`` in consecutive chunks of at most ``size``."""
    return [list(range(start, min(start + size, runs))) for start in range(0, runs, size)]


def run_study(
    study: Study,
    runs: int,
    *,
    threads: int | None = None,
    client: Any = None,
    chunk_size: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[dict[str, Any]]:
    """Every run's row, in the order of the runs: here on ``threads`` threads (None: all
    cores; a physics study runs here one run at a time), or on the Dask ``client``'s cluster
    in chunks of ``chunk_size`` runs (None: :data:`KINEMATIC_CHUNK` or
    :data:`PHYSICS_CHUNK`). ``progress(n)`` is told each time ``n`` more runs are done."""
    if runs < 1:
        raise ValueError(f"runs = {runs}: expected at least 1")
    if chunk_size is None:
        chunk_size = PHYSICS_CHUNK if study.physics else KINEMATIC_CHUNK
    pieces = chunks(runs, chunk_size)
    rows: list[dict[str, Any]] = []
    if client is None:
        for piece in pieces:
            rows.extend(run_chunk(study, piece, threads))
            if progress is not None:
                progress(len(piece))
        return rows
    from distributed import as_completed

    futures = [client.submit(run_chunk, study, piece, 1, pure=False) for piece in pieces]
    done: dict[int, list[dict[str, Any]]] = {}
    order = {future.key: i for i, future in enumerate(futures)}
    for future in as_completed(futures):
        done[order[future.key]] = future.result()
        if progress is not None:
            progress(len(done[order[future.key]]))
    for i in range(len(pieces)):
        rows.extend(done[i])
    return rows


# --------------------------------------------------------------------------- summary


def summarize(rows: Sequence[Mapping[str, Any]], wall_time_s: float) -> dict[str, Any]:
    """``p50``, ``p95``, ``p99`` and ``max`` of each metric over the runs that finished,
    the runs with solver failures, the runs that stopped with an error, and runs per second."""
    finished = [row for row in rows if not row["error"]]
    metrics: dict[str, dict[str, float]] = {}
    for key in ROW_METRICS:
        values = np.array(
            [float(row[key]) for row in finished if row[key] is not None], dtype=float
        )
        if len(values) == 0:
            continue
        metrics[key] = {
            "p50": float(np.percentile(values, 50)),
            "p95": float(np.percentile(values, 95)),
            "p99": float(np.percentile(values, 99)),
            "max": float(np.max(values)),
        }
    return {
        "runs": len(rows),
        "errors": len(rows) - len(finished),
        "runs_with_solver_failures": sum(1 for row in finished if row["solver_failures"] > 0),
        "solver_failures": int(sum(row["solver_failures"] for row in finished)),
        "wall_time_s": wall_time_s,
        "runs_per_s": len(rows) / wall_time_s if wall_time_s > 0 else math.inf,
        "metrics": metrics,
    }


def worst_runs(
    rows: Sequence[Mapping[str, Any]], metric: str = "rms_pos_settled", count: int = 5
) -> list[Mapping[str, Any]]:
    """The ``count`` runs with the largest ``metric`` (runs that stopped with an error first)."""

    def badness(row: Mapping[str, Any]) -> tuple[bool, float]:
        return (bool(row["error"]), float(row[metric]) if not row["error"] else math.inf)

    return sorted(rows, key=badness, reverse=True)[:count]


def config_toml(config: Config, world: PhysicsWorld | None = None) -> str:
    """``config`` as a TOML file that :func:`mactrack.load_config` reads back; with the
    ``[physics]`` table of ``world``, a file that ``mactrack physics --config`` reads."""
    from mactrack.config_reference import toml_value

    lines: list[str] = []
    tables = config.to_dict()
    if world is not None:
        tables["physics"] = world.to_dict()
    for section, keys in tables.items():
        lines.append(f"[{section}]")
        for key, value in keys.items():
            if section == "skid" and key == "terms":
                lines.append("terms = [")
                for term in value:
                    inner = ", ".join(f"{k} = {toml_value(v)}" for k, v in term.items())
                    lines.append(f"  {{ {inner} }},")
                lines.append("]")
            else:
                lines.append(f"{key} = {toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def write_rows_table(rows: Sequence[Mapping[str, Any]], out: Path) -> Path:
    """``out/runs.parquet`` when pyarrow is installed, else ``out/runs.csv``."""
    columns = list(rows[0]) if rows else ["run"]
    try:
        import pyarrow as pa  # type: ignore[import-not-found, unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        import csv

        path = out / "runs.csv"
        with path.open("w", newline="", encoding="utf-8") as file:
            writer = csv.DictWriter(file, fieldnames=columns)
            writer.writeheader()
            writer.writerows(rows)
        return path
    path = out / "runs.parquet"
    pq.write_table(pa.table({c: [row[c] for row in rows] for c in columns}), path)
    return path


def save_figures(
    rows: Sequence[Mapping[str, Any]], out: Path, metrics: Iterable[str] = FIGURE_METRICS
) -> list[Path]:
    """A CDF and a histogram of each of ``metrics`` over the finished runs:
    ``out/cdf-<metric>.png``, ``out/hist-<metric>.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    finished = [row for row in rows if not row["error"]]
    paths = []
    for key in metrics:
        values = np.sort(
            np.array([float(row[key]) for row in finished if row[key] is not None], dtype=float)
        )
        if len(values) == 0:
            continue
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.step(values, np.arange(1, len(values) + 1) / len(values), where="post")
        for q in (50, 95, 99):
            ax.axvline(float(np.percentile(values, q)), ls=":", lw=0.8, color="grey")
        paths.append(
            _save(
                fig,
                ax,
                key,
                "share of runs",
                f"CDF of {key} over {len(values)} runs",
                out / f"cdf-{key}.png",
            )
        )
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.hist(values, bins=min(50, max(5, len(values) // 20)))
        paths.append(
            _save(fig, ax, key, "runs", f"{key} over {len(values)} runs", out / f"hist-{key}.png")
        )
    return paths


def _save(fig: Any, ax: Any, xlabel: str, ylabel: str, title: str, path: Path) -> Path:
    """Labels ``ax``, writes ``fig`` to ``path`` and closes it."""
    import matplotlib.pyplot as plt

    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
