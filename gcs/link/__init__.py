"""The GCS's MAVLink link: asyncio transports, pymavlink parsing, and a vehicle facade
(telemetry, action, offboard, raw bus) with a pymavlink backend (PX4 and ArduPilot) and a
mavsdk backend (PX4). ``await connect(settings.link)`` picks the backend from the settings."""

from __future__ import annotations

from typing import Any

from core.settings import LinkSettings
from gcs.link.api import Vehicle


async def connect(settings: LinkSettings, url: str | None = None, **kwargs: Any) -> Vehicle:
    """Connect to the vehicle with the backend named by ``settings.backend``."""
    if settings.backend == "mavsdk":
        from gcs.link.mavsdk_backend import MavsdkVehicle

        return await MavsdkVehicle.connect(url, settings, **kwargs)
    from gcs.link.vehicle import PymavlinkVehicle

    return await PymavlinkVehicle.connect(url, settings, **kwargs)
