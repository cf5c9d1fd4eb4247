"""The GCS's MAVLink link: asyncio transports, pymavlink parsing, and a vehicle facade
(``api.py``: telemetry, action, offboard, setup, raw bus) behind which two backends sit, each
a subpackage with one file per service: ``pymavlink/`` (PX4 and ArduPilot) and ``mavsdk/``
(PX4). What both share is here: messages -> samples (``messages.py``), the bus, the
connection and transports, the offboard rules (``offboard_rules.py``), camera discovery.
``await connect(settings.link)`` picks the backend from the settings."""

from __future__ import annotations

from typing import Any

from core.settings import LinkSettings
from gcs.link.api import Vehicle


async def connect(settings: LinkSettings, url: str | None = None, **kwargs: Any) -> Vehicle:
    """Connect to the vehicle with the backend named by ``settings.backend``."""
    if settings.backend == "mavsdk":
        from gcs.link.mavsdk.vehicle import MavsdkVehicle

        return await MavsdkVehicle.connect(url, settings, **kwargs)
    from gcs.link.pymavlink.vehicle import PymavlinkVehicle

    return await PymavlinkVehicle.connect(url, settings, **kwargs)
