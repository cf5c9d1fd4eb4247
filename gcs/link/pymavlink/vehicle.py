"""The pymavlink backend's vehicle facade: one connection shared by telemetry, action, offboard.

    vehicle = await PymavlinkVehicle.connect("udpin://0.0.0.0:14540", settings.link)
    await vehicle.action.arm()
    async for alt in vehicle.telemetry.altitude(): ...

Use :func:`gcs.link.connect` to pick the backend from ``settings.link.backend``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from types import TracebackType
from typing import Any

from core.settings import LinkSettings
from gcs.link.bus import MessageBus
from gcs.link.connection import LinkError, LinkStats, MavlinkConnection, PacketTap
from gcs.link.images import ImageMessages
from gcs.link.modes import Autopilot, autopilot_of
from gcs.link.pymavlink.action import PymavlinkAction
from gcs.link.pymavlink.cameras import pymavlink_cameras
from gcs.link.pymavlink.offboard import PymavlinkOffboard
from gcs.link.pymavlink.setup import PymavlinkSetup
from gcs.link.pymavlink.signing_setup import establish_signing
from gcs.link.pymavlink.telemetry import PymavlinkTelemetry
from gcs.link.signing import link_signing_key
from gcs.link.sim_truth import SimTruth


class PymavlinkVehicle:
    """A connected vehicle over pymavlink (PX4 or ArduPilot Copter)."""

    def __init__(
        self,
        conn: MavlinkConnection,
        autopilot: Autopilot,
        *,
        setpoint_rate_hz: float,
        command_timeout_s: float,
    ) -> None:
        self.url = conn.url
        self.autopilot = autopilot
        self.connection = conn
        self.raw: MessageBus = conn.bus
        self.telemetry = PymavlinkTelemetry(conn.bus)
        self.truth = SimTruth(conn.bus)
        self.images = ImageMessages(conn.bus)
        self.action = PymavlinkAction(conn, autopilot, timeout_s=command_timeout_s)
        self.offboard = PymavlinkOffboard(conn, autopilot, self.action, rate_hz=setpoint_rate_hz)
        self.action.on_left_offboard = self.offboard.halt
        self.setup = PymavlinkSetup(conn, timeout_s=command_timeout_s)
        self.cameras = pymavlink_cameras(conn)

    @classmethod
    async def connect(
        cls,
        url: str | None = None,
        settings: LinkSettings | None = None,
        *,
        tap: PacketTap | None = None,
        setpoint_rate_hz: float = 20.0,
        command_timeout_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> PymavlinkVehicle:
        """Open ``url`` (default ``settings.url``), wait for the target's HEARTBEAT.

        Raises :class:`NoHeartbeatError` (what was seen instead) after
        ``settings.heartbeat_timeout_s``, LinkError for an autopilot that is neither PX4 nor
        ArduPilot, LinkUrlError/TransportError/SigningKeyError for bad settings, and
        SigningRefused when the vehicle does not sign with ``signing_key_file``'s key
        (``signing_setup``: given to it first, see ``signing_setup.py``).
        """
        s = settings or LinkSettings()
        key = link_signing_key(s)
        handshake = key is not None and s.signing_key_file is not None
        conn = await MavlinkConnection.open(
            url or s.url,
            target_system=s.target_system,
            target_component=s.target_component,
            own_system=s.own_system,
            own_component=s.own_component,
            signing_key=None if handshake else key,
            relock_after_s=s.heartbeat_timeout_s,
            clock=clock,
            camera_components=s.camera_components,
        )
        if tap is not None:
            conn.add_tap(tap)
        try:
            hb = await conn.wait_heartbeat(s.heartbeat_timeout_s)
            if handshake:
                assert key is not None and s.signing_key_file is not None
                source = f"link.signing_key_file {s.signing_key_file!r}"
                await establish_signing(conn, key, s.signing_setup, s.heartbeat_timeout_s, source)
            try:
                autopilot = autopilot_of(hb.autopilot)
            except ValueError as err:
                raise LinkError(f"{conn.url}: {err}") from None
        except BaseException:
            await conn.close()
            raise
        return cls(
            conn, autopilot, setpoint_rate_hz=setpoint_rate_hz, command_timeout_s=command_timeout_s
        )

    @property
    def stats(self) -> LinkStats:
        return self.connection.stats

    @property
    def raw_sender(self) -> Callable[[Any], object]:
        """Sends a pymavlink message to the target on this link."""
        return self.connection.send

    async def close(self) -> None:
        """Stop offboard streaming (without a mode change) and close the link."""
        await self.offboard.halt()
        await self.connection.close()

    async def __aenter__(self) -> PymavlinkVehicle:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.close()
