"""Shared pieces of the commands' reports: metric rows and one-line summaries."""

from __future__ import annotations

from typing import Any

from mactrack.sim import SimResult


def metrics_row(scenario: str, controller: str, result: SimResult) -> dict[str, Any]:
    """``{scenario, controller, <metrics>}``, the row format of metrics.json."""
    return {"scenario": scenario, "controller": controller, **result.metrics}


def format_row(scenario: str, controller: str, result: SimResult) -> str:
    """One progress line: the scenario, the controller and the headline metrics."""
    m = result.metrics
    step = m["step_time_us"]
    return (
        f"{scenario:16s} {controller:18s} "
        f"rms_pos_settled {float(m['rms_pos_settled']) * 1e3:10.4f} mm"
        f"  max {float(m['max_pos_settled']) * 1e3:10.3f} mm  failures {m['solver_failures']}"
        f"  step {step['median']:6.2f} us  run {result.wall_time_s * 1e3:6.1f} ms"
    )
