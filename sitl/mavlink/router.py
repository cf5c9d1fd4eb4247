"""Routes every decoded message to what handles it, obeying only messages for this vehicle.

A message with a ``target_system`` (``target_component``) other than ours or 0 is ignored and
counted; so are known messages the vehicle does not act on. Refused setpoints are counted and
explained by a STATUSTEXT at most every :data:`EXPLAIN_EVERY_S` per reason.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import PACING_MESSAGES
from sitl.mavlink.camera_component import CameraComponent
from sitl.mavlink.commands import CommandHandler
from sitl.mavlink.endpoint import Endpoint, Inbound
from sitl.mavlink.ftp import ftp_reply
from sitl.mavlink.params import ParamTable, decode_name
from sitl.mavlink.personality import Personality
from sitl.mavlink.setpoints import decode_velocity_setpoint
from sitl.mavlink.streams import STREAMABLE

EXPLAIN_EVERY_S = 5.0
KEY_REPLAY_TICKS = 60 * 100 * 1000
"""A new key's signing timestamp starts this far past the one given [10 us]: 1 minute."""
IGNORED_QUIETLY = frozenset({"HEARTBEAT", "SYSTEM_TIME", "PING", "RADIO_STATUS"})
"""Messages any GCS sends that need no answer from a vehicle."""


class Router:
    """Dispatch of inbound messages (simulation time from ``now``)."""

    def __init__(
        self,
        endpoint: Endpoint,
        personality: Personality,
        commands: CommandHandler,
        params: ParamTable,
        now: Callable[[], float],
        camera: CameraComponent | None = None,
        on_pacing: Callable[[str, int], None] | None = None,
    ) -> None:
        """``camera``: the camera component that answers commands addressed to it;
        ``on_pacing``: gets the name and value of the ground station's ``FRAME_ACK``,
        ``FRAME_NONE`` and ``FRAME_END`` (:mod:`sitl.pacing`; None: the messages are ignored)."""
        self.endpoint = endpoint
        self.camera = camera
        self.personality = personality
        self.commands = commands
        self.params = params
        self.now = now
        self._explained: dict[str, float] = {}
        self.on_pacing = on_pacing
        self._handlers: dict[str, Callable[[Inbound], None]] = {
            "COMMAND_LONG": commands.handle,
            "COMMAND_INT": commands.handle,
            "SET_POSITION_TARGET_LOCAL_NED": self._setpoint,
            "SET_MODE": self._set_mode,
            "PARAM_REQUEST_LIST": self._param_list,
            "PARAM_REQUEST_READ": self._param_read,
            "PARAM_SET": self._param_set,
            "TIMESYNC": self._timesync,
            "MISSION_REQUEST_LIST": self._mission_list,
            "REQUEST_DATA_STREAM": self._data_stream,
            "FILE_TRANSFER_PROTOCOL": self._ftp,
            "NAMED_VALUE_INT": self._named_int,
            "SETUP_SIGNING": self._setup_signing,
        }

    def handle(self, inbound: Inbound) -> None:
        msg, c, ep = inbound.msg, self.endpoint.counters, self.endpoint
        hdr = msg.get_header()
        if hdr.srcSystem == ep.sysid and hdr.srcComponent == ep.compid:
            c.foreign_target += 1  # our own traffic looped back, or an id clash
            return
        target = getattr(msg, "target_system", 0)
        component = getattr(msg, "target_component", 0)
        camera = self.camera
        if camera is not None and target == ep.sysid and component == camera.component_id:
            camera.handle(inbound, self.now())
            return
        if target not in (0, ep.sysid) or component not in (0, ep.compid):
            c.foreign_target += 1
            return
        mtype = msg.get_type()
        handler = self._handlers.get(mtype)
        if handler is not None:
            handler(inbound)
        elif mtype not in IGNORED_QUIETLY:
            c.unhandled += 1

    def explain(self, reason: str) -> None:
        """A STATUSTEXT warning, at most once per EXPLAIN_EVERY_S for the same reason."""
        now = self.now()
        if now - self._explained.get(reason, -EXPLAIN_EVERY_S) >= EXPLAIN_EVERY_S:
            self._explained[reason] = now
            self.endpoint.statustext(mav.MAV_SEVERITY_WARNING, reason)

    # -- handlers ---------------------------------------------------------------------------------

    def _ftp(self, inbound: Inbound) -> None:
        """MAVFTP: this vehicle has no files (``sitl/mavlink/ftp.py``)."""
        reply = ftp_reply(inbound.msg)
        if reply is not None:
            inbound.link.reply(inbound.stream, reply)

    def _data_stream(self, inbound: Inbound) -> None:
        """ArduPilot's REQUEST_DATA_STREAM: every message of the group (MAV_DATA_STREAM_ALL:
        all groups) at req_message_rate [Hz], or off (start_stop 0 or rate 0). No answer."""
        msg = inbound.msg
        groups = self.personality.data_stream_groups
        if not groups:
            self.endpoint.counters.unhandled += 1  # PX4 has no data-stream groups
            return
        chosen = (
            groups.values()
            if msg.req_stream_id == mav.MAV_DATA_STREAM_ALL
            else [groups.get(msg.req_stream_id, ())]
        )
        on = msg.start_stop and msg.req_message_rate > 0
        interval_us = 1e6 / msg.req_message_rate if on else -1.0
        for names in chosen:
            for name in names:
                inbound.link.schedule.set_interval_us(STREAMABLE[name], interval_us, self.now())

    def _setup_signing(self, inbound: Inbound) -> None:
        """ArduPilot's ``handle_setup_signing`` (libraries/GCS_MAVLink/GCS_Signing.cpp): refused
        while armed, with its STATUSTEXT; else the key is taken on every link at once, its
        timestamp 1 minute past the one given (``load_signing_key``: no replay window), and
        an all-zero key with timestamp 0 turns signing off. Not imitated: channel 0 (USB)
        taking unsigned packets and RADIO_STATUS passing unsigned (``accept_unsigned_callback``):
        here every link signs. PX4's personality does not take the message (counted)."""
        if not self.personality.takes_setup_signing:
            self.endpoint.counters.unhandled += 1
            return
        if self.personality.vehicle.armed:
            self.endpoint.statustext(
                mav.MAV_SEVERITY_WARNING, "ERROR: Won't setup signing when armed"
            )
            return
        msg = inbound.msg
        key = bytes(msg.secret_key)
        off = msg.initial_timestamp == 0 and not any(key)
        self.endpoint.set_signing_key(
            None if off else key, msg.initial_timestamp + KEY_REPLAY_TICKS
        )

    def _named_int(self, inbound: Inbound) -> None:
        """The ground station's pacing messages (simulator only); other names are unhandled."""
        msg = inbound.msg
        name = (msg.name.decode() if isinstance(msg.name, bytes) else msg.name).rstrip("\x00")
        if name in PACING_MESSAGES and self.on_pacing is not None:
            self.on_pacing(name, int(msg.value))
        else:
            self.endpoint.counters.unhandled += 1

    def _setpoint(self, inbound: Inbound) -> None:
        now = self.now()
        heading = float(self.personality.vehicle.estimate.yaw_rad)
        target = decode_velocity_setpoint(inbound.msg, now, heading)
        if isinstance(target, str):
            self.endpoint.counters.rejected_setpoints += 1
            self.explain(target)
            return
        outcome = self.personality.on_setpoint(target)
        if not outcome.ok:
            self.endpoint.counters.rejected_setpoints += 1
            self.explain(outcome.reason)

    def _set_mode(self, inbound: Inbound) -> None:
        """SET_MODE (deprecated but used by pymavlink): answered with a COMMAND_ACK whose command
        is the message id, as ArduPilot does."""
        msg = inbound.msg
        main, sub = self.personality.split_custom_mode(int(msg.custom_mode))
        outcome = self.personality.request_mode(self.now(), int(msg.base_mode), main, sub)
        self.commands.ack(inbound, mav.MAVLINK_MSG_ID_SET_MODE, outcome)

    def _param_list(self, inbound: Inbound) -> None:
        for value in self.params.all_values():
            inbound.link.reply(inbound.stream, value)

    def _param_read(self, inbound: Inbound) -> None:
        msg = inbound.msg
        value = self.params.read(decode_name(msg.param_id), int(msg.param_index))
        if value is not None:
            inbound.link.reply(inbound.stream, value)

    def _param_set(self, inbound: Inbound) -> None:
        msg = inbound.msg
        value, reason = self.params.set(decode_name(msg.param_id), float(msg.param_value))
        if value is not None:
            self.endpoint.broadcast(value)
        if reason:
            self.explain(reason)

    def _timesync(self, inbound: Inbound) -> None:
        msg: Any = inbound.msg
        if msg.tc1 == 0:
            now_ns = round(self.now() * 1e9)
            inbound.link.reply(inbound.stream, mav.MAVLink_timesync_message(now_ns, msg.ts1))

    def _mission_list(self, inbound: Inbound) -> None:
        """No missions on this vehicle: an empty list keeps ground stations from waiting."""
        msg, hdr = inbound.msg, inbound.msg.get_header()
        reply = mav.MAVLink_mission_count_message(
            hdr.srcSystem, hdr.srcComponent, 0, getattr(msg, "mission_type", 0)
        )
        inbound.link.reply(inbound.stream, reply)
