"""The one place where the code's frames meet MAVLink's, for the SITL and the GCS alike.

Inside the code: world frame z up (x forward at take-off = local NED north, y left = west,
z up; NWU), body frame FLU, quaternions ``[w, x, y, z]`` body -> world. On MAVLink: local frame
NED with x along the take-off heading, body frame FRD. Both pairs differ by the same 180 deg
rotation about x, ``F = diag(1, -1, -1)``, so vectors map as ``(x, y, z) -> (x, -y, -z)``, ZYX
Euler angles as ``(roll, pitch, yaw) -> (roll, -pitch, -yaw)`` and the attitude as
``q -> (w, x, -y, -z)``; every map is its own inverse. Arrays (the simulator) use the named
functions; message fields one by one (the GCS) use :func:`flip` and :func:`flip_euler`.
Geodetic positions use a flat earth around the home point (indoor flights span metres).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray

_FLIP = np.array([1.0, -1.0, -1.0])
EARTH_RADIUS_M = 6_378_137.0


def world_to_ned(v: FloatArray) -> FloatArray:
    """A world (z up) vector [m or m/s] in local NED."""
    out: FloatArray = np.asarray(v, dtype=np.float64) * _FLIP
    return out


def ned_to_world(v: ArrayLike) -> FloatArray:
    """A local NED vector in the world frame (z up)."""
    out: FloatArray = np.asarray(v, dtype=np.float64) * _FLIP
    return out


def flu_to_frd(v: FloatArray) -> FloatArray:
    """A body FLU vector (rates, specific force) in body FRD."""
    out: FloatArray = np.asarray(v, dtype=np.float64) * _FLIP
    return out


def flip(x: float, y: float, z: float) -> tuple[float, float, float]:
    """One vector by components: NED <-> world z up, or FRD <-> FLU (its own inverse)."""
    return x, -y, -z


def flip_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float]:
    """ZYX Euler angles [rad] between FRD -> NED and FLU -> world z up (its own inverse)."""
    return roll_rad, -pitch_rad, -yaw_rad


def quat_to_ned(q_body_to_world: FloatArray) -> FloatArray:
    """Attitude [w, x, y, z] FLU -> world(z up) as FRD -> NED."""
    w, x, y, z = (float(c) for c in q_body_to_world)
    return np.array([w, x, -y, -z])


def yaw_ned_to_world(yaw_ned_rad: float) -> float:
    """MAVLink heading (from x, clockwise seen from above) -> world yaw (counter-clockwise)."""
    return -yaw_ned_rad


def yaw_world_to_ned(yaw_rad: float) -> float:
    """World yaw (counter-clockwise about z up) -> MAVLink heading (clockwise about down)."""
    return -yaw_rad


def rotate_yaw(v_xy: tuple[float, float], yaw_rad: float) -> tuple[float, float]:
    """Rotate a horizontal vector by ``yaw_rad`` counter-clockwise about z up."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * v_xy[0] - s * v_xy[1], s * v_xy[0] + c * v_xy[1]


@dataclass(frozen=True, slots=True)
class GeoPoint:
    """Latitude, longitude [deg] and altitude above mean sea level [m]."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


def world_to_geodetic(pos_m: FloatArray, home: GeoPoint) -> GeoPoint:
    """World position (z up, origin at home, x north) -> geodetic, flat earth."""
    north, east, down = world_to_ned(pos_m)
    lat = home.lat_deg + math.degrees(north / EARTH_RADIUS_M)
    lon = home.lon_deg + math.degrees(
        east / (EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg)))
    )
    return GeoPoint(lat, lon, home.alt_amsl_m - down)


def geodetic_to_world(point: GeoPoint, home: GeoPoint) -> FloatArray:
    """Inverse of :func:`world_to_geodetic`."""
    north = math.radians(point.lat_deg - home.lat_deg) * EARTH_RADIUS_M
    east = (
        math.radians(point.lon_deg - home.lon_deg)
        * EARTH_RADIUS_M
        * math.cos(math.radians(home.lat_deg))
    )
    return ned_to_world(np.array([north, east, home.alt_amsl_m - point.alt_amsl_m]))
