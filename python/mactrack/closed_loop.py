"""The built-in closed loop in the Rust core: the kinematic plant of :mod:`mactrack.plant`,
the sensors, the MAC controller and the metrics in one Rust loop (``rust/closed_loop.rs``).

A configuration becomes a run by :func:`run_spec`: the controller's settings (the keywords of
:class:`~mactrack.MacController`) and the plant's description, the reference sampled here in
Python at ``k T`` for ``k = 0 .. N + sigma`` (any path the package draws) and the skid profile
as its terms (a ``csv`` term as its table). :func:`simulate_rust` runs one with its time
series (what :func:`mactrack.simulate` does for the MAC controller on the built-in plant);
:func:`simulate_batch` runs many on all cores with the GIL released.

The Rust loop is the Python loop of :func:`mactrack.sim.run_closed_loop` on
:class:`~mactrack.plant.Plant` step for step, in the same floating-point order and with the same
sensor noise (:func:`mactrack.sim.sensor_noise`), so the two agree to rounding
(tests/test_closed_loop.py holds them to 1e-12; the Rust loop takes the skid's sines at the RK4
stages by angle addition, an ulp of their argument from NumPy's). The Python loop
stays for robots written in Python (:class:`~mactrack.sim.SimulatedRobot`) and for the peers'
controllers.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mactrack._core import closed_loop, closed_loop_batch
from mactrack.config import Config
from mactrack.controller import controller_arguments
from mactrack.errors import ConfigError
from mactrack.metrics import METRIC_KEYS, Metrics
from mactrack.paths import path_from_config
from mactrack.skid import SkidProfile, skid_from_config

#: A run as the Rust core takes it: the controller's settings and the plant's description.
RunArguments = tuple[dict[str, Any], dict[str, Any]]


def skid_terms(profile: SkidProfile) -> list[tuple[str, list[float], list[float]]]:
    """The terms of a skid profile as the Rust loop reads them: ``(kind, numbers, numbers)``."""
    terms: list[tuple[str, list[float], list[float]]] = []
    for i, term in enumerate(profile.terms):
        if term.kind == "constant":
            terms.append(("constant", [term.value], []))
        elif term.kind == "sine":
            terms.append(("sine", [term.amplitude, term.omega, term.phase], []))
        elif term.kind == "steps":
            terms.append(("steps", list(term.times), list(term.values)))
        else:
            times, values = profile._tables[i]
            terms.append(("table", times.tolist(), values.tolist()))
    return terms


def run_spec(config: Config) -> RunArguments:
    """The controller settings and plant description of ``config`` for the Rust loop; the
    sensors' noise is drawn here, by :func:`mactrack.sim.sensor_noise` as for every loop."""
    from mactrack.sim import sensor_noise

    if config.sensors is not None and config.sensors.imu is not None:
        raise ConfigError(
            "sensors.imu: the Rust closed loop simulates no IMU; expected a configuration "
            "without [sensors.imu] (mactrack.simulate runs one in the Python loop)"
        )
    settings = controller_arguments(config)
    steps, period = config.steps, config.controller.T
    sigma = config.controller.delay_steps + 1
    times = np.arange(steps + sigma + 1) * period
    reference = np.ascontiguousarray(path_from_config(config).pose(times), dtype=float)
    sensors = config.sensors
    spec: dict[str, Any] = {
        "steps": steps,
        "start": [*config.sim.start, math.radians(config.sim.start_heading_deg)],
        "reference": reference,
        "skid": skid_terms(skid_from_config(config)),
        "substeps": config.plant.substeps,
        "delay_steps": config.plant.delay_steps,
        "wheel_time_constant": config.plant.wheel_time_constant,
        "full_speed": config.skid.full_speed,
        "sensors": None,
        # the noise every simulator of the package sees (mactrack.sim.sensor_noise)
        "noise": None if sensors is None else sensor_noise(config, steps + 1),
        "settle_time": config.metrics.settle_time,
    }
    spec["configured_metrics"] = configured_metrics(config)
    return settings, spec


def configured_metrics(config: Config) -> Metrics:
    """The metrics a run's configuration fixes rather than its time series (the reference's
    ``lap_time`` where the metrics report it), added to what the Rust loop measures."""
    if "lap_time" not in METRIC_KEYS:
        return {}
    return {"lap_time": getattr(path_from_config(config), "lap_time", None)}


def simulate_rust(config: Config, label: str = "mac") -> Any:
    """One run of ``config`` in the Rust loop, as a :class:`~mactrack.sim.SimResult`."""
    from mactrack.sim import SimResult, run_metrics

    started = time.perf_counter()
    settings, spec = run_spec(config)
    out = closed_loop(settings, spec, record=True, timed=True)
    steps = config.steps
    result = SimResult(
        label=label,
        config=config,
        t=np.arange(steps + 1, dtype=float) * config.controller.T,
        state=out["state"],
        measured=out["measured"],
        reference=spec["reference"][: steps + 1],
        eta=out["eta"],
        control=out["control"],
        applied=out["applied"],
        eta_used=out["eta_used"],
        status=np.array(out["status"], dtype=str),
        step_time_us=out["step_time_us"],
        eta_rate_used=out["eta_rate_used"],
        solve_iterations=out["solve_iterations"],
        solve_residual=out["solve_residual"],
        odometry=out["odometry"],
    )
    result.metrics = run_metrics(result)
    result.wall_time_s = time.perf_counter() - started
    return result


def simulate_batch(
    configs: Sequence[Config],
    threads: int | None = None,
    series: bool = False,
    timed: bool = False,
) -> list[dict[str, Any]]:
    """Runs every configuration in the Rust loop on ``threads`` threads (None: all cores),
    the GIL released. Returns one dict per run, in order: ``metrics`` (the keys of
    :data:`mactrack.metrics.METRIC_KEYS`; ``step_time_us`` None unless ``timed``, so that
    the numbers do not depend on the machine) and ``error`` (None, or why the run stopped,
    its metrics then None); with ``series`` the time series too (``state``, ``control``, ...,
    as :class:`~mactrack.sim.SimResult` names them)."""
    return run_batch([run_spec(config) for config in configs], threads, series, timed)


def run_batch(
    runs: Sequence[RunArguments],
    threads: int | None = None,
    series: bool = False,
    timed: bool = False,
) -> list[dict[str, Any]]:
    """:func:`simulate_batch` on runs already described by :func:`run_spec`."""
    if threads is not None and (isinstance(threads, bool) or threads < 1):
        raise ValueError(f"threads = {threads!r}: expected an integer >= 1, or None for all cores")
    results: list[dict[str, Any]] = closed_loop_batch(list(runs), threads, series, timed)
    for (_, spec), result in zip(runs, results, strict=True):
        if result["metrics"] is not None:
            result["metrics"].update(spec.get("configured_metrics", {}))
    return results


def batch_metrics(results: Sequence[dict[str, Any]]) -> list[Metrics | None]:
    """The metrics of each run of a batch (None where it stopped with an error)."""
    return [r["metrics"] for r in results]
