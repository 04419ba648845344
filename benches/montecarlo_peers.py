"""The README's Monte Carlo study: ``rms_pos_settled`` over the randomized skids, noise seeds
and start headings of benches/montecarlo-fig8-skid-noisy.toml, p50 / p95 / p99 / max, for
MAC (estimating, ignoring and told the skid) and the peers, each run ``i`` with the same draws
for every controller (run ``i``'s seed is ``(seed, i)``). MAC runs in the Rust closed loop,
the peers in the Python loop.

    python benches/montecarlo_peers.py [--runs 2000] [--peer-runs 200] [--processes 2]
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mactrack import simulate_batch
from mactrack.experiments import Job, controller, run_jobs
from mactrack.montecarlo import load_study

STUDY = Path(__file__).with_name("montecarlo-fig8-skid-noisy.toml")
MAC_MODES = ("estimate", "ignore", "known")
PEERS = ("kanayama", "pure-pursuit", "nmpc", "nmpc-oracle")
#: Runs of a peer each worker process takes at a time.
CHUNK_RUNS = 10


def _line(name: str, errors_m: list[float]) -> str:
    p50, p95, p99 = np.percentile(np.asarray(errors_m) * 1e3, [50, 95, 99])
    worst = max(errors_m) * 1e3
    return f"| {name} | {len(errors_m)} | {p50:.2f} | {p95:.2f} | {p99:.2f} | {worst:.2f} |"


def _peer_errors(peer: str, first: int, stop: int) -> list[float]:
    """``rms_pos_settled`` of ``peer`` on runs ``first:stop`` of the study (the jobs are built
    in the worker: they hold closures)."""
    study = load_study(STUDY)
    factory = controller(peer)
    jobs = [
        Job("montecarlo", f"run {i}", peer, study.config(i)[0], factory) for i in range(first, stop)
    ]
    return [run.row["rms_pos_settled"] for run in run_jobs(jobs)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000, help="runs of each MAC mode")
    parser.add_argument("--peer-runs", type=int, default=200, help="runs of each peer")
    parser.add_argument("--processes", type=int, default=2, help="worker processes for the peers")
    args = parser.parse_args()
    study = load_study(STUDY)
    configs = [study.config(i)[0] for i in range(args.runs)]
    print("| controller | runs | p50 [mm] | p95 [mm] | p99 [mm] | max [mm] |")
    print("|---|---:|---:|---:|---:|---:|")
    for mode in MAC_MODES:
        changed = [c.with_changes({"controller": {"skid": mode}}) for c in configs]
        rows = simulate_batch(changed)
        errors = [row["metrics"]["rms_pos_settled"] for row in rows]
        print(_line(f"MAC, skid {mode}", errors), flush=True)
        # the draws the peers run, for a like-for-like tail
        print(_line(f"MAC, skid {mode}, the peers' draws", errors[: args.peer_runs]), flush=True)
    starts = range(0, args.peer_runs, CHUNK_RUNS)
    stops = [min(first + CHUNK_RUNS, args.peer_runs) for first in starts]
    with ProcessPoolExecutor(args.processes) as pool:
        for peer in PEERS:
            try:
                controller(peer)
            except Exception as error:  # an optional dependency (casadi) missing
                print(f"| {peer} | skipped: {error} |")
                continue
            errors: list[float] = []
            for chunk in pool.map(_peer_errors, [peer] * len(stops), starts, stops):
                errors += chunk
                print(f"\r{peer}: {len(errors)}/{args.peer_runs} runs", end="", file=sys.stderr)
            print(file=sys.stderr)
            print(_line(peer, errors), flush=True)


if __name__ == "__main__":
    main()
