"""The simulator's truth as a link service: SIM_STATE (against the simulator's home, else
HOME_POSITION) and the true altimeter fault ``NAMED_VALUE_FLOAT ALT_DELTA``. A real autopilot
sends neither, so on a real vehicle both streams stay silent.

World frame z up (x north, y west), origin at home; metres, m/s.

HOME_POSITION is only a fallback origin: ArduCopter moves its home to where its EKF puts the
vehicle at arming (``AP_Arming_Copter::arm``, home not locked), altimeter fault included, so the
truth against it is shifted by whatever the estimate was wrong by then (0.07 m measured on
ArduCopter 4.7 SITL with a rangefinder fault on the ground).
"""

from __future__ import annotations

import math
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from core.mavlink.frames import GeoPoint, geodetic_to_world, ned_to_world
from gcs.link.bus import MessageBus

T = TypeVar("T")
ALT_DELTA_NAME = "ALT_DELTA"
SIM_STATE = "SIM_STATE"
NAMED_VALUE_FLOAT = "NAMED_VALUE_FLOAT"
TRUTH_MESSAGES = frozenset({SIM_STATE, NAMED_VALUE_FLOAT})
"""The message types the truth streams read."""
QUEUE_SIZE = 4


@dataclass(frozen=True, slots=True)
class SimState:
    """True position and velocity relative to home; ``rx_time_s``: when it arrived."""

    rx_time_s: float
    pos_m: tuple[float, float, float]
    vel_m_s: tuple[float, float, float]


def home_point(home: Any) -> GeoPoint:
    """A HOME_POSITION message's position ([degE7], [mm]) as a point."""
    return GeoPoint(home.latitude * 1e-7, home.longitude * 1e-7, home.altitude * 1e-3)


def sim_state(msg: Any, origin: GeoPoint) -> SimState:
    """SIM_STATE relative to ``origin``, flat earth (lat_int / lon_int [degE7] resolve ~1
    cm; the float lat / lon only ~0.4 m at 47 deg, so they are the fallback)."""
    lat_int, lon_int = getattr(msg, "lat_int", 0), getattr(msg, "lon_int", 0)
    lat, lon = (lat_int * 1e-7, lon_int * 1e-7) if lat_int or lon_int else (msg.lat, msg.lon)
    x, y, z = geodetic_to_world(GeoPoint(lat, lon, msg.alt), origin)
    vx, vy, vz = ned_to_world((msg.vn, msg.ve, msg.vd))
    return SimState(
        rx_time_s=getattr(msg, "rx_time_s", math.nan),
        pos_m=(float(x), float(y), float(z)),
        vel_m_s=(float(vx), float(vy), float(vz)),
    )


def alt_delta(msg: Any) -> float | None:
    """The value of a NAMED_VALUE_FLOAT named ALT_DELTA [m], else None."""
    name = msg.name.decode() if isinstance(msg.name, bytes) else msg.name
    return float(msg.value) if name.rstrip("\x00") == ALT_DELTA_NAME else None


class SimTruth:
    """The truth streams over a vehicle's :class:`MessageBus` (newest samples win).

    ``origin``: the simulator's home (the floor under the vehicle's start; ``gcs fly`` sets
    ``autopilot.home``); None: the latest HOME_POSITION.
    """

    def __init__(self, bus: MessageBus, origin: GeoPoint | None = None) -> None:
        self._bus = bus
        self.origin = origin

    def _stream(self, msg_type: str, convert: Callable[[Any], T | None]) -> AsyncIterator[T]:
        return self._bus.converted(msg_type, convert, QUEUE_SIZE)

    def _sim_state(self, msg: Any) -> SimState | None:
        if self.origin is not None:
            return sim_state(msg, self.origin)
        home = self._bus.latest("HOME_POSITION")
        return None if home is None else sim_state(msg, home_point(home))

    def sim_state(self) -> AsyncIterator[SimState]:
        """SIM_STATE samples against ``origin``, else once HOME_POSITION is known."""
        return self._stream(SIM_STATE, self._sim_state)

    def alt_delta(self) -> AsyncIterator[float]:
        """The true altimeter fault delta [m] (the SITL's ALT_DELTA)."""
        return self._stream(NAMED_VALUE_FLOAT, alt_delta)
