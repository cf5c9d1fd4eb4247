"""The JSON physics process loop: servo packets in on UDP, one state line back per packet,
the companion link (camera + truth) served on simulation time.

Pacing is the firmware's (SIM_SPEEDUP): this loop answers as fast as packets come, and
reports the frame rate it achieved against the firmware's frame rate (1.0 = real time).
"""

from __future__ import annotations

import logging
import socket
import threading
import time

from sitl.ardupilot_json.baro_glitch import BaroGlitch
from sitl.ardupilot_json.lockstep import FrameSequencer
from sitl.ardupilot_json.servo_packet import ServoPacketError, parse_servo_packet
from sitl.firmware.companion import CompanionLink
from sitl.firmware.rate import RateMeter, RateReport
from sitl.vehicle import SimVehicle

log = logging.getLogger("sitl")

DEFAULT_ADDRESS = ("127.0.0.1", 9002)
COMPANION_PERIOD_S = 0.01
"""Simulation time between companion-link services (camera schedule, truth streams)."""
RECV_TIMEOUT_S = 0.2
STATS_EVERY_S = 10.0


class JsonPhysicsServer:
    """Answers the firmware's servo packets from ``address`` (UDP), one frame per packet."""

    def __init__(
        self,
        sequencer: FrameSequencer,
        address: tuple[str, int] = DEFAULT_ADDRESS,
        companion: CompanionLink | None = None,
        baro: BaroGlitch | None = None,
    ) -> None:
        self.sequencer = sequencer
        self.companion = companion
        self.baro = baro
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(address)
        self.sock.settimeout(RECV_TIMEOUT_S)
        self.address = self.sock.getsockname()
        self._stop = threading.Event()
        self._t_offset_s = 0.0
        self._vehicle: SimVehicle | None = None
        self._next_companion_s = 0.0
        self.meter = RateMeter()

    def now_s(self) -> float:
        """Simulation time since the first frame [s], continuing across firmware restarts."""
        v = self.sequencer.physics.vehicle
        return self._t_offset_s + (v.t_s if v is not None else 0.0)

    def serve_one(self) -> bool:
        """Handle one datagram if one arrives within the receive timeout; False if none."""
        try:
            data, peer = self.sock.recvfrom(4096)
        except TimeoutError:
            return False
        try:
            packet = parse_servo_packet(data)
        except ServoPacketError as err:
            self.sequencer.stats.bad_packets += 1
            log.debug("dropped datagram from %s: %s", peer, err)
            return True
        self.meter.first_frame()
        old = self.sequencer.physics.vehicle
        reply = self.sequencer.handle(packet)
        self.sock.sendto(reply, peer)
        vehicle = self.sequencer.physics.vehicle
        if vehicle is not old and old is not None:
            self._t_offset_s += old.t_s
            log.info("firmware restart (frame %d): vehicle reset", packet.frame_count)
        self._vehicle = vehicle
        now = self.now_s()
        if now >= self._next_companion_s:
            self._next_companion_s = now + COMPANION_PERIOD_S
            if self.companion is not None:
                self.companion.tick(now, vehicle)
            if self.baro is not None:
                self.baro.update(now, self.sequencer.physics.fault_delta_m)
        return True

    def rate(self) -> RateReport:
        """Frames per wall second since the last call (or start) and the real-time factor."""
        return self.meter.rate(self.sequencer.stats.frames, self.sequencer.physics.frame_rate_hz)

    def overall_rate(self) -> RateReport:
        """Frames per wall second from the first frame until now, and the real-time factor."""
        return self.meter.overall(self.sequencer.stats.frames, self.sequencer.physics.frame_rate_hz)

    def stop(self) -> None:
        self._stop.set()

    def run(self, duration_s: float | None = None) -> None:
        """Serve until :meth:`stop` or ``duration_s`` of simulation time."""
        next_stats = time.monotonic() + STATS_EVERY_S
        while not self._stop.is_set():
            self.serve_one()
            if duration_s is not None and self.now_s() >= duration_s:
                return
            if time.monotonic() >= next_stats:
                next_stats += STATS_EVERY_S
                r = self.rate()
                log.info(
                    "t=%.1f %.0f frames/s (%.2fx real time), %s",
                    self.now_s(),
                    r.frames_per_s,
                    r.realtime_factor,
                    self.sequencer.stats.summary(),
                )

    def close(self) -> None:
        self.sock.close()
        if self.companion is not None:
            self.companion.close()
        if self.baro is not None:
            self.baro.close()
