"""The newest telemetry of the connected vehicle, kept up to date by background tasks.

Altitude y_r (ALTITUDE, stamped with its sample time), vertical speed y_i and attitude from the
autopilot; landed state and STATUSTEXT; from a simulator also the ground truth (SIM_STATE
against HOME_POSITION) and the true altimeter fault (NAMED_VALUE_FLOAT ``ALT_DELTA``).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections import deque
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from scipy.spatial.transform import Rotation

from gcs.app.vehicle_clock import VehicleClock
from gcs.link.api import Attitude, LandedState, Vehicle

T = TypeVar("T")
EARTH_RADIUS_M = 6_378_137.0
ALT_DELTA_NAME = "ALT_DELTA"


@dataclass(frozen=True, slots=True)
class Truth:
    """Simulator ground truth, world z up (x north, y west), origin at home [m, m/s]."""

    t_s: float
    pos_m: np.ndarray
    vel_m_s: np.ndarray


def attitude_quaternion(att: Attitude) -> np.ndarray:
    """Body (FLU) -> world (z up) quaternion [w, x, y, z] of ZYX Euler angles."""
    return Rotation.from_euler("ZYX", [att.yaw_rad, att.pitch_rad, att.roll_rad]).as_quat(
        scalar_first=True
    )


class LiveState:
    """Latest values; every field is None until its first message."""

    def __init__(self, vehicle: Vehicle, clock: VehicleClock) -> None:
        self.vehicle = vehicle
        self.clock = clock
        self.altitude: tuple[float, float] | None = None  # (sample time [s], y_r [m])
        self.vz_m_s: float | None = None
        self.vz_time_s: float | None = None  # sample time [s] of vz_m_s (vehicle clock)
        self.attitude: Attitude | None = None
        self.landed: LandedState | None = None
        self.truth: Truth | None = None
        self.delta_true_m: float | None = None
        self.status_texts: deque[str] = deque(maxlen=50)
        self.last_rx_vehicle_s: float | None = None
        self._tasks: list[asyncio.Task[None]] = []

    def start(self) -> None:
        tel = self.vehicle.telemetry
        self._tasks = [
            asyncio.create_task(self._follow(tel.altitude(), self._on_altitude)),
            asyncio.create_task(self._follow(tel.vertical_speed(), self._on_vz)),
            asyncio.create_task(self._follow(tel.attitude(), self._on_attitude)),
            asyncio.create_task(self._follow(tel.landed_state(), self._on_landed)),
            asyncio.create_task(self._follow(tel.status_text(), self._on_text)),
            asyncio.create_task(self._follow_raw("SIM_STATE", self._on_sim_state)),
            asyncio.create_task(self._follow_raw("NAMED_VALUE_FLOAT", self._on_named_value)),
        ]

    async def stop(self) -> None:
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks = []

    async def _follow(self, stream: AsyncIterator[T], handler: Callable[[T], None]) -> None:
        async for item in stream:
            handler(item)

    def _seen(self, vehicle_time_s: float | None) -> None:
        self.clock.observe(vehicle_time_s)
        self.last_rx_vehicle_s = self.clock.now()

    def _on_altitude(self, a: Any) -> None:
        self._seen(a.vehicle_time_s)
        t = a.vehicle_time_s if a.vehicle_time_s is not None else self.clock.now()
        self.altitude = (t, a.altitude_m)

    def _on_vz(self, v: Any) -> None:
        self._seen(v.vehicle_time_s)
        self.vz_m_s, self.vz_time_s = v.vz_m_s, v.vehicle_time_s

    def _on_attitude(self, att: Attitude) -> None:
        self._seen(att.vehicle_time_s)
        self.attitude = att

    def _on_landed(self, state: LandedState) -> None:
        self.landed = state

    def _on_text(self, text: Any) -> None:
        self.status_texts.append(text.text)

    async def _follow_raw(self, msg_type: str, handler: Callable[[Any], None]) -> None:
        bus = self.vehicle.raw
        queue = bus.subscribe(msg_type, maxsize=4)
        try:
            while True:
                handler(await queue.get())
        finally:
            bus.unsubscribe(msg_type, queue)

    def _on_named_value(self, msg: Any) -> None:
        name = msg.name.decode() if isinstance(msg.name, bytes) else msg.name
        if name.rstrip("\x00") == ALT_DELTA_NAME:
            self.delta_true_m = float(msg.value)

    def _on_sim_state(self, msg: Any) -> None:
        home = self.vehicle.raw.latest("HOME_POSITION")
        if home is not None:
            self.truth = truth_from_sim_state(msg, home, self.clock.now())


def truth_from_sim_state(msg: Any, home: Any, t_s: float) -> Truth:
    """The simulator's SIM_STATE as world z-up truth relative to HOME_POSITION, stamped t_s."""
    lat0, lon0, alt0 = home.latitude * 1e-7, home.longitude * 1e-7, home.altitude * 1e-3
    # lat_int / lon_int [degE7] resolve ~1 cm; the float lat / lon only ~0.4 m at 47 deg
    lat_int, lon_int = getattr(msg, "lat_int", 0), getattr(msg, "lon_int", 0)
    lat, lon = (lat_int * 1e-7, lon_int * 1e-7) if lat_int or lon_int else (msg.lat, msg.lon)
    north = math.radians(lat - lat0) * EARTH_RADIUS_M
    east = math.radians(lon - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
    return Truth(
        t_s=t_s,
        pos_m=np.array([north, -east, msg.alt - alt0]),
        vel_m_s=np.array([msg.vn, -msg.ve, -msg.vd]),
    )
