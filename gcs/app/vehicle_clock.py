"""The vehicle's clock as seen from the ground station.

Frames and telemetry carry vehicle timestamps (simulation time for the SITL). Watchdogs need
"now" in the same clock even when nothing arrives, so the clock extrapolates the newest
timestamp with the wall clock times the rate at which vehicle time runs (the SITL speed
factor; 1 for a real vehicle). It extrapolates from when the timestamp *arrived* (the link's
kernel arrival stamp, ``gcs.link.receive_stamp``), not from when the ground station read it: a
loaded ground station reads its socket late, and a clock started at the read would lag the
vehicle by that backlog, hiding from the watchdogs how old the data they judge is.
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

    def observe(self, vehicle_time_s: float | None, received_s: float | None = None) -> None:
        """Take a vehicle timestamp that arrived at ``received_s`` [s, ``time.monotonic``;
        None: now] (older ones than the newest are ignored)."""
        if vehicle_time_s is None:
            return
        if self._vehicle_s is None or vehicle_time_s > self._vehicle_s:
            wall = time.monotonic() if received_s is None else received_s
            self._vehicle_s, self._wall_s = vehicle_time_s, wall
        if self._ceiling_s is not None and vehicle_time_s > self._ceiling_s:
            self._ceiling_s = None  # the vehicle went past it: it is no longer waiting

    def limit(self, vehicle_time_s: float | None) -> None:
        """The vehicle's time cannot pass ``vehicle_time_s`` (a paced simulation waits for the
        ground station there: ``gcs.app.frame_ack``); None: no limit. A timestamp past the
        limit lifts it (the simulation stopped waiting)."""
        self._ceiling_s = vehicle_time_s

    def at(self, wall_s: float) -> float:
        """Estimated vehicle time [s] at the monotonic wall time ``wall_s`` (e.g. when a sample
        arrived; never past the limit); 0 before the first timestamp."""
        if self._vehicle_s is None:
            return 0.0
        estimate = self._vehicle_s + (wall_s - self._wall_s) * self.rate
        if self._ceiling_s is not None:
            estimate = min(estimate, max(self._ceiling_s, self._vehicle_s))
        return estimate

    def now(self) -> float:
        """Estimated vehicle time now (never decreasing, never past the limit); 0 before the
        first timestamp."""
        self._last_now_s = max(self._last_now_s, self.at(time.monotonic()))
        return self._last_now_s
