"""``mactrack montecarlo``: a Monte Carlo study of a configuration with a ``[randomize]``
section (docs/montecarlo.md), on this machine's cores or on a Dask cluster."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from mactrack.errors import ConfigError

#: How many of the worst runs are written as configurations to replay.
WORST_RUNS = 5


def register(subparsers: Any) -> None:
    """Adds the ``montecarlo`` subcommand."""
    parser = subparsers.add_parser(
        "montecarlo",
        description=(
            "Runs the configuration of --config --runs times, each run with its own draws of "
            "the [randomize] section (docs/montecarlo.md): in the Rust closed loop on the "
            "kinematic plant, or, when the file has a [physics] section, in the Python loop on "
            "the MuJoCo robot (one run at a time per process; --workers for more). Writes "
            "OUT/runs.parquet (OUT/runs.csv without pyarrow; one row per run: its drawn "
            "values, metrics and solver failures), OUT/summary.json (p50, p95, p99 and max of "
            "each metric, failures, runs per second), a CDF and a histogram of the main metrics "
            "(OUT/cdf-<metric>.png, OUT/hist-<metric>.png), and the worst runs by "
            "rms_pos_settled as configurations OUT/worst/run-<i>.toml to replay with "
            "`mactrack simulate` (`mactrack physics` for a physics study). Rows are the same "
            "whichever way the runs are spread."
        ),
    )
    parser.add_argument("--config", required=True, type=Path, metavar="FILE")
    parser.add_argument("--runs", required=True, type=int, metavar="N", help="number of runs")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--threads", type=int, metavar="N", help="threads on this machine (default: all cores)"
    )
    where.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="start a Dask LocalCluster of N worker processes (extra 'distributed')",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="use the running Dask cluster of this scheduler, e.g. tcp://10.0.0.2:8786",
    )
    parser.add_argument(
        "--chunk",
        type=int,
        metavar="N",
        help="runs shipped together (default 250; 4 in a physics study)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run)


def _positive(name: str, value: int | None) -> None:
    if value is not None and value < 1:
        raise ConfigError(f"{name} = {value}: expected an integer >= 1")


def run(args: argparse.Namespace) -> int:
    """Handler of ``mactrack montecarlo``."""
    from tqdm import tqdm

    from mactrack.montecarlo import (
        config_toml,
        load_study,
        run_study,
        save_figures,
        summarize,
        worst_runs,
        write_rows_table,
    )

    for name in ("runs", "threads", "workers", "chunk"):
        _positive(f"--{name}", getattr(args, name))
    study = load_study(args.config)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    client, cluster = _client(args)
    bar = tqdm(total=args.runs, unit="run", disable=args.no_progress, desc="montecarlo")
    started = time.perf_counter()
    try:
        rows = run_study(
            study,
            args.runs,
            threads=args.threads,
            client=client,
            chunk_size=args.chunk,
            progress=bar.update,
        )
    finally:
        bar.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    wall = time.perf_counter() - started
    table = write_rows_table(rows, out)
    summary = summarize(rows, wall)
    summary["where"] = (
        f"scheduler {args.scheduler}"
        if args.scheduler
        else f"LocalCluster of {args.workers} workers"
        if args.workers
        else "1 process"
        if study.physics
        else f"{args.threads or 'all'} threads"
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    figures = save_figures(rows, out)
    worst_dir = out / "worst"
    worst_dir.mkdir(exist_ok=True)
    for row in worst_runs(rows, count=WORST_RUNS):
        where = f"run {int(row['run'])}"
        config, values = study.config(int(row["run"]))
        world = study.world_with(values, config, where) if study.physics else None
        (worst_dir / f"run-{int(row['run']):06d}.toml").write_text(
            config_toml(config, world), encoding="utf-8"
        )
    settled = summary["metrics"].get("rms_pos_settled")
    line = f"{len(rows)} runs in {wall:.1f} s ({summary['runs_per_s']:.0f} runs/s)"
    if settled:
        line += (
            f"; rms_pos_settled p50 {settled['p50'] * 1e3:.2f} mm, p95 "
            f"{settled['p95'] * 1e3:.2f} mm, p99 {settled['p99'] * 1e3:.2f} mm, max "
            f"{settled['max'] * 1e3:.2f} mm"
        )
    print(line)
    print(
        f"solver failures in {summary['runs_with_solver_failures']} runs; "
        f"{summary['errors']} runs stopped with an error"
    )
    print(f"wrote {table}, {out / 'summary.json'}, {len(figures)} figures, {worst_dir}/")
    return 0


def _client(args: argparse.Namespace) -> tuple[Any, Any]:
    """The Dask client (and the LocalCluster this run started), or ``(None, None)``."""
    if args.workers is None and args.scheduler is None:
        return None, None
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            "--workers and --scheduler need Dask: pip install 'mactrack[distributed]'"
        ) from None
    if args.scheduler is not None:
        try:
            return Client(args.scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as error:
            raise ConfigError(f"--scheduler {args.scheduler}: cannot connect: {error}") from None
    cluster = LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    return Client(cluster), cluster
