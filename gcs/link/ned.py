"""MAVLink NED/FRD <-> the code's world z-up frame: the only conversion on the GCS side.

World frame: x = local NED north, y = west, z = up (NWU; the SITL's world when it starts with
yaw 0). Body frame FLU (x forward, y left, z up). Both are NED/FRD turned 180 deg about x, so
a vector maps as (x, y, z) -> (x, -y, -z) either way, and ZYX Euler angles as
(roll, pitch, yaw) -> (roll, -pitch, -yaw).
"""

from __future__ import annotations


def flip(x: float, y: float, z: float) -> tuple[float, float, float]:
    """NED <-> world z-up, or FRD <-> FLU (the map is its own inverse)."""
    return x, -y, -z


def flip_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float]:
    """ZYX Euler angles between NED/FRD and world/FLU (its own inverse)."""
    return roll_rad, -pitch_rad, -yaw_rad
