"""The home point a firmware is started at (its ``--home``, the physics' geodetic origin)."""

from __future__ import annotations

from typing import Any

from core.mavlink.frames import GeoPoint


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
