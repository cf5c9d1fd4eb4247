"""The vehicle facade implemented with mavsdk 4.x (Telemetry, Action, Offboard, MavlinkDirect),
for PX4 vehicles (``settings.link.backend = "mavsdk"``).

Same interface and units as the pymavlink backend (``api.py``). mavsdk calls back from its own
threads; every callback is handed to the event loop with ``call_soon_threadsafe`` into a
bounded drop-oldest queue. mavsdk resends the newest offboard setpoint at 20 Hz by itself; the
link's watchdog replaces a setpoint older than ``stale_after_s`` by zero velocity, as in the
pymavlink backend. ``raw`` is a :class:`MessageBus` of pymavlink messages rebuilt from
MavlinkDirect's JSON; the packet tap (tlog) gets those re-encoded (received messages only:
mavsdk does not show what it sends).
"""

from __future__ import annotations

import asyncio
import logging
import math
import struct
import time
from collections import deque
from collections.abc import Callable, Iterable
from types import TracebackType
from typing import Any

from mavsdk.asyncio import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.system import System
from mavsdk.autopilot import Autopilot as MavsdkAutopilot
from mavsdk.logging import LogLevel, log_subscribe
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
from mavsdk.plugins.telemetry import Telemetry
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.mavlink.frames import yaw_ned_to_world
from core.settings import LinkSettings
from gcs.link.api import (
    VehicleStatus,
)
from gcs.link.bus import MessageBus
from gcs.link.connection import LinkError, LinkStats, NoHeartbeatError, PacketTap
from gcs.link.images import ImageMessages
from gcs.link.mavsdk.action import MavsdkAction
from gcs.link.mavsdk.cameras import mavsdk_cameras
from gcs.link.mavsdk.direct import direct_message, json_fields, wire_value
from gcs.link.mavsdk.offboard import MavsdkOffboard
from gcs.link.mavsdk.setup import MavsdkSetup
from gcs.link.mavsdk.telemetry import MavsdkTelemetry, Subscriptions, neutral_mode
from gcs.link.modes import Autopilot
from gcs.link.offboard_rules import check_setpoint_rate
from gcs.link.sim_truth import SimTruth

MAVSDK_SETPOINT_RATE_HZ = 20.0
"""mavsdk's Offboard plugin resends the newest setpoint at this rate (fixed in mavsdk)."""
_LOG = logging.getLogger("mavsdk")
_LOG_LEVELS = {
    LogLevel.DEBUG: logging.DEBUG,
    LogLevel.INFO: logging.INFO,
    LogLevel.WARN: logging.WARNING,
    LogLevel.ERROR: logging.ERROR,
}


def _route_mavsdk_log(level: LogLevel, message: str, file: str | None, line: int) -> bool:
    """mavsdk's log lines into Python logging (logger "mavsdk") instead of stdout."""
    _LOG.log(_LOG_LEVELS.get(level, logging.INFO), "%s (%s:%d)", message, file, line)
    return True


AUTOPILOT_KIND_WAIT_S = 2.5
"""How long [s] to look for the autopilot's kind: over two 1 Hz heartbeat periods."""


async def _autopilot_kind(system: System) -> MavsdkAutopilot:
    """The system's autopilot kind. mavsdk takes it from the newest heartbeat of any of its
    components, so a camera's (MAV_AUTOPILOT_INVALID) makes it GENERIC until the autopilot's
    next one: look again until PX4 or ArduPilot shows, for ``AUTOPILOT_KIND_WAIT_S``."""
    loop = asyncio.get_running_loop()
    end_s = loop.time() + AUTOPILOT_KIND_WAIT_S
    kind = await system.autopilot_type()
    while kind not in (MavsdkAutopilot.PX4, MavsdkAutopilot.ARDUPILOT) and loop.time() < end_s:
        await asyncio.sleep(0.05)
        kind = await system.autopilot_type()
    return kind


class MavsdkVehicle:
    """A connected PX4 vehicle over mavsdk."""

    def __init__(
        self,
        url: str,
        sdk: Mavsdk,
        system: Any,
        target: tuple[int, int],
        clock: Callable[[], float],
        camera_components: Iterable[int] = (),
    ) -> None:
        self.url = url
        self.autopilot = Autopilot.PX4
        self._sdk, self._clock, self._target = sdk, clock, target
        self._loop = asyncio.get_running_loop()
        subs = Subscriptions(self._loop)
        self._telemetry_plugin = Telemetry(system._system)
        self._armed, self._mode, self._yaw_rad = False, "unknown", 0.0
        self._texts: deque[tuple[float, str]] = deque(maxlen=16)
        p = self._telemetry_plugin
        self._handles = [
            ("armed", p.subscribe_armed(self._on_armed)),
            ("flight_mode", p.subscribe_flight_mode(self._on_mode)),
            ("heading", p.subscribe_heading(self._on_heading)),
            ("status_text", p.subscribe_status_text(self._on_text)),
        ]
        self.telemetry = MavsdkTelemetry(p, subs, clock, self._status)
        self.action = MavsdkAction(
            ActionAsync(system), MavlinkDirectAsync(system), target, self._texts, clock
        )
        self.offboard = MavsdkOffboard(
            OffboardAsync(system),
            lambda: self._yaw_rad,
            lambda: self._mode,
            clock,
            last_text=lambda: self._texts[-1][1] if self._texts else None,
        )
        self.setup = MavsdkSetup(MavlinkDirectAsync(system), target)
        self.raw = MessageBus()
        self.cameras = mavsdk_cameras(
            self.raw, MavlinkDirectAsync(system), target[0], camera_components
        )
        self.truth = SimTruth(self.raw)
        self.images = ImageMessages(self.raw)
        self._stats = LinkStats()
        self._taps: list[PacketTap] = []
        self._repack = mavlink.MAVLink(None)
        self._repack_seq: dict[tuple[int, int], int] = {}  # per sender, for the tap
        self._direct = MavlinkDirect(system._system)
        self._raw_handle = self._direct.subscribe_message("", self._on_raw)

    # mavsdk threads -> state (single attribute assignments) or the loop
    def _on_armed(self, armed: bool, _ud: Any) -> None:
        self._armed = bool(armed)

    def _on_mode(self, mode: Any, _ud: Any) -> None:
        self._mode = neutral_mode(mode)

    def _on_heading(self, heading: Any, _ud: Any) -> None:
        self._yaw_rad = yaw_ned_to_world(math.radians(heading.heading_deg))

    def _on_text(self, text: Any, _ud: Any) -> None:
        self._loop.call_soon_threadsafe(self._texts.append, (self._clock(), text.text))

    def _on_raw(self, msg: MavlinkMessage, _ud: Any) -> None:
        self._loop.call_soon_threadsafe(self._publish_raw, msg, time.time())

    def _status(self, mode: str) -> VehicleStatus:
        return VehicleStatus(self._clock(), Autopilot.PX4, self._armed, mode, None)

    def _publish_raw(self, m: MavlinkMessage, unix_time_s: float) -> None:
        """MavlinkDirect JSON -> a pymavlink message on :attr:`raw` (and the taps)."""
        self._stats.packets_received += 1
        cls = getattr(mavlink, f"MAVLink_{m.message_name.lower()}_message", None)
        if cls is None:
            self._stats.unknown_id += 1
            return
        fields = json_fields(m)
        try:
            msg = cls(
                **{
                    name: wire_value(fields[name], kind)
                    for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True)
                }
            )
        except (KeyError, TypeError, ValueError):
            self._stats.malformed += 1
            return
        sender = (m.system_id, m.component_id)
        # MavlinkDirect does not give the sequence number: each sender's re-encoded packets
        # are numbered consecutively (so the .tlog shows no false loss, and no real one)
        seq = self._repack_seq.get(sender, 0)
        self._repack.srcSystem, self._repack.srcComponent = sender
        self._repack.seq = seq
        try:
            packet = bytes(msg.pack(self._repack))  # also sets the header fields of msg
        except struct.error:  # a value the field cannot hold: counted, never raised in the loop
            self._stats.malformed += 1
            return
        self._repack_seq[sender] = (seq + 1) % 256
        self._stats.accepted += 1
        msg._timestamp, msg.rx_time_s = unix_time_s, self._clock()
        for tap in self._taps:
            tap(packet, unix_time_s)
        self.raw.publish(msg)

    @classmethod
    async def connect(
        cls,
        url: str | None = None,
        settings: LinkSettings | None = None,
        *,
        tap: PacketTap | None = None,
        setpoint_rate_hz: float = MAVSDK_SETPOINT_RATE_HZ,
        command_timeout_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> MavsdkVehicle:
        """Add ``url`` to a mavsdk instance (own ids from ``settings``) and wait for the PX4
        autopilot ``settings.target_system`` (NoHeartbeatError / LinkError otherwise).

        ``setpoint_rate_hz`` and ``command_timeout_s`` are the pymavlink backend's knobs:
        mavsdk resends setpoints at its own 20 Hz and has its own command timeouts, so they
        are accepted for the same call and only checked (a rate below 2 Hz is refused as by
        the pymavlink backend; a faster one is logged as not applied)."""
        check_setpoint_rate(setpoint_rate_hz)
        if setpoint_rate_hz > MAVSDK_SETPOINT_RATE_HZ:
            _LOG.info(
                "mavsdk resends setpoints at %g Hz, not the %g Hz asked for; the mission still "
                "sends one per frame",
                MAVSDK_SETPOINT_RATE_HZ,
                setpoint_rate_hz,
            )
        s = settings or LinkSettings()
        if s.signing_key_hex or s.signing_key_file:
            raise LinkError(
                "MAVLink signing is not available with the mavsdk backend; "
                "use link.backend: pymavlink"
            )
        url = url or s.url
        log_subscribe(_route_mavsdk_log)
        sdk = Mavsdk(Configuration.create_manual(s.own_system, s.own_component, True))
        try:
            await sdk.add_any_connection(url)
            system = await sdk.first_autopilot(s.heartbeat_timeout_s)
            if system is None:
                ids = [await x.get_system_id() for x in await sdk.get_systems()]
                seen = f"saw systems {ids} without autopilot" if ids else "saw no system"
                raise NoHeartbeatError(
                    f"no HEARTBEAT from an autopilot on {url} within "
                    f"{s.heartbeat_timeout_s:.1f} s (mavsdk); {seen}"
                )
            sysid = await system.get_system_id()
            if sysid != s.target_system:
                raise NoHeartbeatError(
                    f"no HEARTBEAT from system {s.target_system} on {url} "
                    f"within {s.heartbeat_timeout_s:.1f} s (mavsdk); "
                    f"saw heartbeats from system {sysid} only"
                )
            kind = await _autopilot_kind(system)
            if kind != MavsdkAutopilot.PX4:
                raise LinkError(
                    f"{url}: the mavsdk backend flies PX4 only, the vehicle is "
                    f"{kind.name}; use link.backend: pymavlink"
                )
        except BaseException:
            sdk.destroy()
            raise
        target = (s.target_system, s.target_component)
        vehicle = cls(url, sdk, system, target, clock, s.camera_components)
        if tap is not None:
            vehicle._taps.append(tap)
        return vehicle

    @property
    def stats(self) -> LinkStats:
        return self._stats

    @property
    def raw_sender(self) -> Callable[[Any], object]:
        """Sends a pymavlink message to the target through MavlinkDirect (simulator-only
        notes such as FRAME_ACK, which paces the built-in SITL)."""
        return self._send_raw

    def _send_raw(self, msg: Any) -> None:
        self._direct.send_message(direct_message(msg, self._target))

    async def close(self) -> None:
        await self.offboard.halt()
        self._direct.unsubscribe_message(self._raw_handle)
        self.telemetry.close()
        for topic, handle in self._handles:
            getattr(self._telemetry_plugin, f"unsubscribe_{topic}")(handle)
        self._sdk.destroy()

    async def __aenter__(self) -> MavsdkVehicle:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.close()
