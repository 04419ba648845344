"""The closed loop in Python (``mactrack.sim.run_closed_loop`` on ``mactrack.plant.Plant``)
and in Rust (``rust/closed_loop.rs``) side by side (docs/montecarlo.md).

Prints, with the machine's load average: per standard scenario the median time of one run of
each loop and the Rust loop's closed-loop steps per second on one core; the Rust batch's
speed-up on 2 threads over 1; the time of a randomized study of
benches/montecarlo-fig8-skid-noisy.toml. Medians of ``--repeats`` runs.

    python benches/closed_loop_bench.py [--repeats 15] [--study-runs 10000]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mactrack import SCENARIO_NAMES, scenario_config
from mactrack._core import closed_loop, closed_loop_batch
from mactrack.closed_loop import run_spec
from mactrack.config import Config
from mactrack.montecarlo import load_study, run_study
from mactrack.plant import Plant
from mactrack.sim import run_closed_loop
from mactrack.skid import skid_from_config

STUDY = Path(__file__).with_name("montecarlo-fig8-skid-noisy.toml")


def _median_time(run: Callable[..., object], repeats: int, *args: object) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        run(*args)
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def _python_run(config: Config) -> object:
    start = np.array([*config.sim.start, math.radians(config.sim.start_heading_deg)])
    return run_closed_loop(config, Plant(config, skid_from_config(config), start))


def _rust_run(settings: dict[str, Any], spec: dict[str, Any]) -> object:
    return closed_loop(settings, spec, record=False, timed=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--study-runs", type=int, default=10000)
    parser.add_argument("--batch", type=int, default=200, help="runs of the 2-thread batch")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}, cores: {os.cpu_count()}")
    print("scenario          python loop   rust loop   speed-up   rust steps/s (1 core)")
    for name in SCENARIO_NAMES:
        config = scenario_config(name)
        python = _median_time(_python_run, max(3, args.repeats // 3), config)
        rust = _median_time(_rust_run, args.repeats, *run_spec(config))
        print(
            f"{name:16s} {python * 1e3:9.2f} ms {rust * 1e3:9.3f} ms {python / rust:8.1f}x"
            f"   {config.steps / rust:12,.0f}"
        )
    settings, spec = run_spec(scenario_config("fig8-skid-noisy"))
    runs = [(settings, spec)] * args.batch
    one = _median_time(closed_loop_batch, 3, runs, 1)
    two = _median_time(closed_loop_batch, 3, runs, 2)
    print(
        f"batch of {args.batch} fig8-skid-noisy runs: 1 thread {one:.2f} s, 2 threads "
        f"{two:.2f} s: {one / two:.2f}x"
    )
    study = load_study(STUDY)
    started = time.perf_counter()
    rows = run_study(study, args.study_runs)
    wall = time.perf_counter() - started
    print(
        f"{args.study_runs} randomized fig8-skid-noisy runs (all cores): {wall:.1f} s, "
        f"{args.study_runs / wall:.0f} runs/s, {sum(bool(r['error']) for r in rows)} errors"
    )
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
