"""MAVLink messages (pymavlink's, as both backends put them on the bus) -> the facade's samples
(``gcs.link.api``). NED/FRD values become world z-up/FLU here, once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.mavlink.frames import flip, flip_euler, yaw_ned_to_world
from gcs.link.api import (
    Altitude,
    Attitude,
    DistanceSensor,
    Imu,
    LandedState,
    LocalPosition,
    StatusText,
    VehicleStatus,
    VelocitySetpoint,
    VerticalSpeed,
)
from gcs.link.modes import autopilot_of, mode_name


def _boot_s(msg: Any) -> float:
    return msg.time_boot_ms * 1e-3


def altitude_from_altitude(msg: Any) -> Altitude:
    return Altitude(msg.rx_time_s, msg.time_usec * 1e-6, float(msg.altitude_local), "altitude")


def altitude_from_local_position(msg: Any) -> Altitude:
    return Altitude(msg.rx_time_s, _boot_s(msg), -float(msg.z), "local_position")


def altitude_from_global_position(msg: Any) -> Altitude:
    return Altitude(msg.rx_time_s, _boot_s(msg), msg.relative_alt * 1e-3, "global_position")


def altitude_from_distance_sensor(msg: Any) -> Altitude | None:
    d = distance_sensor(msg)
    if d is None:
        return None
    return Altitude(d.t_s, d.vehicle_time_s, d.distance_m, "distance_sensor")


def position_world_m(msg: Any) -> tuple[float, float, float]:
    """x, y, z of a local-NED position message (ATT_POS_MOCAP, VISION_POSITION_ESTIMATE) in
    the world frame, z up [m]."""
    return flip(msg.x, msg.y, msg.z)


def local_position(msg: Any) -> LocalPosition:
    return LocalPosition(
        msg.rx_time_s, _boot_s(msg), flip(msg.x, msg.y, msg.z), flip(msg.vx, msg.vy, msg.vz)
    )


def vertical_speed(msg: Any) -> VerticalSpeed:
    """From LOCAL_POSITION_NED [m/s] or GLOBAL_POSITION_INT [cm/s] (both positive down)."""
    scale = 0.01 if msg.get_type() == "GLOBAL_POSITION_INT" else 1.0
    return VerticalSpeed(msg.rx_time_s, _boot_s(msg), -float(msg.vz) * scale)


def attitude(msg: Any) -> Attitude:
    roll, pitch, yaw = flip_euler(msg.roll, msg.pitch, msg.yaw)
    return Attitude(
        msg.rx_time_s,
        _boot_s(msg),
        roll,
        pitch,
        yaw,
        flip(msg.rollspeed, msg.pitchspeed, msg.yawspeed),
    )


def imu(msg: Any) -> Imu:
    return Imu(
        msg.rx_time_s,
        msg.time_usec * 1e-6,
        flip(msg.xacc, msg.yacc, msg.zacc),
        flip(msg.xgyro, msg.ygyro, msg.zgyro),
    )


def distance_sensor(msg: Any) -> DistanceSensor | None:
    """Downward-facing sensors only (orientation PITCH_270); cm on the wire."""
    if msg.orientation != mavlink.MAV_SENSOR_ROTATION_PITCH_270:
        return None
    return DistanceSensor(
        msg.rx_time_s,
        _boot_s(msg),
        msg.current_distance * 0.01,
        msg.min_distance * 0.01,
        msg.max_distance * 0.01,
        int(msg.signal_quality),
    )


def landed_state(msg: Any) -> LandedState:
    try:
        return LandedState(msg.landed_state)
    except ValueError:
        return LandedState.UNDEFINED


def status_text(msg: Any) -> StatusText:
    text = msg.text if isinstance(msg.text, str) else msg.text.decode("utf-8", "replace")
    return StatusText(msg.rx_time_s, int(msg.severity), text.rstrip("\x00"))


def vehicle_status(msg: Any) -> VehicleStatus | None:
    """None (the sample is skipped) for a HEARTBEAT of an autopilot family the link does not
    speak, so one odd heartbeat cannot end the stream (found by fuzzing)."""
    try:
        ap = autopilot_of(msg.autopilot)
    except ValueError:
        return None
    return VehicleStatus(
        msg.rx_time_s,
        ap,
        bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
        mode_name(ap, msg.custom_mode),
        int(msg.system_status),
    )


ALTITUDE_CONVERTERS: dict[str, Callable[[Any], Altitude | None]] = {
    "altitude": altitude_from_altitude,
    "local_position": altitude_from_local_position,
    "global_position": altitude_from_global_position,
    "distance_sensor": altitude_from_distance_sensor,
}


def setpoint_of_target(msg: Any) -> VelocitySetpoint:
    """The velocity and yaw rate of a SET_POSITION_TARGET_LOCAL_NED (as sent by
    :func:`gcs.link.pymavlink.offboard.velocity_target`) in the world frame, z up."""
    vx, vy, vz = flip(msg.vx, msg.vy, msg.vz)
    return VelocitySetpoint(vx, vy, vz, yaw_rate_rad_s=yaw_ned_to_world(float(msg.yaw_rate)))
