"""Recent vehicle telemetry of a recorded flight, found again by sample time.

The mission records, for every frame it processes, the sample times of the altitude, vertical
speed and attitude it used, and the range sample the SLAM's scale came from
(``gcs.record.tlog_notes``, float32 offsets from the frame time). This keeps the last samples
of each stream and returns the one of a recorded time, converted exactly as the live link
converts it (``gcs.link.messages``).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from gcs.link.api import Altitude, Attitude, DistanceSensor, VerticalSpeed
from gcs.link.messages import (
    altitude_from_altitude,
    altitude_from_local_position,
    attitude,
    distance_sensor,
    vertical_speed,
)

DEPTH = 512
"""Samples kept per stream (a frame's inputs are at most a few hundred ms older than it)."""

MATCH_S = 5e-4
"""A recorded stamp names the sample within this [s] (samples are >= 1 ms apart)."""


def _sample_time_s(msg: Any) -> float:
    if msg.get_type() == "ALTITUDE":
        return msg.time_usec * 1e-6
    return msg.time_boot_ms * 1e-3


STREAMS = ("ALTITUDE", "LOCAL_POSITION_NED", "ATTITUDE", "DISTANCE_SENSOR")


class TelemetryHistory:
    """The last :data:`DEPTH` samples of ALTITUDE, LOCAL_POSITION_NED, ATTITUDE and
    DISTANCE_SENSOR."""

    def __init__(self) -> None:
        self._samples: dict[str, deque[tuple[float, Any]]] = {
            kind: deque(maxlen=DEPTH) for kind in STREAMS
        }

    def add(self, msg: Any) -> None:
        """Keep ``msg`` if it is one of the streams (others are ignored)."""
        samples = self._samples.get(msg.get_type())
        if samples is not None:
            t_s = _sample_time_s(msg)
            msg.rx_time_s = t_s  # the converters want a receive time; the sample time is it
            samples.append((t_s, msg))

    def _find(self, kind: str, t_s: float) -> Any | None:
        """The message of ``kind`` sampled at ``t_s`` [s], None if there is none."""
        if not math.isfinite(t_s):
            return None
        # the newest of the closest: a repeated stamp was the newer sample when it was used
        best = min(reversed(self._samples[kind]), key=lambda s: abs(s[0] - t_s), default=None)
        if best is None or abs(best[0] - t_s) > MATCH_S:
            return None
        return best[1]

    def altitude(self, t_s: float) -> Altitude | None:
        """From ALTITUDE (PX4), else LOCAL_POSITION_NED (ArduPilot has no ALTITUDE)."""
        msg = self._find("ALTITUDE", t_s)
        if msg is not None:
            return altitude_from_altitude(msg)
        msg = self._find("LOCAL_POSITION_NED", t_s)
        return None if msg is None else altitude_from_local_position(msg)

    def vertical_speed(self, t_s: float) -> VerticalSpeed | None:
        msg = self._find("LOCAL_POSITION_NED", t_s)
        return None if msg is None else vertical_speed(msg)

    def attitude(self, t_s: float) -> Attitude | None:
        msg = self._find("ATTITUDE", t_s)
        return None if msg is None else attitude(msg)

    def distance_sensor(self, t_s: float) -> DistanceSensor | None:
        """The downward DISTANCE_SENSOR sampled at ``t_s`` (None: none, or not downward)."""
        msg = self._find("DISTANCE_SENSOR", t_s)
        return None if msg is None else distance_sensor(msg)
