"""Which telemetry message is due when: per-link intervals in simulation time.

Defaults come from ``autopilot.stream_rates_hz``; a client changes them with
MAV_CMD_SET_MESSAGE_INTERVAL (interval in microseconds, -1 = off, 0 = back to the default)
as the MAVLink message-interval protocol specifies (one-shots of MAV_CMD_REQUEST_MESSAGE
are answered at once by the command handler, not scheduled here).
"""

from __future__ import annotations

import math

from core.mavlink.encodings import STREAMABLE, check_streamable

TIME_EPS_S = 1e-6
"""Due times closer than this to now are due (sums of float periods drift by ulps)."""
MAX_RATE_HZ = 1000.0
"""Faster requests are clamped to this (one message per physics step at the default dt)."""


MAX_INTERVAL_US = 2**31 - 1
"""MESSAGE_INTERVAL.interval_us is an int32: longer intervals are reported as this."""


class StreamScheduler:
    """Due times of every stream of one link, in simulation seconds."""

    def __init__(self, default_rates_hz: dict[int, float]) -> None:
        self._default_interval_s = {
            msg_id: (1.0 / rate if rate > 0.0 else math.inf)
            for msg_id, rate in default_rates_hz.items()
        }
        self._interval_s = dict(self._default_interval_s)
        self._next_s = dict.fromkeys(self._interval_s, 0.0)

    def supports(self, msg_id: int) -> bool:
        return msg_id in self._default_interval_s

    def interval_us(self, msg_id: int) -> int:
        """The current interval as MESSAGE_INTERVAL reports it (-1 off, 0 unsupported)."""
        if msg_id not in self._interval_s:
            return 0
        interval = self._interval_s[msg_id]
        return -1 if math.isinf(interval) else min(round(interval * 1e6), MAX_INTERVAL_US)

    def set_interval_us(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """Apply MAV_CMD_SET_MESSAGE_INTERVAL; False if ``msg_id`` cannot be streamed."""
        if msg_id not in self._interval_s or math.isnan(interval_us):
            return False
        if interval_us < 0:
            interval = math.inf
        elif interval_us == 0:
            interval = self._default_interval_s[msg_id]
        else:
            interval = max(interval_us * 1e-6, 1.0 / MAX_RATE_HZ)
        self._interval_s[msg_id] = interval
        self._next_s[msg_id] = now_s
        return True

    def due(self, now_s: float) -> list[int]:
        """Message ids to send at ``now_s``. A late stream sends once, it does not burst."""
        out: list[int] = []
        for msg_id, interval in self._interval_s.items():
            if math.isinf(interval) or now_s < self._next_s[msg_id] - TIME_EPS_S:
                continue
            out.append(msg_id)
            nxt = self._next_s[msg_id] + interval
            self._next_s[msg_id] = nxt if nxt > now_s + TIME_EPS_S else now_s + interval
        return out


def default_rates(rates_by_name: dict[str, float]) -> dict[int, float]:
    """Map ``autopilot.stream_rates_hz`` names to message ids (unknown names raise ValueError)."""
    check_streamable(rates_by_name)
    rates = dict.fromkeys(STREAMABLE.values(), 0.0)
    for name, rate in rates_by_name.items():
        rates[STREAMABLE[name]] = min(float(rate), MAX_RATE_HZ)
    return rates
