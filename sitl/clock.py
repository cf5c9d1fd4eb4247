"""Pacing of simulation time against the wall clock.

Simulation time itself is the vehicle's step count times its physics step; a clock only says
when (wall time, ``time.monotonic()``) a simulation instant is due. Real time runs at
``speed_factor`` x wall time; lock-step never waits (the caller advances time explicitly, or
as fast as the CPU allows), which makes runs deterministic for a given input sequence.
"""

from __future__ import annotations

import math
import time
from typing import Any, Protocol

MAX_LAG_S = 0.25
"""A real-time clock further behind than this (wall seconds) re-anchors instead of bursting."""


class Clock(Protocol):
    realtime: bool

    def start(self, sim_t_s: float) -> None: ...

    def deadline(self, sim_t_s: float) -> float:
        """Wall time (monotonic s) at which ``sim_t_s`` is due; -inf = now."""
        ...

    def behind(self, sim_t_s: float) -> bool:
        """True when the simulation is late for ``sim_t_s`` (nothing to wait for)."""
        ...


class RealTimeClock:
    """Simulation time = ``speed_factor`` x wall time since :meth:`start`."""

    realtime = True

    def __init__(self, speed_factor: float = 1.0) -> None:
        if not 0.0 < speed_factor <= 1000.0 or not math.isfinite(speed_factor):
            raise ValueError(f"speed factor must be in (0, 1000], got {speed_factor}")
        self.speed_factor = speed_factor
        self._wall0 = time.monotonic()
        self._sim0 = 0.0
        self.reanchors = 0

    def start(self, sim_t_s: float) -> None:
        self._wall0, self._sim0 = time.monotonic(), sim_t_s

    def deadline(self, sim_t_s: float) -> float:
        return self._wall0 + (sim_t_s - self._sim0) / self.speed_factor

    def behind(self, sim_t_s: float) -> bool:
        now = time.monotonic()
        late = now - self.deadline(sim_t_s)
        if late > MAX_LAG_S:  # overloaded: give up the lost time rather than burst to catch up
            self.reanchors += 1
            self._wall0, self._sim0 = now, sim_t_s
            return False
        return late >= 0.0


class LockstepClock:
    """Never waits: simulation time moves only when the caller steps it."""

    realtime = False

    def start(self, sim_t_s: float) -> None:
        """Nothing to anchor."""

    def deadline(self, sim_t_s: float) -> float:
        return -math.inf

    def behind(self, sim_t_s: float) -> bool:
        return True


def make_clock(settings: Any) -> Clock:
    """The clock ``settings.clock`` names."""
    c = settings.clock
    return RealTimeClock(c.speed_factor) if c.mode == "realtime" else LockstepClock()
