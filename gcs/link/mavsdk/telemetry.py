"""Telemetry service of the mavsdk backend: mavsdk's Telemetry plugin subscriptions as async
generators (bounded drop-oldest queues on the event loop), in the facade's units and frames."""

from __future__ import annotations

import asyncio
import math
from collections.abc import AsyncIterator, Callable
from typing import Any, TypeVar

from mavsdk.plugins.telemetry import Telemetry

from core.mavlink.frames import flip, flip_euler
from gcs.link.api import (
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
from gcs.link.bus import DropOldestQueue, converted_items

T = TypeVar("T")
QUEUE_SIZE = 8


_FLIGHT_MODES = {  # mavsdk FlightMode name -> neutral name (modes.py)
    "READY": "ready",
    "TAKEOFF": "takeoff",
    "HOLD": "hold",
    "MISSION": "mission",
    "RETURN_TO_LAUNCH": "rtl",
    "LAND": "land",
    "OFFBOARD": "offboard",
    "MANUAL": "manual",
    "ALTCTL": "altitude",
    "POSCTL": "position",
    "STABILIZED": "stabilized",
}


def neutral_mode(flight_mode: Any) -> str:
    return _FLIGHT_MODES.get(flight_mode.name, f"mavsdk:{flight_mode.name.lower()}")


class Subscriptions:
    """mavsdk callback subscriptions delivered into bounded queues on the event loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop

    async def stream(
        self, plugin: Any, topic: str, convert: Callable[[Any], T | None], maxsize: int = QUEUE_SIZE
    ) -> AsyncIterator[T]:
        q: DropOldestQueue[Any] = DropOldestQueue(maxsize)
        handle = getattr(plugin, f"subscribe_{topic}")(
            lambda data, _ud: self._loop.call_soon_threadsafe(q.put_nowait, data)
        )
        try:
            async for sample in converted_items(q, convert):
                yield sample
        finally:
            getattr(plugin, f"unsubscribe_{topic}")(handle)


class MavsdkTelemetry:
    """The :class:`gcs.link.api.Telemetry` service on mavsdk's Telemetry plugin."""

    def __init__(
        self,
        plugin: Telemetry,
        subs: Subscriptions,
        clock: Callable[[], float],
        status: Callable[[str], VehicleStatus],
    ) -> None:
        self._p, self._subs, self._clock, self._status = plugin, subs, clock, status
        self._rates_body_rad_s = (math.nan, math.nan, math.nan)
        self._rates_handle = plugin.subscribe_attitude_angular_velocity_body(self._on_rates)

    def _on_rates(self, data: Any, _ud: Any) -> None:  # mavsdk thread; a tuple swap is atomic
        self._rates_body_rad_s = flip(data.roll_rad_s, data.pitch_rad_s, data.yaw_rad_s)

    def close(self) -> None:
        self._p.unsubscribe_attitude_angular_velocity_body(self._rates_handle)

    def altitude(self, source: AltitudeSource = "altitude") -> AsyncIterator[Altitude]:
        c = self._clock
        if source == "altitude":
            return self._subs.stream(
                self._p,
                "altitude",
                lambda a: Altitude(c(), None, float(a.altitude_local_m), "altitude"),
            )
        if source == "local_position":
            return self._subs.stream(
                self._p,
                "position_velocity_ned",
                lambda pv: Altitude(c(), None, -float(pv.position.down_m), "local_position"),
            )
        if source == "global_position":
            return self._subs.stream(
                self._p,
                "position",
                lambda p: Altitude(c(), None, float(p.relative_altitude_m), "global_position"),
            )
        if source == "distance_sensor":
            return self._subs.stream(
                self._p,
                "distance_sensor",
                lambda d: Altitude(c(), None, float(d.current_distance_m), "distance_sensor"),
            )
        raise ValueError(f"unknown altitude source {source!r}")

    def local_position(self) -> AsyncIterator[LocalPosition]:
        c = self._clock
        return self._subs.stream(
            self._p,
            "position_velocity_ned",
            lambda pv: LocalPosition(
                c(),
                None,
                flip(pv.position.north_m, pv.position.east_m, pv.position.down_m),
                flip(pv.velocity.north_m_s, pv.velocity.east_m_s, pv.velocity.down_m_s),
            ),
        )

    def vertical_speed(self, source: str = "LOCAL_POSITION_NED") -> AsyncIterator[VerticalSpeed]:
        """mavsdk's position_velocity_ned whatever ``source`` names (it picks the message)."""
        c = self._clock
        return self._subs.stream(
            self._p,
            "position_velocity_ned",
            lambda pv: VerticalSpeed(c(), None, -float(pv.velocity.down_m_s)),
        )

    def attitude(self) -> AsyncIterator[Attitude]:
        def convert(e: Any) -> Attitude:
            roll, pitch, yaw = flip_euler(
                *(math.radians(a) for a in (e.roll_deg, e.pitch_deg, e.yaw_deg))
            )
            return Attitude(
                self._clock(), e.timestamp_us * 1e-6, roll, pitch, yaw, self._rates_body_rad_s
            )

        return self._subs.stream(self._p, "attitude_euler", convert)

    def imu(self) -> AsyncIterator[Imu]:
        def convert(m: Any) -> Imu:
            a, w = m.acceleration_frd, m.angular_velocity_frd
            return Imu(
                self._clock(),
                m.timestamp_us * 1e-6,
                flip(a.forward_m_s2, a.right_m_s2, a.down_m_s2),
                flip(w.forward_rad_s, w.right_rad_s, w.down_rad_s),
            )

        return self._subs.stream(self._p, "imu", convert)

    def distance_sensor(self) -> AsyncIterator[DistanceSensor]:
        c = self._clock
        return self._subs.stream(
            self._p,
            "distance_sensor",
            lambda d: DistanceSensor(
                c(),
                None,
                float(d.current_distance_m),
                float(d.minimum_distance_m),
                float(d.maximum_distance_m),
            ),
        )

    def landed_state(self) -> AsyncIterator[LandedState]:
        return self._subs.stream(
            self._p,
            "landed_state",
            lambda s: LandedState.__members__.get(s.name, LandedState.UNDEFINED),
        )

    def status_text(self) -> AsyncIterator[StatusText]:
        c = self._clock  # mavsdk StatusTextType counts up from DEBUG; MAV_SEVERITY counts down
        return self._subs.stream(
            self._p, "status_text", lambda s: StatusText(c(), 7 - int(s.type), s.text)
        )

    def status(self) -> AsyncIterator[VehicleStatus]:
        return self._subs.stream(self._p, "flight_mode", lambda m: self._status(neutral_mode(m)))
