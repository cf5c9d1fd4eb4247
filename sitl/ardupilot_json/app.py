"""Wiring of the JSON physics process: physics, lock-step, companion link, fault target."""

from __future__ import annotations

from typing import Any

from core.mavlink.frames import GeoPoint
from sitl.ardupilot_json.baro_glitch import BaroGlitch
from sitl.ardupilot_json.lockstep import FrameSequencer
from sitl.ardupilot_json.physics import JsonPhysics
from sitl.ardupilot_json.server import JsonPhysicsServer
from sitl.firmware.companion import CompanionLink
from sitl.firmware.physics import FaultTarget


def build_server(
    settings: Any,
    seed: int,
    address: tuple[str, int],
    camera_url: str | None,
    home: GeoPoint,
    fault_target: FaultTarget = "rangefinder",
    baro_url: str | None = None,
) -> JsonPhysicsServer:
    """The server on ``address``; ``camera_url`` None = no companion link; ``baro_url``
    needed (and only used) with the ``baro`` fault target."""
    physics = JsonPhysics(settings, seed, fault_target=fault_target)
    companion = CompanionLink(settings, seed, home, camera_url) if camera_url is not None else None
    baro = None
    if fault_target == "baro":
        if baro_url is None:
            raise ValueError("the baro fault target needs a MAVLink URL to the firmware")
        baro = BaroGlitch(baro_url, settings.autopilot.system_id)
    return JsonPhysicsServer(FrameSequencer(physics), address, companion, baro)
