"""The companion camera link of ``gcs fly --camera-url``: a second MAVLink connection to the
camera component (system ``link.target_system``, component 100) whose image stream and
simulator truth are published on the vehicle's message bus (``vehicle.raw``). The vehicle's
``images`` and ``truth`` services read that bus, so the frame pump, SLAM and scoring get the
companion's frames and truth exactly as from a camera on the autopilot's own link (one
SIM_STATE conversion: :mod:`gcs.link.sim_truth`). The autopilot is still commanded over
``--url``.

Only the image protocol and the truth messages are handed on: the camera's HEARTBEAT must
never reach the offboard service (it would read as a mode change of the autopilot).
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.settings import LinkSettings
from gcs.link.bus import MessageBus
from gcs.link.connection import IMAGE_MESSAGES, MavlinkConnection, PacketTap
from gcs.link.sim_truth import TRUTH_MESSAGES

CAMERA_COMPONENT = mavlink.MAV_COMP_ID_CAMERA  # 100: the SLAM camera

FORWARDED = IMAGE_MESSAGES | TRUTH_MESSAGES
"""Message types taken from the camera link."""


class CameraLink:
    """Open with :meth:`open`; ``connection.stats`` counts what the camera link received."""

    def __init__(self, connection: MavlinkConnection, into: MessageBus) -> None:
        self.connection = connection
        self._into = into
        for name in FORWARDED:
            connection.bus.add_listener(name, self._forward)

    def _forward(self, msg: Any) -> None:
        self._into.publish(msg)

    @classmethod
    async def open(
        cls, url: str, link: LinkSettings, into: MessageBus, tap: PacketTap | None = None
    ) -> CameraLink:
        """Listen on ``url`` for the camera component of ``link.target_system``; publish its
        images and truth on ``into`` (the vehicle's ``raw`` bus)."""
        conn = await MavlinkConnection.open(
            url,
            target_system=link.target_system,
            target_component=CAMERA_COMPONENT,
            own_system=link.own_system,
            own_component=link.own_component,
            camera_components=link.camera_components,
            relock_after_s=link.heartbeat_timeout_s,
        )
        if tap is not None:
            conn.add_tap(tap)
        return cls(conn, into)

    async def close(self) -> None:
        await self.connection.close()
