"""Append-only flight-log CSV writer (contract columns). Line-buffered so that a killed process
leaves every row it wrote readable."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import TracebackType

from core.flightlog.contract import FLIGHT_LOG_COLUMNS


class FlightLogWriter:
    """Writes rows of the flight-log contract; missing values are written empty, NaN as empty."""

    def __init__(
        self, path: str | Path, columns: Iterable[str] = tuple(FLIGHT_LOG_COLUMNS)
    ) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        unknown = [c for c in self.columns if c not in FLIGHT_LOG_COLUMNS]
        if unknown:
            raise ValueError(f"not flight-log contract columns: {unknown}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("w", newline="", buffering=1, encoding="utf-8")
        self._csv = csv.writer(self._file, lineterminator="\n")
        self._csv.writerow(self.columns)
        self.rows = 0

    def write(self, row: Mapping[str, float | int | bool | None]) -> None:
        """Append one sample; keys outside ``columns`` are an error, absent keys are left empty."""
        extra = set(row) - set(self.columns)
        if extra:
            raise ValueError(f"columns not in this log: {sorted(extra)}")
        self._csv.writerow([_cell(row.get(c)) for c in self.columns])
        self.rows += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> FlightLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _cell(value: float | int | bool | None) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)
