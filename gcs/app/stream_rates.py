"""Stream rates verified against the requests, not assumed.

A router or a second ground station on the link can lower what the flight asked for (MAVProxy's
default ``--streamrate 4`` sends REQUEST_DATA_STREAM every 15 s; ArduPilot obeys it). Rates are
measured in vehicle time, from the messages' own timestamps where they carry one (a loaded
ground station or a SITL running behind real time does not look like a lowered stream), and
compared with the request: preflight refuses or warns below ``min_stream_rate_fraction``
(``gcs/app/preflight.py``), and in flight :class:`StreamWatch` asks again for a stream that
fell below it and records every change for the report.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from typing import Any

from gcs.link.api import CommandError, Vehicle
from gcs.link.modes import Autopilot

MIN_EXPECTED_MESSAGES = 4
"""A stream is judged only when its request means at least this many messages in the window
(HOME_POSITION at 0.5 Hz over 2 s is 1 +- 1 message: no evidence either way)."""
WATCH_MIN_EXPECTED_MESSAGES = 10
"""The watch judges only streams of 10+ messages per window (5 Hz over 2 s: the control
loop's), so that a loaded machine's stall does not look like a router."""
LOW_WINDOWS = 2
"""Consecutive windows a stream must be low before the watch calls it lowered."""


def vehicle_time_s(msg: Any) -> float | None:
    """The vehicle timestamp [s] a message carries (time_boot_ms or time_usec), or None."""
    ms = getattr(msg, "time_boot_ms", None)
    if ms is not None:
        return float(ms) * 1e-3
    us = getattr(msg, "time_usec", None)
    return None if us is None else float(us) * 1e-6


class RateMeter:
    """Counts the messages of ``names`` on the vehicle's bus between :meth:`start` and
    :meth:`stop`, keeping their vehicle timestamps."""

    def __init__(self, vehicle: Vehicle, names: Iterable[str]) -> None:
        self._bus = vehicle.raw
        self._names = list(names)
        self._counts: dict[str, int] = defaultdict(int)
        self._stamps: dict[str, list[float]] = defaultdict(list)

    def _count(self, msg: Any) -> None:
        name = msg.get_type()
        self._counts[name] += 1
        t = vehicle_time_s(msg)
        if t is not None:
            self._stamps[name].append(t)

    def start(self) -> None:
        self._counts.clear()
        self._stamps.clear()
        for name in self._names:
            self._bus.add_listener(name, self._count)

    def stop(self) -> None:
        for name in self._names:
            self._bus.remove_listener(name, self._count)

    def rates(self, window_s: float) -> dict[str, float]:
        """Messages per vehicle second of each stream. A stream with 3+ increasing timestamps:
        (n - 1) / its own span; the others: count / the widest timestamped span seen (vehicle
        time that passed), or ``window_s`` when nothing carried a timestamp."""
        spans = {
            name: t[-1] - t[0]
            for name, t in self._stamps.items()
            if len(t) >= 3 and t[-1] > t[0] and all(b >= a for a, b in itertools.pairwise(t))
        }
        elapsed = max(spans.values(), default=window_s)
        out = {}
        for name in self._names:
            if name in spans:
                out[name] = (len(self._stamps[name]) - 1) / spans[name]
            else:
                out[name] = self._counts[name] / elapsed
        return out


@dataclass(frozen=True, slots=True)
class Shortfall:
    """A stream measured below the fraction of its request."""

    name: str
    got_hz: float
    asked_hz: float

    @property
    def fraction(self) -> float:
        return self.got_hz / self.asked_hz

    def text(self) -> str:
        return f"{self.name} {self.got_hz:.1f} of {self.asked_hz:g} Hz ({self.fraction:.0%})"


def granted(request_result: str) -> bool:
    """A request the vehicle took (ACCEPTED, or refused and sent as a REQUEST_DATA_STREAM):
    a stream it refused outright is unavailable, not lowered."""
    return request_result == "ACCEPTED" or request_result.endswith("REQUEST_DATA_STREAM")


def shortfalls(
    requested_hz: dict[str, float],
    obtained_hz: dict[str, float],
    min_fraction: float,
    window_s: float,
) -> list[Shortfall]:
    """The requested streams obtained below ``min_fraction`` of their rate (only those the
    window can judge, see :data:`MIN_EXPECTED_MESSAGES`)."""
    return [
        Shortfall(name, obtained_hz.get(name, 0.0), asked)
        for name, asked in requested_hz.items()
        if asked * window_s >= MIN_EXPECTED_MESSAGES
        and obtained_hz.get(name, 0.0) < min_fraction * asked
    ]


async def request_rate(vehicle: Vehicle, name: str, rate_hz: float) -> str:
    """Ask for ``name`` at ``rate_hz``: SET_MESSAGE_INTERVAL, on ArduPilot REQUEST_DATA_STREAM
    where that is refused. Returns the outcome (ACCEPTED, DENIED -> REQUEST_DATA_STREAM, ...)."""
    try:
        await vehicle.setup.set_message_interval(name, rate_hz)
        return "ACCEPTED"
    except CommandError as err:
        result = err.result or "NO ACK"
        if vehicle.autopilot is Autopilot.ARDUPILOT and vehicle.setup.request_data_stream(
            name, rate_hz
        ):
            result += " -> REQUEST_DATA_STREAM"
        return result


@dataclass(frozen=True, slots=True)
class StreamChange:
    """A stream found lowered in flight and asked for again: vehicle time [s], rates [Hz]."""

    t_s: float
    name: str
    got_hz: float
    asked_hz: float
    request: str


class StreamWatch:
    """Every ``period_s`` of vehicle time, the rates of ``requested_hz`` over the last period:
    a stream that once arrived at ``min_fraction`` of its request or more and now falls below
    it for :data:`LOW_WINDOWS` windows was lowered; it is asked for again and recorded in
    :attr:`changes` (and told through ``event``). A stream that never reached it is the
    preflight's business (a firmware starts some streams late, e.g. ArduPilot's
    LOCAL_POSITION_NED once its EKF has an origin)."""

    def __init__(
        self,
        vehicle: Vehicle,
        requested_hz: dict[str, float],
        min_fraction: float,
        period_s: float,
        wall: Callable[[float], float],
        now: Callable[[], float],
        event: Callable[..., None],
    ) -> None:
        self.vehicle = vehicle
        self.requested_hz = {
            n: hz for n, hz in requested_hz.items() if hz * period_s >= WATCH_MIN_EXPECTED_MESSAGES
        }
        self.min_fraction = min_fraction
        self.period_s = period_s
        self._wall = wall
        self._now = now
        self._event = event
        self.changes: list[StreamChange] = []
        self._seen_ok: set[str] = set()
        self._low_windows: dict[str, int] = {}

    async def run(self) -> None:
        meter = RateMeter(self.vehicle, self.requested_hz)
        while True:
            meter.start()
            try:
                await asyncio.sleep(self._wall(self.period_s))
            finally:
                meter.stop()
            rates = meter.rates(self.period_s)
            low = shortfalls(self.requested_hz, rates, self.min_fraction, self.period_s)
            low_names = {s.name for s in low}
            self._low_windows = {
                n: self._low_windows.get(n, 0) + 1 for n in low_names if n in self._seen_ok
            }
            lowered = [s for s in low if self._low_windows.get(s.name) == LOW_WINDOWS]
            self._seen_ok |= set(self.requested_hz) - low_names
            for low_stream in lowered:
                request = "NO ACK"
                with contextlib.suppress(CommandError):
                    request = await request_rate(self.vehicle, low_stream.name, low_stream.asked_hz)
                self.changes.append(
                    StreamChange(
                        self._now(),
                        low_stream.name,
                        low_stream.got_hz,
                        low_stream.asked_hz,
                        request,
                    )
                )
                self._event(
                    f"stream lowered: {low_stream.text()} (a router or another GCS?); "
                    f"asked again: {request}",
                    "WARN",
                )


def changes_as_dicts(changes: Iterable[StreamChange]) -> list[dict[str, Any]]:
    """The changes for summary.json."""
    return [{**asdict(c), "t_s": round(c.t_s, 2), "got_hz": round(c.got_hz, 2)} for c in changes]
