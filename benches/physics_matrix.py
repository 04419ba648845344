"""The wider physics check of docs/physics.md (:mod:`mactrack.physics.matrix`): three robots
unlike the default build x three paths x two starts x four frictions x noise off and on, MAC
ignoring and estimating the skid, given the geometry only and then also told the wheels' lag
and the floor's friction. Writes the full table as markdown and prints the counts.

    python benches/physics_matrix.py --out docs/physics-matrix.md [--processes 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from mactrack.experiments import run_jobs
from mactrack.physics.matrix import (
    LOST_ERROR_M,
    WORSE_TOLERANCE_M,
    Verdict,
    matrix_cases,
    matrix_jobs,
    verdicts,
)


class _Row:
    """What :func:`verdicts` reads of a run."""

    def __init__(self, row: dict) -> None:
        self.row = row


def _rows(told: bool, first: int, stop: int) -> list[dict]:
    """The rows of jobs ``first:stop`` (built again in the worker: jobs hold closures)."""
    return [run.row for run in run_jobs(matrix_jobs(matrix_cases(), told)[first:stop])]


def run_all(told: bool, processes: int, chunk: int = 8) -> list[_Row]:
    """The rows of :func:`matrix_jobs` in order, over ``processes`` workers, with a count."""
    total = len(matrix_jobs(matrix_cases(), told))
    starts = range(0, total, chunk)
    rows: list[_Row] = []
    started = time.perf_counter()
    with ProcessPoolExecutor(processes) as pool:
        stops = [min(i + chunk, total) for i in starts]
        for chunk_rows in pool.map(_rows, [told] * len(starts), starts, stops):
            rows += [_Row(row) for row in chunk_rows]
            elapsed = time.perf_counter() - started
            print(f"\r{len(rows)}/{total} runs, {elapsed:.0f} s", end="", file=sys.stderr)
    print(file=sys.stderr)
    return rows


def _cell(verdict: Verdict, beyond_grip: bool) -> str:
    def mm(error_m: float, lost: bool) -> str:
        return "lost" if lost else f"{error_m * 1e3:.2g}"

    ignore = mm(verdict.ignore_m, verdict.ignore_lost)
    text = f"{ignore} / {mm(verdict.estimate_m, verdict.estimate_lost)}"
    if verdict.estimate_lost and not verdict.ignore_lost:
        text = f"**{text}** (lost)"
    elif verdict.estimate_worse:
        text = f"**{text}**"
    return f"{text} (beyond the grip)" if beyond_grip else text


def table(found: list[Verdict], frictions: Sequence[float], beyond: set[str]) -> str:
    """One row per robot, path, start and noise; one column per friction; ``beyond``: the
    cases whose path asks more than the grip."""
    by_name = {v.case: v for v in found}
    keys = sorted({v.case.rsplit("/", 2)[0] + "/" + v.noise for v in found}, key=_order(found))
    header = "| robot / path / start / noise | " + " | ".join(f"mu {f:g}" for f in frictions)
    lines = [header + " |", "|---|" + "---|" * len(frictions)]
    for key in keys:
        stem, noise = key.rsplit("/", 1)
        names = [f"{stem}/mu{f:g}/noise-{noise}" for f in frictions]
        cells = [_cell(by_name[name], name in beyond) for name in names]
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _order(found: list[Verdict]):
    first = {}
    for i, v in enumerate(found):
        first.setdefault(v.case.rsplit("/", 2)[0] + "/" + v.noise, i)
    return lambda key: first[key]


def counts(found: list[Verdict], beyond: set[str]) -> str:
    """Lost and worse counts, noise-free and noisy."""
    lines = [
        "| noise | cases | beyond the grip | ignore lost | estimate lost | estimate lost where "
        "ignore holds | estimate worse than ignore + tol |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for noise in ("off", "on"):
        of = [v for v in found if v.noise == noise]
        lines.append(
            f"| {noise} | {len(of)} | {sum(v.case in beyond for v in of)} "
            f"| {sum(v.ignore_lost for v in of)} "
            f"| {sum(v.estimate_lost for v in of)} "
            f"| {sum(v.estimate_lost and not v.ignore_lost for v in of)} "
            f"| {sum(v.estimate_worse for v in of)} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="markdown file to write")
    parser.add_argument("--processes", type=int, default=2)
    args = parser.parse_args()
    cases = matrix_cases()
    frictions = sorted({c.friction for c in cases}, reverse=True)
    beyond = {case.name for case in cases if case.grip_share() > 1.0}
    sections = []
    for told in (False, True):
        rows = run_all(told, args.processes)
        found = verdicts(rows)  # type: ignore[arg-type]
        title = "told the wheels' lag and the floor's friction" if told else "geometry only"
        summary = counts(found, beyond)
        print(f"\n{title}\n{summary}")
        sections.append(f"## {title}\n\n{summary}\n\n{table(found, frictions, beyond)}\n")
    tolerance = ", ".join(f"{k} {v * 1e3:g} mm" for k, v in WORSE_TOLERANCE_M.items())
    args.out.write_text(
        "# The wider physics check\n\n"
        "Written by `python benches/physics_matrix.py` (mactrack.physics.matrix). Each cell: "
        "rms_pos_settled [mm] of MAC ignoring / estimating the skid; `lost`: an error above "
        f"{LOST_ERROR_M * 1e3:g} mm after 10 s; bold: estimating worse than ignoring by more "
        f"than the tolerance (noise {tolerance}); beyond the grip: the path asks more "
        "acceleration of C than the tyres give on that floor.\n\n" + "\n".join(sections)
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
