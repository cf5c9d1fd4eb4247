"""Frames a bridge answered per wall second, and the same as a multiple of real time."""

from __future__ import annotations

import time
from dataclasses import dataclass


@dataclass(slots=True)
class RateReport:
    """Frames answered per wall second and the same as a multiple of real time."""

    frames_per_s: float
    realtime_factor: float


class RateMeter:
    """Counts frames against the wall clock: since the last :meth:`rate` call and overall
    (from the first frame)."""

    def __init__(self) -> None:
        self._wall0 = time.monotonic()
        self._frames0 = 0
        self._first_wall_s: float | None = None

    def first_frame(self) -> None:
        """Mark the first frame's wall time (later calls do nothing)."""
        if self._first_wall_s is None:
            self._first_wall_s = time.monotonic()

    def rate(self, frames: int, frame_rate_hz: float) -> RateReport:
        """Frames per wall second since the last call (or start) and the real-time factor."""
        now = time.monotonic()
        wall = max(now - self._wall0, 1e-9)
        fps = (frames - self._frames0) / wall
        self._wall0, self._frames0 = now, frames
        return RateReport(fps, fps / frame_rate_hz if frame_rate_hz else 0.0)

    def overall(self, frames: int, frame_rate_hz: float) -> RateReport:
        """Frames per wall second from the first frame until now, and the real-time factor."""
        if self._first_wall_s is None:
            return RateReport(0.0, 0.0)
        fps = frames / max(time.monotonic() - self._first_wall_s, 1e-9)
        return RateReport(fps, fps / frame_rate_hz if frame_rate_hz else 0.0)
