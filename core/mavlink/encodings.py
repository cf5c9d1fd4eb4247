"""The autopilot numbers on the wire, one table for the SITL's personalities and the GCS's link.

- PX4 packs its mode into HEARTBEAT.custom_mode as ``main << 16 | sub << 24``
  (``px4_custom_mode.h``); MAV_CMD_DO_SET_MODE takes param2 = main mode, param3 = AUTO sub mode.
- ArduPilot Copter's custom_mode (and DO_SET_MODE's param2) is its mode number
  (``Copter::Mode::Number`` in ArduCopter/mode.h).
- SET_POSITION_TARGET_*.type_mask: a set bit means "ignore this field"; velocity-only targets
  are 3527, with yaw 2503, with yaw rate 1479.
- A raw packet's message id sits in its header: byte 5 (MAVLink 1, magic 0xFE), bytes 7-9
  little-endian (MAVLink 2, magic 0xFD): :func:`packet_message_id`.

What each side does with the numbers (mode names, which modes exist, their rules) stays there.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import IntEnum

from pymavlink.dialects.v20 import common as mav

SLAM_CAMERA_COMPONENT = mav.MAV_COMP_ID_CAMERA
"""A vehicle's (downward) camera component; the built-in SITL sends that stream from its own
autopilot component instead."""
FRONT_CAMERA_COMPONENT = mav.MAV_COMP_ID_CAMERA2
"""The second, forward camera's component (optical-flow GE detector, thesis 5.3)."""
FRAME_ACK = "FRAME_ACK"
"""Simulator only: NAMED_VALUE_INT from the ground station, value = the seq of the downward
camera frame its newest setpoint answered (``clock.gcs_latency_s``, ``sitl.pacing``)."""
FRAME_NONE = "FRAME_NONE"
"""Simulator only: NAMED_VALUE_INT from the ground station, value = the seq of its newest
downward camera frame, sent when no newer one came for two frame periods: a frame the vehicle
waits for beyond it never arrived, and an ack of it may have been lost (``sitl.pacing``)."""
FRAME_END = "FRAME_END"
"""Simulator only: NAMED_VALUE_INT from the ground station when it stops answering frames (its
mission ended, value 0): the vehicle stops waiting for acks until the next one
(``sitl.pacing``)."""
PACING_MESSAGES = (FRAME_ACK, FRAME_NONE, FRAME_END)

STREAMABLE: dict[str, int] = {
    "HEARTBEAT": mav.MAVLINK_MSG_ID_HEARTBEAT,
    "SYS_STATUS": mav.MAVLINK_MSG_ID_SYS_STATUS,
    "ATTITUDE": mav.MAVLINK_MSG_ID_ATTITUDE,
    "ATTITUDE_QUATERNION": mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    "LOCAL_POSITION_NED": mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    "ALTITUDE": mav.MAVLINK_MSG_ID_ALTITUDE,
    "DISTANCE_SENSOR": mav.MAVLINK_MSG_ID_DISTANCE_SENSOR,
    "SCALED_PRESSURE": mav.MAVLINK_MSG_ID_SCALED_PRESSURE,
    "HIGHRES_IMU": mav.MAVLINK_MSG_ID_HIGHRES_IMU,
    "EXTENDED_SYS_STATE": mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    "HOME_POSITION": mav.MAVLINK_MSG_ID_HOME_POSITION,
    "SIM_STATE": mav.MAVLINK_MSG_ID_SIM_STATE,
    "NAMED_VALUE_FLOAT": mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,  # ALT_DELTA: fault truth
    "SYSTEM_TIME": mav.MAVLINK_MSG_ID_SYSTEM_TIME,
    "GLOBAL_POSITION_INT": mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    "EKF_STATUS_REPORT": 193,  # ardupilotmega dialect: ArduPilot's estimator health
    "GPS_RAW_INT": mav.MAVLINK_MSG_ID_GPS_RAW_INT,  # the ArduPilot personality's SITL GPS
}
"""Messages the vehicle can stream, by MAVLink name."""


def check_streamable(names: Iterable[str]) -> None:
    """Raise ValueError naming each of ``names`` that is not in :data:`STREAMABLE`."""
    unknown = sorted(set(names) - set(STREAMABLE))
    if unknown:
        raise ValueError(f"cannot stream {', '.join(unknown)}; streamable: {', '.join(STREAMABLE)}")


class Px4Main(IntEnum):
    """PX4 main modes (``PX4_CUSTOM_MAIN_MODE_*``)."""

    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7
    RATTITUDE = 8
    SIMPLE = 9
    TERMINATION = 10


class Px4AutoSub(IntEnum):
    """PX4 sub modes of AUTO (``PX4_CUSTOM_SUB_MODE_AUTO_*``)."""

    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6
    FOLLOW_TARGET = 8
    PRECLAND = 9


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's custom_mode word: main mode in byte 2, sub mode in byte 3."""
    return (main << 16) | (sub << 24)


def px4_main_sub(custom_mode: int) -> tuple[int, int]:
    """(main, sub) of a PX4 custom_mode word; the inverse of :func:`px4_custom_mode`."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


class CopterMode(IntEnum):
    """ArduPilot Copter flight mode numbers; the names are pymavlink's (``mode_mapping_acm``)."""

    STABILIZE = 0
    ACRO = 1
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    CIRCLE = 7
    LAND = 9
    DRIFT = 11
    SPORT = 13
    FLIP = 14
    AUTOTUNE = 15
    POSHOLD = 16
    BRAKE = 17
    THROW = 18
    AVOID_ADSB = 19
    GUIDED_NOGPS = 20
    SMART_RTL = 21
    FLOWHOLD = 22
    FOLLOW = 23
    ZIGZAG = 24
    SYSTEMID = 25
    AUTOROTATE = 26
    AUTO_RTL = 27
    TURTLE = 28


def number_name(numbers: type[IntEnum], value: int) -> str | None:
    """The name ``value`` has in ``numbers`` (e.g. ``CopterMode``), or None if it has none."""
    try:
        return numbers(value).name
    except ValueError:
        return None


IGNORE_POSITION = (
    mav.POSITION_TARGET_TYPEMASK_X_IGNORE
    | mav.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | mav.POSITION_TARGET_TYPEMASK_Z_IGNORE
)
IGNORE_VELOCITY = (
    mav.POSITION_TARGET_TYPEMASK_VX_IGNORE
    | mav.POSITION_TARGET_TYPEMASK_VY_IGNORE
    | mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE
)
IGNORE_ACCELERATION = (
    mav.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mav.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE
)
FORCE_SETPOINT = mav.POSITION_TARGET_TYPEMASK_FORCE_SET
IGNORE_YAW = mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE
IGNORE_YAW_RATE = mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
TYPE_MASK_VELOCITY = IGNORE_POSITION | IGNORE_ACCELERATION | IGNORE_YAW | IGNORE_YAW_RATE  # 3527
TYPE_MASK_VELOCITY_YAW = TYPE_MASK_VELOCITY & ~IGNORE_YAW  # 2503
TYPE_MASK_VELOCITY_YAW_RATE = TYPE_MASK_VELOCITY & ~IGNORE_YAW_RATE  # 1479


def sensor_bits(names: Iterable[str], present: int = -1) -> int:
    """MAV_SYS_STATUS_SENSOR bits of ``names`` (without the MAV_SYS_STATUS_SENSOR_ prefix);
    a ValueError names an unknown sensor or one not in the ``present`` mask."""
    bits = 0
    for name in names:
        value = getattr(mav, f"MAV_SYS_STATUS_SENSOR_{name}", None)
        if value is None or not value & present:
            known = [
                e.name.removeprefix("MAV_SYS_STATUS_SENSOR_")
                for v, e in mav.enums["MAV_SYS_STATUS_SENSOR"].items()
                if v & present and v & (v - 1) == 0 and not e.name.endswith("ENUM_END")
            ]
            raise ValueError(f"unknown sensor {name!r}; known: {', '.join(known)}")
        bits |= value
    return bits


def packet_message_id(packet: bytes) -> int | None:
    """The MAVLink message id of the frame ``packet`` starts with, from its header (None if it
    does not start with a MAVLink 1 or 2 frame header)."""
    if len(packet) >= 10 and packet[0] == 0xFD:
        return packet[7] | packet[8] << 8 | packet[9] << 16
    if len(packet) >= 6 and packet[0] == 0xFE:
        return packet[5]
    return None
