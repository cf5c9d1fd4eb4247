"""The vehicle's clock as seen from the ground station.

Frames and telemetry carry vehicle timestamps (simulation time for the SITL). Watchdogs need
"now" in the same clock even when nothing arrives, so the clock extrapolates the newest
timestamp with the wall clock times the rate at which vehicle time runs (the SITL speed
factor; 1 for a real vehicle).
"""

from __future__ import annotations

import time


class VehicleClock:
    """Vehicle time [s] now, from observed vehicle timestamps and the monotonic wall clock."""

    def __init__(self, rate: float = 1.0) -> None:
        if rate <= 0.0:
            raise ValueError("vehicle clock rate must be > 0")
        self.rate = rate
        self._vehicle_s: float | None = None
        self._wall_s = 0.0
        self._last_now_s = 0.0
        self._ceiling_s: float | None = None

    def observe(self, vehicle_time_s: float | None) -> None:
        """Take a vehicle timestamp that just arrived (older ones than the newest are ignored)."""
        if vehicle_time_s is None:
            return
        if self._vehicle_s is None or vehicle_time_s > self._vehicle_s:
            self._vehicle_s, self._wall_s = vehicle_time_s, time.monotonic()
        if self._ceiling_s is not None and vehicle_time_s > self._ceiling_s:
            self._ceiling_s = None  # the vehicle went past it: it is no longer waiting

    def limit(self, vehicle_time_s: float | None) -> None:
        """The vehicle's time cannot pass ``vehicle_time_s`` (a paced simulation waits for the
        ground station there: ``gcs.app.frame_ack``); None: no limit. A timestamp past the
        limit lifts it (the simulation stopped waiting)."""
        self._ceiling_s = vehicle_time_s

    def now(self) -> float:
        """Estimated vehicle time now (never decreasing, never past the limit); 0 before the
        first timestamp."""
        if self._vehicle_s is None:
            return 0.0
        estimate = self._vehicle_s + (time.monotonic() - self._wall_s) * self.rate
        if self._ceiling_s is not None:
            estimate = min(estimate, max(self._ceiling_s, self._vehicle_s))
        self._last_now_s = max(self._last_now_s, estimate)
        return self._last_now_s
