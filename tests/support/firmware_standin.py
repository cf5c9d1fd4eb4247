"""FIRMWARE STAND-IN (not ArduPilot): speaks the firmware's side of the JSON physics interface
over real UDP, for tests that must run without the ArduCopter binary.

It sends binary servo packets (magic 18458 or 29569) with a frame rate and frame counter, as
``libraries/SITL/SIM_JSON.cpp`` does, and reads the newline-framed JSON reply the way the
firmware does (the last complete line). It has no autopilot: the test chooses the PWM.
"""

from __future__ import annotations

import json
import socket
from typing import Any

from sitl.ardupilot_json.servo_packet import encode_servo_packet

PWM_OFF_US = 1000


class FirmwareStandIn:
    """A UDP client of the JSON physics server at ``address``."""

    __test__ = False

    def __init__(self, address: tuple[str, int], frame_rate_hz: int = 1200) -> None:
        self.address = address
        self.frame_rate_hz = frame_rate_hz
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(2.0)
        self.frame_count = 0

    def send(self, pwm_us: list[int], frame_count: int | None = None, channels: int = 16) -> None:
        """One servo packet (the next frame unless ``frame_count`` is given)."""
        if frame_count is None:
            frame_count = self.frame_count
        pwm = list(pwm_us) + [PWM_OFF_US] * (channels - len(pwm_us))
        self.sock.sendto(encode_servo_packet(self.frame_rate_hz, frame_count, pwm), self.address)

    def receive(self) -> tuple[bytes, dict[str, Any]]:
        """The raw datagram and its last complete JSON line, parsed."""
        data, _ = self.sock.recvfrom(65536)
        lines = [line for line in data.split(b"\n") if line]
        return data, json.loads(lines[-1])

    def frame(
        self, pwm_us: list[int], frame_count: int | None = None, channels: int = 16
    ) -> dict[str, Any]:
        """Send one packet, wait for the reply; the counter advances like the firmware's."""
        self.send(pwm_us, frame_count, channels)
        _, state = self.receive()
        self.frame_count = (self.frame_count if frame_count is None else frame_count) + 1
        return state

    def close(self) -> None:
        self.sock.close()
