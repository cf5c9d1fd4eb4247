"""Wiring of the JSON physics process: physics, lock-step, companion link, fault target."""

from __future__ import annotations

from typing import Any

from core.mavlink.frames import GeoPoint
from sitl.ardupilot_json.baro_glitch import BaroGlitch
from sitl.ardupilot_json.companion import CompanionLink
from sitl.ardupilot_json.lockstep import FrameSequencer
from sitl.ardupilot_json.physics import FaultTarget, JsonPhysics
from sitl.ardupilot_json.server import JsonPhysicsServer


def parse_home(text: str) -> GeoPoint:
    """``LAT,LON,ALT[,HDG]`` (the firmware's ``--home``; the heading is not needed here: the
    attitude comes from the physics) -> GeoPoint; ValueError saying what is wrong."""
    parts = text.split(",")
    if len(parts) not in (3, 4):
        raise ValueError(f"--home {text!r}: want LAT,LON,ALT[,HDG]")
    try:
        lat, lon, alt = (float(p) for p in parts[:3])
    except ValueError:
        raise ValueError(f"--home {text!r}: LAT, LON and ALT must be numbers") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ValueError(f"--home {text!r}: latitude/longitude out of range")
    return GeoPoint(lat, lon, alt)


def home_of(settings: Any) -> GeoPoint:
    """The configured home (``autopilot.home_*``), to give the firmware as ``--home``."""
    return settings.autopilot.home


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
