"""Setup service of the pymavlink backend: what a ground station does before it flies.

Stream rates (MAV_CMD_SET_MESSAGE_INTERVAL, and ArduPilot's older REQUEST_DATA_STREAM groups),
one-shot messages (MAV_CMD_REQUEST_MESSAGE), the EKF origin (SET_GPS_GLOBAL_ORIGIN) and
parameter reads. ArduPilot streams nothing but HEARTBEAT until a GCS asks; PX4 streams a
default set per link mode and takes SET_MESSAGE_INTERVAL on top.
"""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.connection import MavlinkConnection
from gcs.link.pymavlink.commands import send_command
from gcs.link.pymavlink.params import get_param

ARDUPILOT_STREAM_GROUPS: dict[str, int] = {
    "SYS_STATUS": mavlink.MAV_DATA_STREAM_EXTENDED_STATUS,
    "GPS_RAW_INT": mavlink.MAV_DATA_STREAM_EXTENDED_STATUS,
    "GLOBAL_POSITION_INT": mavlink.MAV_DATA_STREAM_POSITION,
    "LOCAL_POSITION_NED": mavlink.MAV_DATA_STREAM_POSITION,
    "ATTITUDE": mavlink.MAV_DATA_STREAM_EXTRA1,
    "VFR_HUD": mavlink.MAV_DATA_STREAM_EXTRA2,
    "DISTANCE_SENSOR": mavlink.MAV_DATA_STREAM_EXTRA3,
    "BATTERY_STATUS": mavlink.MAV_DATA_STREAM_EXTRA3,
    "EKF_STATUS_REPORT": mavlink.MAV_DATA_STREAM_EXTRA3,
    "RAW_IMU": mavlink.MAV_DATA_STREAM_RAW_SENSORS,
    "SCALED_PRESSURE": mavlink.MAV_DATA_STREAM_RAW_SENSORS,
}
"""ArduPilot's REQUEST_DATA_STREAM group of each message (GCS_MAVLink_Parameters.cpp, 4.7)."""


def message_id(name: str) -> int:
    """MAVLink message id of ``name`` (e.g. "ATTITUDE"); ValueError for an unknown name."""
    msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{name}", None)
    if msg_id is None:
        raise ValueError(f"unknown MAVLink message {name!r}")
    return int(msg_id)


class PymavlinkSetup:
    """The :class:`gcs.link.api.Setup` service over a :class:`MavlinkConnection`."""

    def __init__(self, conn: MavlinkConnection, timeout_s: float = 1.0) -> None:
        self._conn = conn
        self._timeout_s = timeout_s

    async def set_message_interval(self, name: str, rate_hz: float) -> None:
        """Ask for ``name`` at ``rate_hz`` (0: stop); raises CommandDenied / CommandTimeout."""
        interval_us = -1.0 if rate_hz <= 0.0 else 1e6 / rate_hz
        await send_command(
            self._conn,
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
            (float(message_id(name)), interval_us),
            timeout_s=self._timeout_s,
        )

    async def request_message(self, name: str) -> None:
        """Ask for one ``name`` now (MAV_CMD_REQUEST_MESSAGE)."""
        await send_command(
            self._conn,
            mavlink.MAV_CMD_REQUEST_MESSAGE,
            (float(message_id(name)),),
            timeout_s=self._timeout_s,
        )

    def request_data_stream(self, name: str, rate_hz: float) -> bool:
        """ArduPilot: start the REQUEST_DATA_STREAM group holding ``name`` at ``rate_hz``
        (no acknowledgement exists); False when ``name`` is in no group."""
        group = ARDUPILOT_STREAM_GROUPS.get(name)
        if group is None:
            return False
        c = self._conn
        c.send(
            c.mav.request_data_stream_encode(
                c.target_system, c.target_component, group, max(1, round(rate_hz)), 1
            )
        )
        return True

    def set_gps_global_origin(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        """SET_GPS_GLOBAL_ORIGIN: the EKF origin a vehicle without GPS needs (no ack exists)."""
        c = self._conn
        c.send(
            c.mav.set_gps_global_origin_encode(
                c.target_system,
                round(lat_deg * 1e7),
                round(lon_deg * 1e7),
                round(alt_amsl_m * 1000.0),
                int(time.time() * 1e6),
            )
        )

    async def get_param(self, name: str) -> float:
        return await get_param(self._conn, name, timeout_s=self._timeout_s)
