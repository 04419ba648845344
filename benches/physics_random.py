"""The randomized physics check of docs/physics.md: robots, paths, floors, starts and sensors
drawn at random (benches/physics-random-ahead.toml, benches/physics-random-behind.toml: 4-15 kg,
the centre of mass ahead of or behind the axle, 10-80 ms wheel loops, soft to stiff tyres,
torque limits, wheel radii and tracks, figure-eights of 1.5-3 m on 30-60 s laps, friction 1,
0.3 or 0.1, 5 mm / 0.5 deg sensor noise or none), each draw run with MAC ignoring the skid and
estimating it, given the geometry only. None of the robots is one of the repository's. With
``--imu`` every robot carries the IMU of docs/imu.md (:data:`IMU`), which the estimate fuses.

Prints and writes (``--out``, markdown) per family the runs lost by each controller (an error
of H above 100 mm after 10 s), those estimating loses where ignoring holds, and those where
estimating leaves more than ignoring plus the tolerance of the physics check (0.05 mm
noise-free, 0.3 mm with noise), with the worst of them.

    python benches/physics_random.py [--runs 200] [--processes 2] [--imu] [--out FILE]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from mactrack.montecarlo import Study, apply_values, chunks, load_study, run_chunk
from mactrack.physics.matrix import Verdict, run_lost

FAMILIES = {
    "ahead": Path(__file__).with_name("physics-random-ahead.toml"),
    "behind": Path(__file__).with_name("physics-random-behind.toml"),
}
SKID_MODES = ("ignore", "estimate")
#: Runs shipped to a worker together.
CHUNK = 4
#: The IMU of ``--imu``: ``[sensors.imu]`` of docs/imu.md's figures, biases included.
IMU: Mapping[str, Any] = {
    "accel_noise": 0.01,
    "gyro_noise": 0.002,
    "accel_bias": [0.03, -0.02],
    "gyro_bias": 0.005,
}


def study(family: str, skid: str, imu: bool = False) -> Study:
    """The family's study with the controller's skid mode set, its robots with :data:`IMU`
    when ``imu``."""
    base = load_study(FAMILIES[family])
    data = apply_values(base.base, {"controller.skid": skid})
    if imu:
        data["sensors"]["imu"] = dict(IMU)
    return replace(base, base=data)


def _rows(family: str, skid: str, imu: bool, indices: Sequence[int]) -> list[dict[str, Any]]:
    return run_chunk(study(family, skid, imu), indices, 1)


def run_all(
    runs: int, processes: int, imu: bool = False
) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """Every family's runs in both skid modes, on ``processes`` workers, with a count."""
    jobs = [
        (f, s, imu, piece) for f in FAMILIES for s in SKID_MODES for piece in chunks(runs, CHUNK)
    ]
    rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    started, done, total = time.perf_counter(), 0, len(FAMILIES) * len(SKID_MODES) * runs
    with ProcessPoolExecutor(processes) as pool:
        results = pool.map(_rows, *zip(*jobs, strict=True))
        for (family, skid, _, piece), chunk_rows in zip(jobs, results, strict=True):
            rows.setdefault((family, skid), []).extend(chunk_rows)
            done += len(piece)
            elapsed = time.perf_counter() - started
            print(f"\r{done}/{total} runs, {elapsed:.0f} s", end="", file=sys.stderr)
    print(file=sys.stderr)
    return rows


@dataclass(frozen=True)
class Pair:
    """One draw run both ways, judged as the physics check judges a case."""

    ignore: Mapping[str, Any]
    estimate: Mapping[str, Any]

    @property
    def noisy(self) -> bool:
        return (
            self.ignore["sensors.position_noise"] > 0
            or self.ignore["sensors.heading_noise_deg"] > 0
        )

    @property
    def verdict(self) -> Verdict:
        return Verdict(
            f"run {self.ignore['run']}",
            "on" if self.noisy else "off",
            self.ignore["rms_pos_settled"],
            self.estimate["rms_pos_settled"],
            run_lost(self.ignore),
            run_lost(self.estimate),
        )

    @property
    def lost_where_ignore_holds(self) -> bool:
        return self.verdict.estimate_lost and not self.verdict.ignore_lost

    @property
    def excess_m(self) -> float:
        """How much more error estimating leaves than ignoring [m]."""
        return self.verdict.estimate_m - self.verdict.ignore_m

    @property
    def worse(self) -> bool:
        """Worse beyond the tolerance where both held the path (a loss is counted as such)."""
        v = self.verdict
        return v.estimate_worse and not (v.ignore_lost or v.estimate_lost)

    def describe(self) -> str:
        r = self.ignore
        return (
            f"run {r['run']}: mu {r['physics.friction']:g}, {r['physics.body_mass_kg']:.1f} kg, "
            f"CoM {r['physics.com_offset_m'] * 100:+.1f} cm, "
            f"wheels {r['physics.speed_loop_time_constant_s'] * 1e3:.0f} ms, "
            f"contact {r['physics.contact_time_constant_s'] * 1e3:.0f} ms, "
            f"{'rolling' if r['physics.rolling_start'] else 'from rest'}, "
            f"lap {r['path.period']:.0f} s, noise {'on' if self.noisy else 'off'}: "
            f"ignore {r['rms_pos_settled'] * 1e3:.2f} mm, "
            f"estimate {self.estimate['rms_pos_settled'] * 1e3:.2f} mm"
        )


def report(
    rows: Mapping[tuple[str, str], list[dict[str, Any]]], runs: int, imu: bool = False
) -> str:
    """The markdown of the module docs."""
    lines = [
        "# The randomized physics check" + (", with an IMU" if imu else ""),
        "",
        f"Written by `python benches/physics_random.py{' --imu' if imu else ''}` "
        "(docs/physics.md): robots drawn by",
        "benches/physics-random-ahead.toml and benches/physics-random-behind.toml, each draw run",
        "with MAC ignoring and estimating the skid, given the geometry only"
        + (
            "; every robot carries the IMU of docs/imu.md (0.01 m/s^2, 0.002 rad/s, biases "
            "[0.03, -0.02] m/s^2 and 0.005 rad/s), which the estimate fuses"
            if imu
            else ""
        )
        + ". Lost: an error of H",
        "above 100 mm after 10 s; worse: estimating leaves more than ignoring plus 0.05 mm",
        "(noise-free) or 0.3 mm (noisy), where neither is lost.",
        "",
        "| robots | runs | ignore lost | estimate lost | estimate lost where ignore holds "
        "| estimate worse than ignore + tol | median excess of those [mm] |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    notes = []
    for family in FAMILIES:
        pairs = [
            Pair(i, e)
            for i, e in zip(rows[(family, "ignore")], rows[(family, "estimate")], strict=True)
        ]
        lost_here = [p for p in pairs if p.lost_where_ignore_holds]
        worse = sorted((p for p in pairs if p.worse), key=lambda p: p.excess_m)
        median = f"{worse[len(worse) // 2].excess_m * 1e3:.2f}" if worse else "-"
        lines.append(
            f"| {family} | {runs} | {sum(p.verdict.ignore_lost for p in pairs)} "
            f"| {sum(p.verdict.estimate_lost for p in pairs)} | {len(lost_here)} "
            f"| {len(worse)} | {median} |"
        )
        notes += [f"- {family}, lost where ignoring holds: {p.describe()}" for p in lost_here]
        notes += [f"- {family}, the worst excess: {p.describe()}" for p in worse[-2:]]
    return "\n".join(lines + [""] + notes + ["", "[Back to the physics check](physics.md)"]) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=200, help="draws per family")
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--imu", action="store_true", help="give every robot an IMU")
    parser.add_argument("--out", type=Path, help="write the table here as markdown")
    args = parser.parse_args(argv)
    text = report(run_all(args.runs, args.processes, args.imu), args.runs, args.imu)
    print(text)
    if args.out is not None:
        args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
