"""SET_POSITION_TARGET_LOCAL_NED -> a world-frame (z up) velocity target, or why not.

Only velocity setpoints drive this vehicle: position bits ignored, velocity used,
acceleration/force ignored, i.e. type_mask 3527 (yaw and yaw rate ignored), 2503 (with yaw)
or 1479 (with yaw rate). Frames: MAV_FRAME_LOCAL_NED / LOCAL_OFFSET_NED (velocity in the local
frame) and MAV_FRAME_BODY_NED / BODY_OFFSET_NED / BODY_FRD (velocity relative to the current
heading, as PX4 and ArduPilot interpret them for velocities; yaw is then relative too).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import (
    FORCE_SETPOINT,
    IGNORE_ACCELERATION,
    IGNORE_POSITION,
    IGNORE_VELOCITY,
    IGNORE_YAW,
    IGNORE_YAW_RATE,
)
from core.mavlink.frames import ned_to_world, rotate_yaw, yaw_ned_to_world
from sitl.mavlink.flight import VelocityTarget

LOCAL_FRAMES = frozenset({mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED})
BODY_FRAMES = frozenset(
    {mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED, mav.MAV_FRAME_BODY_FRD}
)


def decode_velocity_setpoint(
    msg: mav.MAVLink_set_position_target_local_ned_message, now_s: float, heading_rad: float
) -> VelocityTarget | str:
    """The velocity target ``msg`` asks for (``heading_rad``: current world yaw, for body
    frames), or the reason it cannot be flown."""
    mask = int(msg.type_mask)
    if mask & IGNORE_POSITION != IGNORE_POSITION:
        return "Position setpoints not supported: send velocity (type_mask 3527)"
    if mask & IGNORE_VELOCITY:
        return "Setpoint without velocity ignored (type_mask 3527 expected)"
    if mask & IGNORE_ACCELERATION != IGNORE_ACCELERATION or mask & FORCE_SETPOINT:
        return "Acceleration/force setpoints not supported: send velocity"
    v_ned = (float(msg.vx), float(msg.vy), float(msg.vz))
    if not all(math.isfinite(c) for c in v_ned):
        return "Velocity setpoint with NaN/inf ignored"
    frame = int(msg.coordinate_frame)
    vx, vy, vz = (float(c) for c in ned_to_world(v_ned))
    if frame in BODY_FRAMES:
        vx, vy = rotate_yaw((vx, vy), heading_rad)
    elif frame not in LOCAL_FRAMES:
        return f"Setpoint frame {frame} not supported: use LOCAL_NED (1) or BODY_NED (8)"
    yaw = yaw_rate = None
    if not mask & IGNORE_YAW and math.isfinite(msg.yaw):
        yaw = yaw_ned_to_world(float(msg.yaw))
        if frame in BODY_FRAMES:
            yaw += heading_rad
    elif not mask & IGNORE_YAW_RATE and math.isfinite(msg.yaw_rate):
        yaw_rate = yaw_ned_to_world(float(msg.yaw_rate))
    return VelocityTarget(now_s, (vx, vy, vz), yaw, yaw_rate)
