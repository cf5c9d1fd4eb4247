"""An append-only table of float columns: the newest rows in memory at 8 bytes per value
(``array('d')``, no Python object per row), older ones in blocks in an anonymous temporary
file, so that a long flight's per-step record keeps the ground station's memory flat."""

from __future__ import annotations

import math
import tempfile
from array import array
from collections.abc import Iterable, Mapping
from typing import IO

import numpy as np

SPILL_ROWS = 4096
"""Rows kept in memory; each time this many are held they go to the file as one block."""


class Columns:
    """Named float64 columns of equal length; a missing or None value is stored as NaN.
    At most ``spill_rows`` rows stay in memory; the others are in a temporary file (deleted
    when the table is)."""

    def __init__(self, names: Iterable[str], spill_rows: int = SPILL_ROWS) -> None:
        self._data = {name: array("d") for name in names}
        if not self._data:
            raise ValueError("Columns needs at least one column name")
        if spill_rows < 1:
            raise ValueError(f"spill_rows must be >= 1, got {spill_rows}")
        self._length = 0
        self._spill_rows = spill_rows
        self._spilled = 0  # rows in the file, row-major float64
        self._file: IO[bytes] | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._data)

    def __len__(self) -> int:
        return self._length

    def append(self, row: Mapping[str, float | None]) -> None:
        """One row; keys outside the columns are an error, absent keys are NaN."""
        extra = set(row) - self._data.keys()
        if extra:
            raise ValueError(f"columns not in this table: {sorted(extra)}")
        for name, values in self._data.items():
            value = row.get(name)
            values.append(math.nan if value is None else float(value))
        self._length += 1
        if self._length - self._spilled >= self._spill_rows:
            self._spill()

    def _spill(self) -> None:
        """The rows in memory as one row-major block to the file."""
        if self._file is None:
            self._file = tempfile.TemporaryFile(prefix="gebridge-columns-")  # noqa: SIM115
        block = np.column_stack([np.frombuffer(v, dtype=np.float64) for v in self._data.values()])
        self._file.seek(0, 2)
        self._file.write(block.tobytes())
        self._file.flush()
        self._spilled = self._length
        for values in self._data.values():
            del values[:]

    def column(self, name: str) -> np.ndarray:
        """A copy of one column as a float64 array."""
        if name not in self._data:
            raise KeyError(f"no column {name!r}; have {', '.join(self._data)}")
        tail = np.array(self._data[name], dtype=np.float64)
        if self._file is None:
            return tail
        self._file.seek(0)
        block = np.fromfile(self._file, dtype=np.float64, count=self._spilled * len(self._data))
        index = list(self._data).index(name)
        return np.concatenate([block.reshape(self._spilled, len(self._data))[:, index], tail])

    def percentile(self, name: str, q: float) -> float:
        """The ``q`` percentile [0-100] of the column's finite values, NaN without any."""
        values = self.column(name)
        values = values[np.isfinite(values)]
        return float(np.percentile(values, q)) if values.size else math.nan

    @property
    def nbytes(self) -> int:
        """Bytes of values held in memory (at most ``spill_rows`` rows)."""
        return sum(v.itemsize * len(v) for v in self._data.values())
