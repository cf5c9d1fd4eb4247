"""Cameras service of the pymavlink backend: camera discovery (``gcs.link.camera_discovery``)
over the connection (the camera components it counted heartbeats of, requests sent on it)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from gcs.link.camera_discovery import CameraDiscovery
from gcs.link.connection import MavlinkConnection


def announced_cameras(conn: MavlinkConnection) -> list[int]:
    """Camera components of the target system that sent a HEARTBEAT, lowest first."""
    seen = conn.stats.heartbeats
    return sorted(c for (s, c) in conn.camera_senders if seen[(s, c)] > 0)


def pymavlink_cameras(conn: MavlinkConnection) -> CameraDiscovery:
    async def request(component: int, confirmation: int) -> None:
        conn.send(
            conn.mav.command_long_encode(
                conn.target_system,
                component,
                mav.MAV_CMD_REQUEST_MESSAGE,
                confirmation,
                mav.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION,
                *([0.0] * 6),
            )
        )

    return CameraDiscovery(conn.bus, lambda: announced_cameras(conn), request)
