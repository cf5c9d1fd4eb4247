"""The vehicle's clock as seen from the ground station.

Frames and telemetry carry vehicle timestamps (simulation time for the SITL). Watchdogs need
"now" in the same clock even when nothing arrives, so the clock extrapolates the newest
timestamp with the wall clock times the rate at which vehicle time runs (the built-in SITL's
speed factor; for firmware and real vehicles the rate observed in the timestamps, so that
waits of vehicle time last as long in vehicle time at any pace). It extrapolates from when
the timestamp *arrived* (the link's kernel arrival stamp, ``gcs.link.receive_stamp``), not
from when the ground station read it: a loaded ground station reads its socket late, and a
clock started at the read would lag the vehicle by that backlog, hiding from the watchdogs
how old the data they judge is.
"""

from __future__ import annotations

import time
from collections import deque

RATE_WINDOW_S = 3.0
"""An observed rate is measured over the timestamps of about this much wall time."""
RATE_BOUNDS = (0.2, 20.0)
"""An observed rate is held within these bounds (a vehicle whose time stops is caught by the
watchdogs, not by a clock that would then turn every wait into forever)."""


class VehicleClock:
    """Vehicle time [s] now, from observed vehicle timestamps and the monotonic wall clock.

    ``rate``: vehicle seconds per wall second, when known (the built-in SITL's speed factor);
    None: observed from the timestamps (a firmware's own pace: ArduCopter's ``--speedup`` or
    PX4's lock-step, below the request on a busy machine), 1 until measured."""

    def __init__(self, rate: float | None = 1.0) -> None:
        if rate is not None and rate <= 0.0:
            raise ValueError("vehicle clock rate must be > 0")
        self._rate = rate
        self._observed = 1.0
        self._track: deque[tuple[float, float]] = deque()  # (wall, vehicle) of the window
        self._vehicle_s: float | None = None
        self._wall_s = 0.0
        self._last_now_s = 0.0
        self._ceiling_s: float | None = None

    @property
    def rate(self) -> float:
        """Vehicle seconds per wall second: the known rate, else the observed one."""
        return self._observed if self._rate is None else self._rate

    def _track_rate(self, vehicle_s: float, wall_s: float) -> None:
        track = self._track
        if track and wall_s - track[-1][0] < 0.1:
            return  # one point per 0.1 s of wall time is plenty
        track.append((wall_s, vehicle_s))
        while len(track) > 2 and wall_s - track[1][0] >= RATE_WINDOW_S:
            track.popleft()
        w0, v0 = track[0]
        if wall_s - w0 >= 0.5 * RATE_WINDOW_S:
            lo, hi = RATE_BOUNDS
            self._observed = min(max((vehicle_s - v0) / (wall_s - w0), lo), hi)

    def observe(self, vehicle_time_s: float | None, received_s: float | None = None) -> None:
        """Take a vehicle timestamp that arrived at ``received_s`` [s, ``time.monotonic``;
        None: now] (older ones than the newest are ignored)."""
        if vehicle_time_s is None:
            return
        if self._vehicle_s is None or vehicle_time_s > self._vehicle_s:
            wall = time.monotonic() if received_s is None else received_s
            self._vehicle_s, self._wall_s = vehicle_time_s, wall
            if self._rate is None:
                self._track_rate(vehicle_time_s, wall)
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
