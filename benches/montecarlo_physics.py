"""A Monte Carlo study on the MuJoCo robot (benches/montecarlo-physics-fig8-fast.toml) on a
Dask LocalCluster of one worker process and of two, in one run (docs/montecarlo.md).

Prints, with the machine's load average before and after: the median wall time of the study
over ``--repeats`` on each cluster, its runs per second, the CPU time its workers spent over
that wall time (the cores they got: on a machine shared with other work, less than their
number), the two workers' speed-up over one, and whether both gave the rows of the serial run.
Each cluster is started and its workers have imported the physics before the clock starts.

    python benches/montecarlo_physics.py [--runs 32] [--chunk 4] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path
from typing import Any

from distributed import Client, LocalCluster

from mactrack.montecarlo import Study, load_study, run_study

STUDY = Path(__file__).with_name("montecarlo-physics-fig8-fast.toml")


def _import_physics() -> None:
    import mactrack.physics.world  # noqa: F401  (MuJoCo and the physics loop, once per worker)


def _timed_runs(
    study: Study, workers: int, runs: int, chunk: int, repeats: int
) -> tuple[list[float], list[float], list[dict[str, Any]]]:
    """The wall times of ``repeats`` studies on a LocalCluster of ``workers``, the CPU time
    its worker processes spent in each, and the rows."""
    with (
        LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(_import_physics)
        times, cpu, rows = [], [], []
        for _ in range(repeats):
            cpu_before = client.run(time.process_time)
            started = time.perf_counter()
            rows = run_study(study, runs, client=client, chunk_size=chunk)
            times.append(time.perf_counter() - started)
            cpu_after = client.run(time.process_time)
            cpu.append(sum(cpu_after[w] - cpu_before[w] for w in cpu_after))
    return times, cpu, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=32)
    parser.add_argument("--chunk", type=int, default=4, help="runs per Dask task")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}, cores: {os.cpu_count()}")
    study = load_study(STUDY)
    started = time.perf_counter()
    serial = run_study(study, args.runs)
    serial_s = time.perf_counter() - started
    print(f"serial, this process: {args.runs} runs in {serial_s:.2f} s")
    medians = {}
    for workers in (1, 2):
        times, cpu, rows = _timed_runs(study, workers, args.runs, args.chunk, args.repeats)
        medians[workers] = statistics.median(times)
        every = ", ".join(f"{t:.2f}" for t in times)
        cores = statistics.median(c / t for c, t in zip(cpu, times, strict=True))
        print(
            f"LocalCluster of {workers}: median {medians[workers]:.2f} s "
            f"({args.runs / medians[workers]:.1f} runs/s; all {every} s), the workers got "
            f"{cores:.2f} cores; rows "
            f"{'the same as' if rows == serial else 'NOT the same as'} the serial run's"
        )
    print(f"2 workers over 1: {medians[1] / medians[2]:.2f}x")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
