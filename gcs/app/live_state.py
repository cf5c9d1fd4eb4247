"""The newest telemetry of the connected vehicle, kept up to date by background tasks.

Altitude y_r (ALTITUDE, stamped with its sample time), vertical speed y_i, attitude and the
downward range sensor from the autopilot; landed state and STATUSTEXT; from a simulator also the
ground truth and the true altimeter fault (the link's :class:`~gcs.link.sim_truth.SimTruth`
service).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
from collections import deque
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from scipy.spatial.transform import Rotation

from gcs.app.vehicle_clock import VehicleClock
from gcs.control.outer_loop import AltimeterSample
from gcs.link.api import (
    Altitude,
    AltitudeSource,
    Attitude,
    DistanceSensor,
    LandedState,
    StatusText,
    Vehicle,
    VehicleStatus,
    VerticalSpeed,
)
from gcs.link.sim_truth import SimState

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Truth:
    """Simulator ground truth, world z up (x north, y west), origin at home [m, m/s]."""

    t_s: float
    pos_m: np.ndarray
    vel_m_s: np.ndarray

    @classmethod
    def of_sim_state(cls, s: SimState, t_s: float) -> Truth:
        """The link's SIM_STATE sample, stamped ``t_s`` [s]."""
        return cls(t_s=t_s, pos_m=np.array(s.pos_m), vel_m_s=np.array(s.vel_m_s))


def attitude_quaternion(att: Attitude) -> np.ndarray:
    """Body (FLU) -> world (z up) quaternion [w, x, y, z] of ZYX Euler angles."""
    rotation = Rotation.from_euler("ZYX", [att.yaw_rad, att.pitch_rad, att.roll_rad])
    q: np.ndarray = rotation.as_quat(scalar_first=True)
    return q


class LiveState:
    """Latest values; every field is None until its first message."""

    def __init__(
        self,
        vehicle: Vehicle,
        clock: VehicleClock,
        on_text: Callable[[StatusText], None] | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.clock = clock
        self._on_text_cb = on_text
        self.altitude: AltimeterSample | None = None
        self.vz_m_s: float | None = None
        self.vz_time_s: float | None = None  # sample time [s] of vz_m_s (vehicle clock)
        self.attitude: Attitude | None = None
        self.range: DistanceSensor | None = None  # the newest downward DISTANCE_SENSOR
        self.landed: LandedState | None = None
        self.armed: bool | None = None  # the newest HEARTBEAT's armed flag
        self.disarmed_after_armed = False  # a HEARTBEAT said disarmed after one said armed
        self.truth: Truth | None = None
        self.delta_true_m: float | None = None
        self.status_texts: deque[str] = deque(maxlen=50)
        self.last_rx_vehicle_s: float | None = None
        self._tasks: list[asyncio.Task[None]] = []

    def start(self) -> None:
        """Follow everything but the altitude and vertical speed (see :meth:`follow_altitude`)."""
        tel = self.vehicle.telemetry
        self._tasks = [
            asyncio.create_task(self._follow(tel.attitude(), self._on_attitude)),
            asyncio.create_task(self._follow(tel.distance_sensor(), self._on_range)),
            asyncio.create_task(self._follow(tel.landed_state(), self._on_landed)),
            asyncio.create_task(self._follow(tel.status(), self._on_status)),
            asyncio.create_task(self._follow(tel.status_text(), self._on_text)),
            asyncio.create_task(self._follow(self.vehicle.truth.sim_state(), self._on_sim_state)),
            asyncio.create_task(self._follow(self.vehicle.truth.alt_delta(), self._on_alt_delta)),
        ]

    def follow_altitude(
        self, source: AltitudeSource = "altitude", vz_source: str = "LOCAL_POSITION_NED"
    ) -> None:
        """Take y_r from ``source`` and y_i from ``vz_source`` (the preflight's choice)."""
        tel = self.vehicle.telemetry
        self._tasks += [
            asyncio.create_task(self._follow(tel.altitude(source), self._on_altitude)),
            asyncio.create_task(self._follow(tel.vertical_speed(vz_source), self._on_vz)),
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

    def _seen(self, vehicle_time_s: float | None, received_s: float) -> None:
        """A sample stamped ``vehicle_time_s`` arrived at ``received_s`` (link clock)."""
        self.clock.observe(vehicle_time_s, received_s)
        arrived = self.clock.at(received_s)  # its arrival, not its reading (a late loop)
        self.last_rx_vehicle_s = max(self.last_rx_vehicle_s or arrived, arrived)

    def _on_altitude(self, a: Altitude) -> None:
        self._seen(a.vehicle_time_s, a.t_s)
        t = a.vehicle_time_s if a.vehicle_time_s is not None else self.clock.now()
        self.altitude = AltimeterSample(t, a.altitude_m)

    def _on_vz(self, v: VerticalSpeed) -> None:
        self._seen(v.vehicle_time_s, v.t_s)
        self.vz_m_s, self.vz_time_s = v.vz_m_s, v.vehicle_time_s

    def _on_attitude(self, att: Attitude) -> None:
        self._seen(att.vehicle_time_s, att.t_s)
        self.attitude = att

    def _on_range(self, rng: DistanceSensor) -> None:
        """The newest range, stamped in vehicle time: a backend that gives no vehicle
        timestamp (mavsdk's Telemetry plugin) gets the vehicle clock's now, as the altitude
        does, so the two compare (the SLAM scale's skew check, gcs.app.slam_scale)."""
        self._seen(rng.vehicle_time_s, rng.t_s)
        if rng.vehicle_time_s is None:
            rng = dataclasses.replace(rng, vehicle_time_s=self.clock.now())
        self.range = rng

    def _on_landed(self, state: LandedState) -> None:
        self.landed = state

    def _on_status(self, status: VehicleStatus) -> None:
        self.disarmed_after_armed = (self.armed or self.disarmed_after_armed) and not status.armed
        self.armed = status.armed

    @property
    def on_the_ground(self) -> bool:
        """The vehicle says it is on the ground: EXTENDED_SYS_STATE ON_GROUND, or disarmed
        after it had been seen armed (a vehicle disarms only on the ground or in a crash)."""
        return self.landed is LandedState.ON_GROUND or self.disarmed_after_armed

    def _on_text(self, text: StatusText) -> None:
        self.status_texts.append(text.text)
        if self._on_text_cb is not None:
            self._on_text_cb(text)

    def _on_alt_delta(self, delta_m: float) -> None:
        self.delta_true_m = delta_m

    def _on_sim_state(self, s: SimState) -> None:
        self.truth = Truth.of_sim_state(s, self.clock.now())
