"""Cameras service of the mavsdk backend: camera discovery (``gcs.link.camera_discovery``) over
the raw bus (camera heartbeats, the answers) and MavlinkDirect (the requests)."""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.plugins.mavlink_direct import MavlinkMessage
from pymavlink.dialects.v20 import common as mav

from gcs.link.bus import MessageBus
from gcs.link.camera_discovery import CameraDiscovery


class CameraHeartbeats:
    """Which of the target system's ``camera_components`` sent a HEARTBEAT on ``bus``."""

    def __init__(self, bus: MessageBus, target_system: int, camera_components: Iterable[int]):
        self._target_system = target_system
        self._components = frozenset(camera_components)
        self._seen: set[int] = set()
        bus.add_listener("HEARTBEAT", self._on_heartbeat)

    def _on_heartbeat(self, msg: Any) -> None:  # a pymavlink HEARTBEAT
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if sender[0] == self._target_system and sender[1] in self._components:
            self._seen.add(sender[1])

    def announced(self) -> list[int]:
        return sorted(self._seen)


def mavsdk_cameras(
    bus: MessageBus,
    direct: MavlinkDirectAsync,
    target_system: int,
    camera_components: Iterable[int],
) -> CameraDiscovery:
    heartbeats = CameraHeartbeats(bus, target_system, camera_components)

    async def request(component: int, confirmation: int) -> None:
        fields = {
            "target_system": target_system,
            "target_component": component,
            "command": mav.MAV_CMD_REQUEST_MESSAGE,
            "confirmation": confirmation,
            "param1": mav.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION,
            **{f"param{i}": 0.0 for i in range(2, 8)},
        }
        message = MavlinkMessage("COMMAND_LONG", 0, 0, target_system, component, json.dumps(fields))
        await direct.send_message(message)

    return CameraDiscovery(bus, heartbeats.announced, request)
