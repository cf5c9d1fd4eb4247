"""What the chaos proxy does to the traffic: loss, bursts, duplicates, reordering, delay with
jitter, corruption and blackout windows, and the parsing of their command-line forms.

All durations are *simulation* seconds: the proxy divides them by ``time_scale`` (the SITL's
speed factor, simulation seconds per wall second), so a 200 ms delay stays 200 ms of vehicle
time whatever the speed factor. Blackout windows are timed from the proxy's start.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

_NUMBER = r"(\d+(?:\.\d*)?|\.\d+)"
_UNIT_S = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
_DURATION = re.compile(rf"^\s*{_NUMBER}\s*(s|ms|us)?\s*$")
_DELAY = re.compile(
    rf"^\s*{_NUMBER}\s*(s|ms|us)?\s*(?:(?:±|\+-|\+/-)\s*{_NUMBER}\s*(s|ms|us)?)?\s*$"
)


class ChaosSpecError(ValueError):
    """A chaos option that cannot be used; the message names the option and the bad value."""


@dataclass(frozen=True, slots=True)
class Window:
    """A time window [start_s, start_s + duration_s) in simulation seconds."""

    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_s) and self.start_s >= 0.0):
            raise ChaosSpecError(f"window start must be a finite time >= 0, got {self.start_s}")
        if not self.duration_s > 0.0:
            raise ChaosSpecError(f"window duration must be > 0, got {self.duration_s}")

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def contains(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


def in_any(windows: tuple[Window, ...], t_s: float) -> bool:
    return any(w.contains(t_s) for w in windows)


@dataclass(frozen=True, slots=True)
class ChaosSpec:
    """Impairments applied independently to each direction (probabilities per datagram).

    drop: random loss; burst_rate_hz / burst_s: loss bursts starting at random (Poisson, this
    many per simulated second) and lasting burst_s on average (exponential), everything
    lost inside, timed by their own random stream; dup: a second
    copy; reorder: the datagram is held ``reorder_s`` longer so later ones overtake it;
    delay_s +- jitter_s: uniform latency, order preserved (a FIFO link with variable delay);
    corrupt: one byte flipped; blackouts: nothing passes either way inside the windows.
    exempt_ids: MAVLink message ids (of a datagram's first frame) that only blackouts affect,
    as if they travelled on a link of their own (e.g. the image stream on a video link).
    max_in_flight: datagrams waiting for their delivery time; beyond it they are dropped.
    """

    drop: float = 0.0
    burst_rate_hz: float = 0.0
    burst_s: float = 0.2
    dup: float = 0.0
    reorder: float = 0.0
    reorder_s: float = 0.03
    delay_s: float = 0.0
    jitter_s: float = 0.0
    corrupt: float = 0.0
    blackouts: tuple[Window, ...] = field(default_factory=tuple)
    exempt_ids: frozenset[int] = frozenset()
    time_scale: float = 1.0
    max_in_flight: int = 4096

    def __post_init__(self) -> None:
        for name in ("drop", "dup", "reorder", "corrupt"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ChaosSpecError(f"--{name.replace('_', '-')} must be in [0, 1], got {value}")
        for name in ("reorder_s", "delay_s", "jitter_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 60.0):
                raise ChaosSpecError(f"{name} must be in [0, 60] s, got {value}")
        if not 0.0 <= self.burst_rate_hz <= 100.0:
            raise ChaosSpecError(f"burst rate must be in [0, 100] /s, got {self.burst_rate_hz}")
        if not 0.0 < self.burst_s <= 60.0:
            raise ChaosSpecError(f"burst duration must be in (0, 60] s, got {self.burst_s}")
        if not (math.isfinite(self.time_scale) and self.time_scale > 0.0):
            raise ChaosSpecError(f"time_scale must be > 0, got {self.time_scale}")
        if self.max_in_flight < 1:
            raise ChaosSpecError(f"max_in_flight must be >= 1, got {self.max_in_flight}")

    @property
    def clean(self) -> bool:
        """True when the proxy passes everything unchanged."""
        rates = (self.drop, self.burst_rate_hz, self.dup, self.reorder, self.corrupt)
        return not any(rates) and not (self.delay_s or self.jitter_s or self.blackouts)


def parse_duration(text: str, option: str = "duration") -> float:
    """``"2s"``, ``"500ms"``, ``"1.5"`` (seconds) -> seconds."""
    m = _DURATION.match(text)
    if m is None:
        raise ChaosSpecError(f"--{option}: {text!r} is not a duration such as 2s, 500ms or 1.5")
    return float(m.group(1)) * _UNIT_S[m.group(2) or "s"]


def parse_delay(text: str) -> tuple[float, float]:
    """``"20ms±10"`` (also ``20ms+-10ms``, ``0.02``) -> (delay_s, jitter_s); the jitter takes
    the delay's unit when it has none."""
    m = _DELAY.match(text)
    if m is None:
        raise ChaosSpecError(f"--delay: {text!r} is not a delay such as 20ms, 20ms±10 or 0.1s")
    unit = m.group(2) or "s"
    delay = float(m.group(1)) * _UNIT_S[unit]
    jitter = 0.0 if m.group(3) is None else float(m.group(3)) * _UNIT_S[m.group(4) or unit]
    return delay, jitter


def parse_window(text: str, option: str = "blackout") -> Window:
    """``"2s@30s"`` (duration at start) -> Window(30, 2)."""
    duration, sep, start = text.partition("@")
    if not sep:
        raise ChaosSpecError(f"--{option}: {text!r} must be DURATION@START, e.g. 2s@30s")
    return Window(parse_duration(start, option), parse_duration(duration, option))


def parse_burst(text: str) -> tuple[float, float]:
    """``"0.2:300ms"`` -> (bursts per second, mean burst duration [s])."""
    rate, sep, duration = text.partition(":")
    try:
        return float(rate), parse_duration(duration, "burst") if sep else 0.2
    except (ValueError, ChaosSpecError):
        raise ChaosSpecError(f"--burst: {text!r} must be RATE[:DURATION], e.g. 0.2:300ms") from None


def parse_address(text: str, option: str) -> tuple[str, int]:
    """``"127.0.0.1:14540"`` (also ``udp://host:port``) -> (host, port)."""
    body = text.split("://", 1)[-1]
    host, sep, port = body.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ChaosSpecError(f"--{option}: {text!r} must be HOST:PORT, e.g. 127.0.0.1:14540")
    return host, int(port)
