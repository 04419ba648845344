"""Per-cycle log of a run, one row per control cycle, flushed as it is written.

The format follows the file name: ``.csv`` gives CSV with a header row, anything else JSON
lines.  Every row is flushed to the operating system when written, so a crash of the process
loses at most the cycle that was running.  Missing values are empty cells (CSV) or null (JSON).
:func:`read_cycle_log` reads either back into typed rows.

A log is one sink of the loop's rows (:class:`CycleSink`); a ROS 2 bag and a live Foxglove
view are others (:class:`mactrack.bag.CycleTopics`).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from types import TracebackType
from typing import Any, Protocol

from mactrack.errors import ConfigError

#: Columns of a cycle row, in order.
CYCLE_FIELDS = (
    "k",
    "t_s",
    "lateness_s",
    "work_s",
    "event",
    "robot_time_s",
    "x_m",
    "y_m",
    "yaw_rad",
    "from_fix",
    "x_ref_m",
    "y_ref_m",
    "yaw_ref_rad",
    "v_m_s",
    "w_rad_s",
    "left_rad_s",
    "right_rad_s",
    "saturated",
    "ack",
    "v_odom_m_s",
    "w_odom_rad_s",
    "eta_m_s",
    "eta_rate_m_s2",
    "solve_status",
    "solve_iterations",
    "solve_residual",
    # the IMU's reply of the cycle (protocol 1.1; empty on a robot without one)
    "imu_window_s",
    "gyro_z_rad_s",
    "accel_x_m_s2",
    "accel_y_m_s2",
    "imu_samples",
)
#: Columns that are not floats, and what they are.
_TEXT_FIELDS = frozenset({"event", "solve_status"})
_INT_FIELDS = frozenset({"k", "ack", "solve_iterations", "imu_samples"})
_BOOL_FIELDS = frozenset({"from_fix", "saturated"})


class CycleSink(Protocol):
    """Where the loop's cycle rows go: a log file, a bag."""

    @property
    def path(self) -> Path | str:
        """The file, directory or address written."""

    def write(self, row: dict[str, Any]) -> None:
        """Append one cycle row (keys from :data:`CYCLE_FIELDS`)."""

    def close(self) -> None:
        """Finish the output; a second call does nothing."""


class CycleLog:
    """Writes cycle rows to ``path`` (CSV or JSON lines by suffix)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._file = self.path.open("w", newline="", encoding="utf-8")
        except OSError as error:
            raise ConfigError(
                f"log file {str(self.path)!r}: cannot write it ({error.strerror}); "
                "expected a writable file path"
            ) from None
        self._csv: csv.DictWriter[str] | None = None
        if self.path.suffix.lower() == ".csv":
            self._csv = csv.DictWriter(self._file, fieldnames=CYCLE_FIELDS)
            self._csv.writeheader()
            self._file.flush()

    def write(self, row: dict[str, Any]) -> None:
        """Append one cycle row (keys from :data:`CYCLE_FIELDS`) and flush it."""
        if self._csv is not None:
            self._csv.writerow({key: "" if value is None else value for key, value in row.items()})
        else:
            self._file.write(json.dumps(row) + "\n")
        self._file.flush()

    def close(self) -> None:
        """Close the file; a second call does nothing."""
        self._file.close()

    def __enter__(self) -> CycleLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()


def read_cycle_log(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a log :class:`CycleLog` wrote (CSV or JSON lines by suffix), with the
    types it wrote: ``None`` where a value is missing. A row that cannot be read is a
    :class:`~mactrack.errors.ConfigError` naming the file and the line."""
    path = Path(path)
    with path.open(encoding="utf-8", newline="") as file:
        if path.suffix.lower() == ".csv":
            return [
                _typed_row(path, number + 2, row) for number, row in enumerate(csv.DictReader(file))
            ]
        rows = []
        for number, line in enumerate(file, start=1):
            if line.strip():
                try:
                    rows.append(_typed_row(path, number, json.loads(line)))
                except json.JSONDecodeError as error:
                    raise ConfigError(
                        f"log file {str(path)!r}, line {number}: not JSON ({error.msg}); "
                        "expected one cycle row per line"
                    ) from None
        return rows


def _typed_row(path: Path, line: int, raw: Any) -> dict[str, Any]:
    """A row with every key of :data:`CYCLE_FIELDS`, typed from CSV text or JSON values."""
    if not isinstance(raw, dict) or "k" not in raw:
        raise ConfigError(
            f"log file {str(path)!r}, line {line}: got {raw!r}; expected a cycle row of "
            "mactrack run (with k, t_s, x_m, ...)"
        )
    row = {}
    for key in CYCLE_FIELDS:
        value = raw.get(key)
        if value is None or value == "" or key in _TEXT_FIELDS:
            row[key] = None if value == "" else value
            continue
        try:
            if key in _BOOL_FIELDS:
                row[key] = value if isinstance(value, bool) else value == "True"
            elif key in _INT_FIELDS:
                row[key] = int(value)
            else:
                row[key] = float(value)
        except (TypeError, ValueError):
            raise ConfigError(
                f"log file {str(path)!r}, line {line}: {key} = {value!r}; expected a number"
            ) from None
    return row
