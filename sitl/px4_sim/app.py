"""Wiring of the PX4 simulator process: physics, lock-step stepper, companion link, server."""

from __future__ import annotations

from typing import Any

from core.mavlink.frames import GeoPoint
from sitl.firmware.companion import CompanionLink
from sitl.firmware.physics import FaultTarget, FirmwarePhysics
from sitl.px4_sim.lockstep import FRAME_RATE_HZ, Px4Stepper
from sitl.px4_sim.magnetic import DEFAULT_HOME_FIELD, EarthField
from sitl.px4_sim.server import Px4SimServer


def substeps_for(settings: Any, frame_rate_hz: int = FRAME_RATE_HZ) -> int:
    """Physics steps per sensor frame: the frame period over ``clock.physics_dt_s``, at least 1."""
    return max(1, round(1.0 / (frame_rate_hz * settings.clock.physics_dt_s)))


def build_server(
    settings: Any,
    seed: int,
    address: tuple[str, int],
    camera_url: str | None,
    home: GeoPoint,
    fault_target: FaultTarget = "baro",
    speed: float = 1.0,
    field: EarthField = DEFAULT_HOME_FIELD,
    thr_mdl_fac: float = 0.0,
) -> Px4SimServer:
    """The server on ``address``; ``camera_url`` None = no companion link."""
    physics = FirmwarePhysics(settings, seed, fault_target)
    stepper = Px4Stepper(physics, home, field, thr_mdl_fac, substeps=substeps_for(settings))
    companion = CompanionLink(settings, seed, home, camera_url) if camera_url is not None else None
    return Px4SimServer(stepper, address, companion, speed)
