"""TEST PEER (not the SITL): a minimal vehicle made of plain pymavlink ``mavutil`` for link tests.

It runs in a background thread (the test's side only; the link under test has no threads),
sends HEARTBEATs from its system/component, ACKs every COMMAND_LONG (or refuses listed ones
with a STATUSTEXT first), tracks arming and the DO_SET_MODE custom mode, echoes PARAM_SET and
records every message it receives.
"""

from __future__ import annotations

import os
import threading
import time
from collections import Counter
from typing import Any

os.environ["MAVLINK20"] = "1"  # speak MAVLink 2 from the first packet (signing needs it)

from pymavlink import mavutil

mavutil.set_dialect("ardupilotmega")
mav = mavutil.mavlink

PX4_MAIN_MODES = {6: "offboard"}


class TestPeer:
    """A vehicle stand-in on ``url`` (pymavlink syntax, e.g. ``udpout:127.0.0.1:14540``)."""

    __test__ = False  # not a pytest class

    def __init__(
        self,
        url: str,
        *,
        system: int = 1,
        component: int = 1,
        autopilot: int = mav.MAV_AUTOPILOT_PX4,
        heartbeat_hz: float = 10.0,
        refuse: dict[int, str] | None = None,
        key: bytes | None = None,
        ack: bool = True,
    ) -> None:
        self.conn = mavutil.mavlink_connection(
            url, source_system=system, source_component=component
        )
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        self.autopilot = autopilot
        self.heartbeat_period_s = 1.0 / heartbeat_hz
        self.refuse = refuse or {}
        self.ack = ack
        self.armed = False
        self.custom_mode = 0
        self.params: dict[str, float] = {}
        self.received: Counter[str] = Counter()
        self.newest: dict[str, Any] = {}  # the newest message of each type
        self.setpoints: list[tuple[float, Any]] = []
        self.commands: list[Any] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="test-peer", daemon=True)

    def __enter__(self) -> TestPeer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.conn.close()

    def send(self, msg: Any) -> None:
        with self._lock:
            self.conn.mav.send(msg)

    def heartbeat(self) -> Any:
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
            mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
        )
        return self.conn.mav.heartbeat_encode(
            mav.MAV_TYPE_QUADROTOR, self.autopilot, base, self.custom_mode, mav.MAV_STATE_ACTIVE
        )

    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self.send(self.heartbeat())
                self.send(
                    self.conn.mav.sys_status_encode(0, 0, 0, 500, 12000, -1, -1, 0, 0, 0, 0, 0, 0)
                )
                next_hb = now + self.heartbeat_period_s
            with self._lock:
                msg = self.conn.recv_msg()
            if msg is None:
                time.sleep(0.001)
                continue
            self.received[msg.get_type()] += 1
            self.newest[msg.get_type()] = msg
            self._handle(msg)

    def _handle(self, msg: Any) -> None:
        t = msg.get_type()
        if t == "COMMAND_LONG":
            self.commands.append(msg)
            if msg.command == mav.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 148:
                self.send(
                    self.conn.mav.autopilot_version_encode(
                        mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
                        0,
                        0,
                        0,
                        0,
                        [0] * 8,
                        [0] * 8,
                        [0] * 8,
                        0,
                        0,
                        1,
                        [0] * 18,
                    )
                )
            if not self.ack:
                return
            if msg.command in self.refuse:
                self.send(
                    self.conn.mav.statustext_encode(
                        mav.MAV_SEVERITY_CRITICAL, self.refuse[msg.command].encode()
                    )
                )
                result = mav.MAV_RESULT_DENIED
            else:
                result = mav.MAV_RESULT_ACCEPTED
                if msg.command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
                    self.armed = msg.param1 == 1.0
                elif msg.command == mav.MAV_CMD_DO_SET_MODE:
                    self.custom_mode = self._custom_mode(msg)
            self.send(
                self.conn.mav.command_ack_encode(
                    msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
                )
            )
            self.send(self.heartbeat())
        elif t == "PARAM_SET":
            pid = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            self.params[pid] = msg.param_value
            self.send(
                self.conn.mav.param_value_encode(
                    pid.encode(), msg.param_value, mav.MAV_PARAM_TYPE_REAL32, 1, 0
                )
            )
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            self.setpoints.append((time.monotonic(), msg))

    def _custom_mode(self, msg: Any) -> int:
        if self.autopilot == mav.MAV_AUTOPILOT_PX4:
            return (int(msg.param2) << 16) | (int(msg.param3) << 24)
        return int(msg.param2)
