"""Telemetry service of the pymavlink backend: async generators over the message bus.

Each stream holds a small drop-oldest queue (the newest samples win) and unsubscribes in
``finally`` when the consumer stops iterating; the samples come from ``gcs.link.messages``.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from typing import Any, TypeVar

from gcs.link.api import (
    ALTITUDE_MESSAGES,
    Altitude,
    AltitudeSource,
    Attitude,
    DistanceSensor,
    Imu,
    LandedState,
    LocalPosition,
    StatusText,
    VehicleStatus,
    VerticalSpeed,
)
from gcs.link.bus import MessageBus
from gcs.link.messages import (
    ALTITUDE_CONVERTERS,
    attitude,
    distance_sensor,
    imu,
    landed_state,
    local_position,
    status_text,
    vehicle_status,
    vertical_speed,
)

T = TypeVar("T")
QUEUE_SIZE = 8


class PymavlinkTelemetry:
    """The :class:`gcs.link.api.Telemetry` service over a :class:`MessageBus`."""

    def __init__(self, bus: MessageBus) -> None:
        self._bus = bus

    def _stream(self, msg_type: str, convert: Callable[[Any], T | None]) -> AsyncIterator[T]:
        return self._bus.converted(msg_type, convert, QUEUE_SIZE)

    def altitude(self, source: AltitudeSource = "altitude") -> AsyncIterator[Altitude]:
        convert = ALTITUDE_CONVERTERS.get(source)
        if convert is None:
            raise ValueError(
                f"altitude source must be one of {sorted(ALTITUDE_MESSAGES)}, got {source!r}"
            )
        return self._stream(ALTITUDE_MESSAGES[source], convert)

    def local_position(self) -> AsyncIterator[LocalPosition]:
        return self._stream("LOCAL_POSITION_NED", local_position)

    def vertical_speed(self, source: str = "LOCAL_POSITION_NED") -> AsyncIterator[VerticalSpeed]:
        """From LOCAL_POSITION_NED (default) or GLOBAL_POSITION_INT."""
        if source not in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT"):
            raise ValueError(
                f"vertical speed comes from LOCAL_POSITION_NED or GLOBAL_POSITION_INT, not {source}"
            )
        return self._stream(source, vertical_speed)

    def attitude(self) -> AsyncIterator[Attitude]:
        return self._stream("ATTITUDE", attitude)

    def imu(self) -> AsyncIterator[Imu]:
        return self._stream("HIGHRES_IMU", imu)

    def distance_sensor(self) -> AsyncIterator[DistanceSensor]:
        return self._stream("DISTANCE_SENSOR", distance_sensor)

    def landed_state(self) -> AsyncIterator[LandedState]:
        return self._stream("EXTENDED_SYS_STATE", landed_state)

    def status_text(self) -> AsyncIterator[StatusText]:
        return self._stream("STATUSTEXT", status_text)

    def status(self) -> AsyncIterator[VehicleStatus]:
        return self._stream("HEARTBEAT", vehicle_status)
