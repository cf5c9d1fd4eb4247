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
import contextlib
import json
import logging
import math
import time
from collections import deque
from collections.abc import AsyncIterator, Callable
from types import TracebackType
from typing import Any, TypeVar

from mavsdk.asyncio import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.autopilot import Autopilot as MavsdkAutopilot
from mavsdk.logging import LogLevel, log_subscribe
from mavsdk.plugins.action import ActionError, ActionResult
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
from mavsdk.plugins.offboard import OffboardError as MavsdkOffboardError
from mavsdk.plugins.offboard import VelocityBodyYawspeed, VelocityNedYaw
from mavsdk.plugins.telemetry import Telemetry
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.mavlink.frames import flip, flip_euler, yaw_ned_to_world, yaw_world_to_ned
from core.settings import LinkSettings
from gcs.link.api import (
    HOLD,
    Altitude,
    AltitudeSource,
    Attitude,
    CommandDenied,
    CommandTimeout,
    DistanceSensor,
    Imu,
    LandedState,
    LocalPosition,
    OffboardError,
    StatusText,
    VehicleStatus,
    VelocitySetpoint,
    VerticalSpeed,
)
from gcs.link.bus import DropOldestQueue, MessageBus, converted_items
from gcs.link.commands import STATUSTEXT_GRACE_S, command_name, result_name
from gcs.link.connection import LinkError, LinkStats, NoHeartbeatError, PacketTap
from gcs.link.images import ImageMessages
from gcs.link.modes import Autopilot, mode_command_params
from gcs.link.setup import message_id
from gcs.link.sim_truth import SimTruth

T = TypeVar("T")
QUEUE_SIZE = 8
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


_FLIGHT_MODES = {  # mavsdk FlightMode name -> neutral name (modes.py)
    "READY": "ready",
    "TAKEOFF": "takeoff",
    "HOLD": "hold",
    "MISSION": "mission",
    "RETURN_TO_LAUNCH": "rtl",
    "LAND": "land",
    "OFFBOARD": "offboard",
    "MANUAL": "manual",
    "ALTCTL": "altitude",
    "POSCTL": "position",
    "STABILIZED": "stabilized",
}


def _neutral_mode(flight_mode: Any) -> str:
    return _FLIGHT_MODES.get(flight_mode.name, f"mavsdk:{flight_mode.name.lower()}")


class _Subscriptions:
    """mavsdk callback subscriptions delivered into bounded queues on the event loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop

    async def stream(
        self, plugin: Any, topic: str, convert: Callable[[Any], T | None], maxsize: int = QUEUE_SIZE
    ) -> AsyncIterator[T]:
        q: DropOldestQueue[Any] = DropOldestQueue(maxsize)
        handle = getattr(plugin, f"subscribe_{topic}")(
            lambda data, _ud: self._loop.call_soon_threadsafe(q.put_nowait, data)
        )
        try:
            async for sample in converted_items(q, convert):
                yield sample
        finally:
            getattr(plugin, f"unsubscribe_{topic}")(handle)


class MavsdkTelemetry:
    """The :class:`gcs.link.api.Telemetry` service on mavsdk's Telemetry plugin."""

    def __init__(
        self,
        plugin: Telemetry,
        subs: _Subscriptions,
        clock: Callable[[], float],
        status: Callable[[str], VehicleStatus],
    ) -> None:
        self._p, self._subs, self._clock, self._status = plugin, subs, clock, status
        self._rates_body_rad_s = (math.nan, math.nan, math.nan)
        self._rates_handle = plugin.subscribe_attitude_angular_velocity_body(self._on_rates)

    def _on_rates(self, data: Any, _ud: Any) -> None:  # mavsdk thread; a tuple swap is atomic
        self._rates_body_rad_s = flip(data.roll_rad_s, data.pitch_rad_s, data.yaw_rad_s)

    def close(self) -> None:
        self._p.unsubscribe_attitude_angular_velocity_body(self._rates_handle)

    def altitude(self, source: AltitudeSource = "altitude") -> AsyncIterator[Altitude]:
        c = self._clock
        if source == "altitude":
            return self._subs.stream(
                self._p,
                "altitude",
                lambda a: Altitude(c(), None, float(a.altitude_local_m), "altitude"),
            )
        if source == "local_position":
            return self._subs.stream(
                self._p,
                "position_velocity_ned",
                lambda pv: Altitude(c(), None, -float(pv.position.down_m), "local_position"),
            )
        if source == "global_position":
            return self._subs.stream(
                self._p,
                "position",
                lambda p: Altitude(c(), None, float(p.relative_altitude_m), "global_position"),
            )
        if source == "distance_sensor":
            return self._subs.stream(
                self._p,
                "distance_sensor",
                lambda d: Altitude(c(), None, float(d.current_distance_m), "distance_sensor"),
            )
        raise ValueError(f"unknown altitude source {source!r}")

    def local_position(self) -> AsyncIterator[LocalPosition]:
        c = self._clock
        return self._subs.stream(
            self._p,
            "position_velocity_ned",
            lambda pv: LocalPosition(
                c(),
                None,
                flip(pv.position.north_m, pv.position.east_m, pv.position.down_m),
                flip(pv.velocity.north_m_s, pv.velocity.east_m_s, pv.velocity.down_m_s),
            ),
        )

    def vertical_speed(self, source: str = "LOCAL_POSITION_NED") -> AsyncIterator[VerticalSpeed]:
        """mavsdk's position_velocity_ned whatever ``source`` names (it picks the message)."""
        c = self._clock
        return self._subs.stream(
            self._p,
            "position_velocity_ned",
            lambda pv: VerticalSpeed(c(), None, -float(pv.velocity.down_m_s)),
        )

    def attitude(self) -> AsyncIterator[Attitude]:
        def convert(e: Any) -> Attitude:
            roll, pitch, yaw = flip_euler(
                *(math.radians(a) for a in (e.roll_deg, e.pitch_deg, e.yaw_deg))
            )
            return Attitude(
                self._clock(), e.timestamp_us * 1e-6, roll, pitch, yaw, self._rates_body_rad_s
            )

        return self._subs.stream(self._p, "attitude_euler", convert)

    def imu(self) -> AsyncIterator[Imu]:
        def convert(m: Any) -> Imu:
            a, w = m.acceleration_frd, m.angular_velocity_frd
            return Imu(
                self._clock(),
                m.timestamp_us * 1e-6,
                flip(a.forward_m_s2, a.right_m_s2, a.down_m_s2),
                flip(w.forward_rad_s, w.right_rad_s, w.down_rad_s),
            )

        return self._subs.stream(self._p, "imu", convert)

    def distance_sensor(self) -> AsyncIterator[DistanceSensor]:
        c = self._clock
        return self._subs.stream(
            self._p,
            "distance_sensor",
            lambda d: DistanceSensor(
                c(),
                None,
                float(d.current_distance_m),
                float(d.minimum_distance_m),
                float(d.maximum_distance_m),
            ),
        )

    def landed_state(self) -> AsyncIterator[LandedState]:
        return self._subs.stream(
            self._p,
            "landed_state",
            lambda s: LandedState.__members__.get(s.name, LandedState.UNDEFINED),
        )

    def status_text(self) -> AsyncIterator[StatusText]:
        c = self._clock  # mavsdk StatusTextType counts up from DEBUG; MAV_SEVERITY counts down
        return self._subs.stream(
            self._p, "status_text", lambda s: StatusText(c(), 7 - int(s.type), s.text)
        )

    def status(self) -> AsyncIterator[VehicleStatus]:
        return self._subs.stream(self._p, "flight_mode", lambda m: self._status(_neutral_mode(m)))


def _fields(msg: MavlinkMessage) -> dict[str, Any]:
    return json.loads(msg.fields_json) if msg.fields_json else {}


class MavsdkAction:
    """The :class:`gcs.link.api.Action` service on mavsdk's Action plugin (+ MavlinkDirect for
    DO_SET_MODE with the numbers of ``modes.py``)."""

    def __init__(
        self,
        action: ActionAsync,
        direct: MavlinkDirectAsync,
        target: tuple[int, int],
        texts: deque[tuple[float, str]],
        clock: Callable[[], float],
    ) -> None:
        self._action, self._direct, self._target = action, direct, target
        self._texts, self._clock = texts, clock

    async def _quote(self, since_s: float) -> str | None:
        deadline = self._clock() + STATUSTEXT_GRACE_S
        while True:
            recent = [text for t, text in self._texts if t >= since_s]
            if recent or self._clock() >= deadline:
                return recent[-1] if recent else None
            await asyncio.sleep(0.02)

    async def _run(self, name: str, call: Callable[[], Any]) -> None:
        t0 = self._clock()
        try:
            await call()
        except ActionError as err:
            text = await self._quote(t0)
            said = f"vehicle said: {text!r}" if text else "the vehicle sent no STATUSTEXT"
            result = err.result.name
            cls = CommandTimeout if err.result == ActionResult.TIMEOUT else CommandDenied
            raise cls(
                f"{name} refused with {result} ({said})",
                command=name,
                result=result,
                status_text=text,
            ) from None

    async def arm(self) -> None:
        await self._run("arm", self._action.arm)

    async def disarm(self) -> None:
        await self._run("disarm", self._action.disarm)

    async def takeoff(self, altitude_m: float) -> None:
        if not altitude_m > 0.0:
            raise ValueError(f"take-off altitude must be > 0 m, got {altitude_m}")
        await self._run(
            "set_takeoff_altitude", lambda: self._action.set_takeoff_altitude(altitude_m)
        )
        await self._run("takeoff", self._action.takeoff)

    async def land(self) -> None:
        await self._run("land", self._action.land)

    async def set_mode(self, name: str) -> None:
        p1, p2, p3 = mode_command_params(Autopilot.PX4, name)
        fields = {
            "target_system": self._target[0],
            "target_component": self._target[1],
            "command": mavlink.MAV_CMD_DO_SET_MODE,
            "confirmation": 0,
            "param1": p1,
            "param2": p2,
            "param3": p3,
            "param4": 0,
            "param5": 0,
            "param6": 0,
            "param7": 0,
        }
        t0 = self._clock()
        ack = await self._direct.send_command(
            MavlinkMessage(
                "COMMAND_LONG", 0, 0, self._target[0], self._target[1], json.dumps(fields)
            )
        )
        cmd = command_name(mavlink.MAV_CMD_DO_SET_MODE)
        result = _fields(ack).get("result") if ack is not None else None
        if result is None:
            raise CommandTimeout(
                f"{cmd}: no COMMAND_ACK from system {self._target[0]}",
                command=cmd,
                result=None,
                status_text=await self._quote(t0),
            )
        if result != mavlink.MAV_RESULT_ACCEPTED:
            text = await self._quote(t0)
            said = f"vehicle said: {text!r}" if text else "the vehicle sent no STATUSTEXT"
            raise CommandDenied(
                f"{cmd} refused with {result_name(result)} ({said})",
                command=cmd,
                result=result_name(result),
                status_text=text,
            )


class MavsdkSetup:
    """The :class:`gcs.link.api.Setup` service over MavlinkDirect (PX4: no data-stream groups)."""

    def __init__(self, direct: MavlinkDirectAsync, target: tuple[int, int]) -> None:
        self._direct, self._target = direct, target

    async def _command(self, command: int, *params: float) -> None:
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        fields = {
            "target_system": self._target[0],
            "target_component": self._target[1],
            "command": command,
            "confirmation": 0,
            **{f"param{i + 1}": v for i, v in enumerate(p)},
        }
        ack = await self._direct.send_command(
            MavlinkMessage(
                "COMMAND_LONG", 0, 0, self._target[0], self._target[1], json.dumps(fields)
            )
        )
        name = command_name(command)
        result = _fields(ack).get("result") if ack is not None else None
        if result is None:
            raise CommandTimeout(
                f"{name}: no COMMAND_ACK", command=name, result=None, status_text=None
            )
        if result != mavlink.MAV_RESULT_ACCEPTED:
            raise CommandDenied(
                f"{name} refused with {result_name(result)}",
                command=name,
                result=result_name(result),
                status_text=None,
            )

    async def set_message_interval(self, name: str, rate_hz: float) -> None:
        interval_us = -1.0 if rate_hz <= 0.0 else 1e6 / rate_hz
        await self._command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, message_id(name), interval_us)

    async def request_message(self, name: str) -> None:
        await self._command(mavlink.MAV_CMD_REQUEST_MESSAGE, message_id(name))

    def request_data_stream(self, name: str, rate_hz: float) -> bool:
        return False  # ArduPilot's stream groups: the mavsdk backend flies PX4 only

    def set_gps_global_origin(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        fields = {
            "target_system": self._target[0],
            "latitude": round(lat_deg * 1e7),
            "longitude": round(lon_deg * 1e7),
            "altitude": round(alt_amsl_m * 1000.0),
            "time_usec": int(time.time() * 1e6),
        }
        msg = MavlinkMessage("SET_GPS_GLOBAL_ORIGIN", 0, 0, self._target[0], 0, json.dumps(fields))
        asyncio.get_running_loop().create_task(self._direct.send_message(msg))

    async def get_param(self, name: str) -> float:
        raise CommandDenied(
            f"parameter read of {name}: not available on the mavsdk backend",
            command=f"PARAM_REQUEST_READ {name}",
            result="UNSUPPORTED",
            status_text=None,
        )


class MavsdkOffboard:
    """The :class:`gcs.link.api.Offboard` service on mavsdk's Offboard plugin."""

    def __init__(
        self,
        offboard: OffboardAsync,
        yaw_rad: Callable[[], float],
        mode: Callable[[], str],
        clock: Callable[[], float],
        *,
        last_text: Callable[[], str | None],
        stale_after_s: float = 0.5,
        warmup_s: float = 1.2,
    ) -> None:
        self._o, self._yaw_rad, self._mode, self._clock = offboard, yaw_rad, mode, clock
        self._last_text = last_text
        self._stale_after_s = stale_after_s
        self._warmup_s = warmup_s
        self._hold_yaw_rad = 0.0
        self._set_s = 0.0
        self._task: asyncio.Task[None] | None = None
        self.left_mode: str | None = None

    @property
    def is_active(self) -> bool:
        return self._task is not None and not self._task.done()

    async def _send(self, sp: VelocitySetpoint) -> None:
        """World z-up setpoint -> mavsdk NED (absolute yaw) or body (yaw rate) velocity."""
        vn, ve, vd = flip(sp.vx_m_s, sp.vy_m_s, sp.vz_m_s)
        if sp.yaw_rate_rad_s is None:
            yaw_world = self._hold_yaw_rad if sp.yaw_rad is None else sp.yaw_rad
            await self._o.set_velocity_ned(
                VelocityNedYaw(vn, ve, vd, math.degrees(yaw_world_to_ned(yaw_world)))
            )
            return
        psi = yaw_world_to_ned(self._yaw_rad())  # NED heading: rotate north/east into forward/right
        fwd = math.cos(psi) * vn + math.sin(psi) * ve
        right = -math.sin(psi) * vn + math.cos(psi) * ve
        await self._o.set_velocity_body(
            VelocityBodyYawspeed(fwd, right, vd, math.degrees(yaw_world_to_ned(sp.yaw_rate_rad_s)))
        )

    async def start(self, initial: VelocitySetpoint = HOLD) -> None:
        if self.is_active:
            return
        self._hold_yaw_rad, self.left_mode = self._yaw_rad(), None
        await self._send(initial)  # mavsdk resends it at 20 Hz from now on
        await asyncio.sleep(self._warmup_s)  # PX4 wants setpoints flowing before OFFBOARD
        try:
            await self._o.start()
        except MavsdkOffboardError as err:
            text = self._last_text()
            said = f" (vehicle said: {text!r})" if text else ""
            raise OffboardError(f"offboard start refused: {err.result.name}{said}") from None
        self._set_s = self._clock()
        self._task = asyncio.get_running_loop().create_task(self._watch(), name="offboard-watch")

    async def set_velocity(self, setpoint: VelocitySetpoint) -> None:
        if not self.is_active:
            why = f" (the vehicle switched to {self.left_mode!r})" if self.left_mode else ""
            raise OffboardError(f"offboard is not active{why}; call offboard.start() first")
        self._set_s = self._clock()
        await self._send(setpoint)

    async def stop(self) -> None:
        was_active = self.is_active
        await self.cancel()
        if was_active:
            with contextlib.suppress(MavsdkOffboardError):
                await self._o.stop()  # mavsdk switches PX4 to hold

    async def cancel(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None

    async def _watch(self) -> None:
        entered, stale_sent = False, False
        while True:
            await asyncio.sleep(0.05)
            mode = self._mode()
            if mode == "offboard":
                entered = True
            elif entered:
                self.left_mode = mode
                return
            stale = self._clock() - self._set_s > self._stale_after_s
            if stale and not stale_sent:
                await self._send(HOLD)
            stale_sent = stale


class MavsdkVehicle:
    """A connected PX4 vehicle over mavsdk."""

    def __init__(
        self,
        url: str,
        sdk: Mavsdk,
        system: Any,
        target: tuple[int, int],
        clock: Callable[[], float],
    ) -> None:
        self.url = url
        self.autopilot = Autopilot.PX4
        self._sdk, self._clock = sdk, clock
        self._loop = asyncio.get_running_loop()
        subs = _Subscriptions(self._loop)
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
        self._mode = _neutral_mode(mode)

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
        fields = _fields(m)
        try:
            msg = cls(**{name: _wire(fields[name]) for name in cls.fieldnames})
        except (KeyError, TypeError, ValueError):
            self._stats.malformed += 1
            return
        self._stats.accepted += 1
        sender = (m.system_id, m.component_id)
        # MavlinkDirect does not give the sequence number: each sender's re-encoded packets
        # are numbered consecutively (so the .tlog shows no false loss, and no real one)
        seq = self._repack_seq.get(sender, 0)
        self._repack_seq[sender] = (seq + 1) % 256
        self._repack.srcSystem, self._repack.srcComponent = sender
        self._repack.seq = seq
        packet = bytes(msg.pack(self._repack))  # also sets the header fields of msg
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
        if setpoint_rate_hz < 2.0:
            raise ValueError(f"offboard setpoint rate must be >= 2 Hz, got {setpoint_rate_hz}")
        if setpoint_rate_hz > MAVSDK_SETPOINT_RATE_HZ:
            _LOG.info(
                "mavsdk resends setpoints at %g Hz, not the %g Hz asked for; the mission still "
                "sends one per frame",
                MAVSDK_SETPOINT_RATE_HZ,
                setpoint_rate_hz,
            )
        s = settings or LinkSettings()
        if s.signing_key_hex:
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
            kind = await system.autopilot_type()
            if kind != MavsdkAutopilot.PX4:
                raise LinkError(
                    f"{url}: the mavsdk backend flies PX4 only, the vehicle is "
                    f"{kind.name}; use link.backend: pymavlink"
                )
        except BaseException:
            sdk.destroy()
            raise
        vehicle = cls(url, sdk, system, (s.target_system, s.target_component), clock)
        if tap is not None:
            vehicle._taps.append(tap)
        return vehicle

    @property
    def stats(self) -> LinkStats:
        return self._stats

    async def close(self) -> None:
        await self.offboard.cancel()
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


def _wire(value: Any) -> Any:
    """JSON field -> what the pymavlink constructor takes (text stays str, packed as bytes)."""
    return value.encode("latin-1") if isinstance(value, str) else value
