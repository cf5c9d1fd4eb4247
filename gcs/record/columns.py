"""An append-only table of float columns kept in memory at 8 bytes per value (``array('d')``),
so that a long flight's per-step record costs no Python object per row."""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable, Mapping

import numpy as np


class Columns:
    """Named float64 columns of equal length; a missing or None value is stored as NaN."""

    def __init__(self, names: Iterable[str]) -> None:
        self._data = {name: array("d") for name in names}
        if not self._data:
            raise ValueError("Columns needs at least one column name")
        self._length = 0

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

    def column(self, name: str) -> np.ndarray:
        """A copy of one column as a float64 array."""
        if name not in self._data:
            raise KeyError(f"no column {name!r}; have {', '.join(self._data)}")
        return np.array(self._data[name], dtype=np.float64)

    @property
    def nbytes(self) -> int:
        """Bytes held by the values."""
        return sum(v.itemsize * len(v) for v in self._data.values())
