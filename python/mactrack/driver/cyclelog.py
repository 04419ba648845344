"""Per-cycle log of a run, one row per control cycle, flushed as it is written.

The format follows the file name: ``.csv`` gives CSV with a header row, anything else JSON
lines.  Every row is flushed to the operating system when written, so a crash of the process
loses at most the cycle that was running.  Missing values are empty cells (CSV) or null (JSON).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from types import TracebackType
from typing import Any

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
)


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
        """Close the file."""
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
