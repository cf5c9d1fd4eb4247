"""COMMAND_LONG / COMMAND_INT handling: every command gets a COMMAND_ACK.

Unknown commands are answered MAV_RESULT_UNSUPPORTED; refused ones MAV_RESULT_DENIED plus a
STATUSTEXT with the reason (e.g. arming in the air, offboard without a setpoint stream).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.endpoint import Endpoint, Inbound
from sitl.mavlink.personality import ACCEPTED, Outcome, Personality, denied
from sitl.mavlink.telemetry import Telemetry

log = logging.getLogger("sitl")

FORCE_MAGIC = 21196
"""COMPONENT_ARM_DISARM param2 that forces arming/disarming."""
UNSUPPORTED = Outcome(mav.MAV_RESULT_UNSUPPORTED)
MAX_MESSAGE_INTERVAL_ID = 0xFFFF
RETRY_WINDOW_S = 3.0
"""A state-changing command resent with ``confirmation`` > 0 within this time of the same
command (same sender, same parameters) is a retry after a lost COMMAND_ACK: it gets the first
outcome again instead of running twice (a second take-off would be refused as already flying)."""
ANSWERED_ONCE = frozenset(
    {
        mav.MAV_CMD_COMPONENT_ARM_DISARM,
        mav.MAV_CMD_NAV_TAKEOFF,
        mav.MAV_CMD_NAV_LAND,
        mav.MAV_CMD_DO_SET_MODE,
    }
)


def command_params(msg: Any) -> tuple[float, ...]:
    """The seven parameters of a COMMAND_LONG or COMMAND_INT (x, y as the ints they are)."""
    if msg.get_type() == "COMMAND_INT":
        return (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
    return (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)


class CommandHandler:
    """Executes commands against the personality and answers on the link they came from."""

    def __init__(
        self,
        endpoint: Endpoint,
        personality: Personality,
        telemetry: Telemetry,
        now: Callable[[], float],
    ) -> None:
        self.endpoint = endpoint
        self.personality = personality
        self.telemetry = telemetry
        self.now = now
        self._table: dict[int, Callable[[Inbound, tuple[float, ...]], Outcome]] = {
            mav.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            mav.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mav.MAV_CMD_NAV_LAND: self._land,
            mav.MAV_CMD_DO_SET_MODE: self._set_mode,
            mav.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._request_version,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_interval,
            mav.MAV_CMD_GET_MESSAGE_INTERVAL: self._get_interval,
        }
        self._followups: list[Any] = []
        self._answered: dict[tuple[int, int, int], tuple[str, float, Outcome]] = {}

    def handle(self, inbound: Inbound) -> None:
        msg = inbound.msg
        self.endpoint.counters.commands += 1
        command, params = int(msg.command), command_params(msg)
        hdr = msg.get_header()
        key, signature = (hdr.srcSystem, hdr.srcComponent, command), repr(params)
        first = self._answered.get(key)
        if (
            first is not None
            and getattr(msg, "confirmation", 0) > 0
            and first[0] == signature
            and self.now() - first[1] <= RETRY_WINDOW_S
        ):
            self.ack(inbound, command, first[2])  # a retry: same answer, not run again
            return
        handler = self._table.get(command)
        try:
            outcome = UNSUPPORTED if handler is None else handler(inbound, params)
        except Exception:  # a bug in one command must still be answered, and not stop the loop
            log.exception("command %d failed", msg.command)
            outcome = Outcome(mav.MAV_RESULT_FAILED, f"Command {msg.command} failed (see log)")
        if command in ANSWERED_ONCE:
            self._answered[key] = (signature, self.now(), outcome)
        self.ack(inbound, command, outcome)
        for follow in self._followups:
            inbound.link.reply(inbound.stream, follow)
        self._followups.clear()

    def ack(self, inbound: Inbound, command: int, outcome: Outcome) -> None:
        """COMMAND_ACK to the sender; a STATUSTEXT with the reason for a refusal."""
        hdr = inbound.msg.get_header()
        ack = mav.MAVLink_command_ack_message(
            command, outcome.result, 0, 0, hdr.srcSystem, hdr.srcComponent
        )
        inbound.link.reply(inbound.stream, ack)
        if outcome.reason:
            self.endpoint.statustext(mav.MAV_SEVERITY_WARNING, outcome.reason)

    # -- commands --------------------------------------------------------------------------------

    def _arm_disarm(self, inbound: Inbound, p: tuple[float, ...]) -> Outcome:
        force = p[1] == FORCE_MAGIC
        if p[0] == 1.0:
            return self.personality.arm(self.now(), force)
        if p[0] == 0.0:
            return self.personality.disarm(self.now(), force)
        return denied(f"Arm/disarm: param1 must be 0 or 1 (got {p[0]:g})")

    def _takeoff(self, inbound: Inbound, p: tuple[float, ...]) -> Outcome:
        return self.personality.takeoff(self.now(), float(p[6]))

    def _land(self, inbound: Inbound, p: tuple[float, ...]) -> Outcome:
        return self.personality.land(self.now())

    def _set_mode(self, inbound: Inbound, p: tuple[float, ...]) -> Outcome:
        if not all(math.isfinite(x) for x in p[:3]):
            return denied("DO_SET_MODE: mode parameters must be numbers")
        return self.personality.request_mode(self.now(), int(p[0]), int(p[1]), int(p[2]))

    def _cannot_send(self, msg_id: int) -> Outcome:
        """ArduPilot: DENIED and "No ap_message for mavlink id (N)" (GCS_Common.cpp,
        ``set_message_interval``); PX4: UNSUPPORTED."""
        outcome = self.personality.unknown_interval
        if outcome.result == mav.MAV_RESULT_DENIED:
            return Outcome(outcome.result, f"No ap_message for mavlink id ({msg_id})")
        return outcome

    def _one_shot(self, msg_id: int) -> Outcome:
        if not self.telemetry.can_build(msg_id):
            return self._cannot_send(msg_id)
        msg = self.telemetry.build(msg_id, self.now())
        if msg is None:
            return Outcome(mav.MAV_RESULT_TEMPORARILY_REJECTED)
        self._followups.append(msg)
        return ACCEPTED

    def _request_message(self, inbound: Inbound, p: tuple[float, ...]) -> Outcome:
        if not math.isfinite(p[0]):
            return UNSUPPORTED
        return self._one_shot(int(p[0]))

    def _request_version(self, inbound: Inbound, p: tuple[float, ...]) -> Outcome:
        return self._one_shot(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)

    def _set_interval(self, inbound: Inbound, p: tuple[float, ...]) -> Outcome:
        if not math.isfinite(p[0]):
            return UNSUPPORTED
        msg_id = int(p[0])
        if not self.telemetry.can_build(msg_id):
            return self._cannot_send(msg_id)
        ok = inbound.link.schedule.set_interval_us(msg_id, float(p[1]), self.now())
        return ACCEPTED if ok else self._cannot_send(msg_id)

    def _get_interval(self, inbound: Inbound, p: tuple[float, ...]) -> Outcome:
        if not (math.isfinite(p[0]) and 0 <= p[0] <= MAX_MESSAGE_INTERVAL_ID):
            return UNSUPPORTED  # MESSAGE_INTERVAL.message_id is a uint16 (found by fuzzing)
        msg_id = int(p[0])
        interval = inbound.link.schedule.interval_us(msg_id)
        self._followups.append(mav.MAVLink_message_interval_message(msg_id, interval))
        return ACCEPTED
