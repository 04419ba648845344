"""Position-only against IMU-aided skid estimation (docs/imu.md): fig8-skid-noisy's sensors
(5 mm fix, 0.5 deg heading) on its own skid and on fast, mixed and stepping skids that are not
among the scenarios, with the IMU of ``[sensors.imu]`` with and without biases;
``rms_pos_settled`` [mm] as the mean over sensor seeds 1-5, with the skid ignored and told for
scale.

    python benches/imu_study.py
"""

from __future__ import annotations

import statistics
from typing import Any

from mactrack import scenario_config, simulate
from mactrack.config import Config

#: name -> the skid terms of the case, on fig8-skid-noisy's path
CASES: dict[str, list[dict[str, Any]] | None] = {
    "fig8-skid-noisy (0.03 + 0.05 sin 0.5 t)": None,
    "fast: 0.05 sin(1.3 t)": [{"kind": "sine", "amplitude": 0.05, "omega": 1.3, "phase": 0.0}],
    "fast: 0.07 sin(1.0 t + 0.4)": [
        {"kind": "sine", "amplitude": 0.07, "omega": 1.0, "phase": 0.4}
    ],
    "mixed: 0.02 + 0.03 sin(0.3 t) + 0.04 sin(1.3 t + 0.7)": [
        {"kind": "constant", "value": 0.02},
        {"kind": "sine", "amplitude": 0.03, "omega": 0.3, "phase": 0.0},
        {"kind": "sine", "amplitude": 0.04, "omega": 1.3, "phase": 0.7},
    ],
    "stepping: 0 -> 0.05 -> -0.03 -> 0.04 at 20, 40, 60 s": [
        {"kind": "steps", "times": [20.0, 40.0, 60.0], "values": [0.0, 0.05, -0.03, 0.04]}
    ],
}

#: the IMU of the issue's figures: MEMS-like noise of the window means
NOISE = {"accel_noise": 0.01, "gyro_noise": 0.002}
BIASES = {"accel_bias": [0.03, -0.02], "gyro_bias": 0.005}
WALKS = {"accel_bias_walk": 0.002, "gyro_bias_walk": 0.0002}

#: column -> (controller.skid, [sensors.imu] or None)
COLUMNS: dict[str, tuple[str, dict[str, Any] | None]] = {
    "ignore": ("ignore", None),
    "position only": ("estimate", None),
    "IMU, no biases": ("estimate", NOISE),
    "IMU, biases": ("estimate", {**NOISE, **BIASES}),
    "IMU, drifting biases": ("estimate", {**NOISE, **BIASES, **WALKS}),
    "told": ("known", None),
}

SEEDS = (1, 2, 3, 4, 5)


def case_config(
    terms: list[dict[str, Any]] | None, skid: str, imu: dict[str, Any] | None
) -> Config:
    """fig8-skid-noisy with the skid ``terms`` (None: its own), the skid mode and the IMU."""
    base = scenario_config("fig8-skid-noisy")
    changes: dict[str, Any] = {"controller": {"skid": skid}}
    if terms is not None:
        changes["skid"] = {"terms": terms}
    if imu is not None:
        changes["sensors"] = {"imu": imu}
    return base.with_changes(changes)


def mean_error_mm(config: Config) -> float:
    errors = []
    for seed in SEEDS:
        metrics = simulate(config.with_changes({"sensors": {"seed": seed}})).metrics
        if metrics["solver_failures"]:
            raise RuntimeError(f"{metrics['solver_failures']} solver failures")
        errors.append(metrics["rms_pos_settled"] * 1e3)
    return statistics.mean(errors)


def main() -> None:
    print("| skid (fig8-skid-noisy's path and sensors) | " + " | ".join(COLUMNS) + " |")
    print("|---|" + "---:|" * len(COLUMNS))
    for name, terms in CASES.items():
        cells = [
            f"{mean_error_mm(case_config(terms, skid, imu)):.2f}" for skid, imu in COLUMNS.values()
        ]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
