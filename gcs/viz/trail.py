"""A trajectory as a line whose recording cost grows linearly with the flight and whose memory
stays flat.

The line is cut into segments of at most ``segment_s`` seconds, each its own entity
(``<path>/<n>``). The open segment is re-logged (all its points) at most every ``period_s``;
a closed segment is never logged again, and the viewer's latest-at query keeps showing it at
every later time, so the whole path up to the time cursor is drawn without a time range.
Points closer than ``min_step_m`` to the previous one are skipped (a hover adds nothing).
"""

from __future__ import annotations

import numpy as np

from plugins.base import FloatArray

SEGMENT_S = 10.0
PERIOD_S = 0.5
MIN_STEP_M = 0.003


class Trail:
    """One trajectory's open segment. Times [s], positions world z up [m]."""

    def __init__(
        self,
        segment_s: float = SEGMENT_S,
        period_s: float = PERIOD_S,
        min_step_m: float = MIN_STEP_M,
    ) -> None:
        if not 0.0 < period_s <= segment_s:
            raise ValueError(f"need 0 < period_s <= segment_s, got {period_s}, {segment_s}")
        self.segment_s, self.period_s, self.min_step_m = segment_s, period_s, min_step_m
        self._index = 0
        self._points: list[FloatArray] = []
        self._started_s = 0.0
        self._logged_s = -np.inf
        self._dirty = False

    def add(self, t_s: float, pos_m: FloatArray) -> list[tuple[int, FloatArray]]:
        """Add a position; returns the segments due to be logged as (number, points (N, 3)):
        none most of the time, the open one every ``period_s``, and on a segment change the
        closed one's final points then the new one's."""
        p = np.asarray(pos_m, float).reshape(3)
        due: list[tuple[int, FloatArray]] = []
        if not np.all(np.isfinite(p)):
            return due
        if not self._points:
            self._started_s = t_s
        elif np.linalg.norm(p - self._points[-1]) < self.min_step_m:
            return due
        if self._points and t_s - self._started_s >= self.segment_s:
            if self._dirty:
                due.append((self._index, np.array(self._points)))
            self._index += 1
            self._points = self._points[-1:]  # the new segment joins the old one
            self._started_s = t_s
        self._points.append(p)
        self._dirty = True
        if len(self._points) >= 2 and t_s - self._logged_s >= self.period_s:
            self._logged_s, self._dirty = t_s, False
            due.append((self._index, np.array(self._points)))
        return due

    def flush(self) -> list[tuple[int, FloatArray]]:
        """The open segment if points came since it was last logged (at the end of a flight)."""
        if not self._dirty or len(self._points) < 2:
            return []
        self._dirty = False
        return [(self._index, np.array(self._points))]
