"""What experiments report, apart from running them: console lines, Markdown tables and JSON
files of the rows of :mod:`mactrack.experiments`.

Every console line and table shows the error next to how often the commands sat at a limit
(``saturated_fraction``) and how hard the turn rate was changed (``rms_dw``): an error bought
with saturated, jerky commands is not the error of the same controller on a robot with room.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

Row = Mapping[str, Any]

#: The peers whose step time ``compare.md`` sets against MAC's.
NMPC_LABELS = ("nmpc", "nmpc-oracle")


def significant(value: float, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits: fixed notation, scientific below 1e-3."""
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    if abs(value) < 1e-3:
        return f"{value:.{digits - 1}e}"
    decimals = max(digits - 1 - math.floor(math.log10(abs(value))), 0)
    return f"{value:.{decimals}f}"


#: A run whose commands sit at a limit more often than this gets a warning line.
SATURATION_WARNING_FRACTION = 0.05


def parameter_text(parameters: Mapping[str, Any]) -> str:
    """``key=value`` pairs of the parameters a run varies, space separated."""
    return " ".join(f"{key}={_plain(value)}" for key, value in parameters.items())


def describe(row: Row) -> str:
    """``case controller key=value ...``: which run a row is."""
    parts = (row["case"], row["controller"], parameter_text(row.get("parameters", {})))
    return " ".join(part for part in parts if part)


def saturation_warning(row: Row) -> str | None:
    """One warning line when more than :data:`SATURATION_WARNING_FRACTION` of the run's
    commands sit at a limit (``saturated_fraction``), else None."""
    fraction = float(row["saturated_fraction"])
    if not fraction > SATURATION_WARNING_FRACTION:
        return None
    return (
        f"warning: {describe(row)}: {fraction * 100:.1f} % of its commands sit at a limit "
        f"(saturated_fraction {fraction:.3f} > {SATURATION_WARNING_FRACTION:g})"
    )


def _plain(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def console_line(row: Row) -> str:
    """One line of a run: case, controller, the parameters it varies, the settled error, the
    reference's lap time (when it has one), the saturation, ``rms_dw``, solver failures, the
    controller's step time and the run's time."""
    varied = parameter_text(row.get("parameters", {}))
    lap = row.get("lap_time")
    return (
        f"{row['case']:16s} {row['controller']:18s} {varied + '  ' if varied else ''}"
        f"rms_pos_settled {float(row['rms_pos_settled']) * 1e3:10.4f} mm"
        f"  max {float(row['max_pos_settled']) * 1e3:10.3f} mm"
        f"{'' if lap is None else f'  lap {float(lap):7.2f} s'}"
        f"  saturated {float(row['saturated_fraction']) * 100:5.1f} %"
        f"  rms_dw {float(row['rms_dw']):8.3g} rad/s^2"
        f"  failures {row['solver_failures']}"
        f"  step {row['step_time_us']['median']:6.2f} us"
        f"  run {float(row['wall_time_s']) * 1e3:7.1f} ms"
    )


def print_run(row: Row) -> None:
    """Prints the console line of a run on stdout and, when it saturates, its warning line on
    stderr."""
    print(console_line(row), flush=True)
    warning = saturation_warning(row)
    if warning is not None:
        print(warning, file=sys.stderr, flush=True)


def metrics_row(scenario: str, controller: str, metrics: Row) -> dict[str, Any]:
    """``{scenario, controller, <metrics>}``: a row of the ``metrics.json`` of ``reproduce``
    and ``simulate``."""
    return {"scenario": scenario, "controller": controller, **metrics}


def write_rows(path: Path, rows: Sequence[Row]) -> Path:
    """Writes ``rows`` as a JSON list; returns ``path``."""
    path.write_text(json.dumps(list(rows), indent=2) + "\n", encoding="utf-8")
    return path


@dataclass(frozen=True)
class Column:
    """A column of a Markdown table: its header, its alignment rule and its cell."""

    header: str
    cell: Callable[[Row], str]
    numeric: bool = True


def _mm(key: str) -> Callable[[Row], str]:
    return lambda row: significant(float(row[key]) * 1e3)


CASE = Column("case", lambda row: str(row["case"]), numeric=False)
CONTROLLER = Column("controller", lambda row: str(row["controller"]), numeric=False)
KNOWS_ETA = Column("knows eta?", lambda row: "yes" if row["knows_eta"] else "no", numeric=False)
RMS_SETTLED = Column("rms_pos_settled [mm]", _mm("rms_pos_settled"))
MAX_SETTLED = Column("max_pos_settled [mm]", _mm("max_pos_settled"))
MAX_POS = Column("max_pos [mm]", _mm("max_pos"))
SATURATED = Column(
    "saturated [%]", lambda row: significant(float(row["saturated_fraction"]) * 100, 2)
)
RMS_DW = Column("rms_dw [rad/s^2]", lambda row: significant(float(row["rms_dw"])))
FAILURES = Column("solver failures", lambda row: str(row["solver_failures"]))
STEP_TIME = Column(
    "step time median [us]", lambda row: significant(float(row["step_time_us"]["median"]))
)
#: The columns every table shows after its own: the error, saturation, smoothness, failures.
ERROR_COLUMNS = (RMS_SETTLED, MAX_SETTLED, SATURATED, RMS_DW, FAILURES)


def parameter_column(key: str) -> Column:
    """The column of the varied parameter ``key``."""
    return Column(key, lambda row: _plain(row["parameters"].get(key, "-")))


def markdown_table(rows: Sequence[Row], columns: Sequence[Column]) -> str:
    """A Markdown table of ``rows`` (numbers right-aligned), without a trailing newline."""
    lines = [
        "| " + " | ".join(column.header for column in columns) + " |",
        "|" + "|".join("---:" if column.numeric else "---" for column in columns) + "|",
    ]
    lines += ["| " + " | ".join(column.cell(row) for column in columns) + " |" for row in rows]
    return "\n".join(lines)


def step_time_ratios(rows: Sequence[Row]) -> dict[str, list[float]]:
    """For each NMPC label: its median step time over MAC's, per case that has both."""
    median = {(r["case"], r["controller"]): r["step_time_us"]["median"] for r in rows}
    ratios: dict[str, list[float]] = {}
    for label in NMPC_LABELS:
        values = [
            median[case, label] / median[case, "mac"]
            for case, name in median
            if name == "mac" and (case, label) in median and median[case, "mac"] > 0
        ]
        if values:
            ratios[label] = values
    return ratios


def compare_report(rows: Sequence[Row]) -> str:
    """``compare.md``: a row per run, then the step time of NMPC over that of MAC."""
    columns = (CASE, CONTROLLER, KNOWS_ETA, *ERROR_COLUMNS, STEP_TIME)
    lines = [markdown_table(rows, columns)]
    ratios = step_time_ratios(rows)
    if ratios:
        lines += ["", "Step time of NMPC over that of `mac`, medians measured in this run:", ""]
        for label, values in ratios.items():
            lines.append(
                f"- {label}: {significant(statistics.median(values))}x (median over "
                f"{len(values)} cases; range {significant(min(values))}x to "
                f"{significant(max(values))}x)"
            )
    return "\n".join(lines) + "\n"


def sweep_report(rows: Sequence[Row]) -> str:
    """``sweep.md``: a section per experiment (a sweep or the grid), a row per run with the
    parameters it varies."""
    sections = []
    for experiment in dict.fromkeys(row["experiment"] for row in rows):
        chosen = [row for row in rows if row["experiment"] == experiment]
        keys = list(dict.fromkeys(key for row in chosen for key in row["parameters"]))
        columns = (CASE, CONTROLLER, *map(parameter_column, keys), *ERROR_COLUMNS)
        sections.append(f"## {experiment}\n\n{markdown_table(chosen, columns)}")
    return "\n\n".join(sections) + "\n"
