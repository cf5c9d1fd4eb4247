"""PX4 STAND-IN (not PX4): the firmware's side of PX4's simulator interface over real TCP, for
tests that must run without the px4 binary.

Like ``SimulatorMavlink.cpp`` it connects as the TCP client of the simulator (port 4560),
reads the MAVLink stream (HIL_SENSOR, HIL_GPS, DISTANCE_SENSOR) and answers with
HIL_ACTUATOR_CONTROLS stamped with the last HIL_SENSOR time (``flags`` 1 = lock-step, ``mode``
129 when armed). It has no autopilot: the test chooses the motor controls.
"""

from __future__ import annotations

import socket
import time
from typing import Any

from pymavlink.dialects.v20 import common as mav

ARMED_MODE = mav.MAV_MODE_FLAG_SAFETY_ARMED | mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


class Px4StandIn:
    """A TCP client of the PX4 simulator server at ``address``."""

    __test__ = False

    def __init__(self, address: tuple[str, int], timeout_s: float = 5.0) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.sock = socket.create_connection(address, timeout=timeout_s)
                break
            except ConnectionRefusedError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self.encoder = mav.MAVLink(None, 1, 1)
        self.pending: list[Any] = []
        self.last_sensor_us = 0

    def next_message(self) -> Any:
        """The next message from the simulator (blocking up to the socket timeout)."""
        while not self.pending:
            data = self.sock.recv(65536)
            if not data:
                raise ConnectionError("simulator closed the connection")
            self.pending += self.parser.parse_buffer(data) or []
        msg = self.pending.pop(0)
        if msg.get_type() == "HIL_SENSOR":
            self.last_sensor_us = msg.time_usec
        return msg

    def frame(self) -> list[Any]:
        """The next frame: its HIL_SENSOR (sent first) and what came with it (the simulator
        sends a frame in one write, which loopback delivers whole)."""
        while True:
            msg = self.next_message()
            if msg.get_type() == "HIL_SENSOR":
                break
        out = [msg]
        while self.pending and self.pending[0].get_type() != "HIL_SENSOR":
            out.append(self.pending.pop(0))
        return out

    def send_controls(self, motors: list[float], armed: bool = True) -> None:
        """HIL_ACTUATOR_CONTROLS with ``motors`` as outputs 1..n, stamped with the last sensor
        time."""
        controls = list(motors) + [0.0] * (16 - len(motors))
        msg = mav.MAVLink_hil_actuator_controls_message(
            self.last_sensor_us, controls, ARMED_MODE if armed else 1, 1
        )
        self.sock.sendall(msg.pack(self.encoder))

    def step(self, motors: list[float], armed: bool = True) -> list[Any]:
        """Answer the last sensors with these controls; the messages of the next frame."""
        self.send_controls(motors, armed)
        return self.frame()

    def close(self) -> None:
        self.sock.close()
