"""The README's Monte Carlo study: ``rms_pos_settled`` over the randomized skids, noise seeds
and start headings of benches/montecarlo-fig8-skid-noisy.toml, p50 / p95 / p99 / max, for
MAC (estimating, ignoring and told the skid) and the peers, each run ``i`` with the same draws
for every controller (run ``i``'s seed is ``(seed, i)``). MAC runs in the Rust closed loop,
the peers in the Python loop.

    python benches/montecarlo_peers.py [--runs 2000] [--peer-runs 300]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mactrack import simulate_batch
from mactrack.experiments import Job, controller, run_jobs
from mactrack.montecarlo import load_study

STUDY = Path(__file__).with_name("montecarlo-fig8-skid-noisy.toml")
MAC_MODES = ("estimate", "ignore", "known")
PEERS = ("kanayama", "pure-pursuit", "nmpc-oracle")


def _line(name: str, errors_m: list[float]) -> str:
    p50, p95, p99 = np.percentile(np.asarray(errors_m) * 1e3, [50, 95, 99])
    worst = max(errors_m) * 1e3
    return f"| {name} | {len(errors_m)} | {p50:.2f} | {p95:.2f} | {p99:.2f} | {worst:.2f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000, help="runs of each MAC mode")
    parser.add_argument("--peer-runs", type=int, default=300, help="runs of each peer")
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
    for peer in PEERS:
        try:
            factory = controller(peer)
        except Exception as error:  # an optional dependency (casadi) missing
            print(f"| {peer} | skipped: {error} |")
            continue
        jobs = [Job("montecarlo", f"run {i}", peer, c, factory) for i, c in enumerate(configs)]
        rows = [run.row for run in run_jobs(jobs[: args.peer_runs])]
        print(_line(peer, [row["rms_pos_settled"] for row in rows]), flush=True)


if __name__ == "__main__":
    main()
