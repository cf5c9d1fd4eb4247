"""The PX4 simulator process loop: TCP server on 4560 + instance (PX4 is the client and
blocks its start-up until a simulator accepts), MAVLink both ways, one frame per sensor period.

Per connection: a fresh vehicle; sensors are sent paced at real time until PX4's first
HIL_ACTUATOR_CONTROLS, then every frame waits (up to :data:`WAIT_TIMEOUT_S`, counted as a
timeout) for the controls of the previous sensors: lock-step. ``speed`` paces simulation time
at that multiple of real time (``0`` = as fast as PX4 answers). A closed connection (PX4
stopped or restarted) waits for the next one. The companion link (camera + truth) is served on
simulation time as for ArduPilot (:mod:`sitl.firmware.companion`).
"""

from __future__ import annotations

import logging
import select
import socket
import threading
import time
from typing import Any

from pymavlink.dialects.v20 import common as mav

from sitl.clock import Clock, LockstepClock, RealTimeClock
from sitl.firmware.companion import CompanionLink
from sitl.firmware.rate import RateMeter, RateReport
from sitl.px4_sim.lockstep import Px4Stepper

log = logging.getLogger("sitl")

DEFAULT_PORT = 4560
WAIT_TIMEOUT_S = 1.0
SEND_TIMEOUT_S = 5.0
ACCEPT_TIMEOUT_S = 0.2
COMPANION_PERIOD_S = 0.01
STATS_EVERY_S = 10.0
SIMULATOR_SYSID = 1
SIMULATOR_COMPID = 200  # as Gazebo's mavlink_interface


class Px4SimServer:
    """PX4's simulator on ``address`` (TCP)."""

    def __init__(
        self,
        stepper: Px4Stepper,
        address: tuple[str, int] = ("127.0.0.1", DEFAULT_PORT),
        companion: CompanionLink | None = None,
        speed: float = 1.0,
    ) -> None:
        if speed < 0.0:
            raise ValueError(f"speed must be >= 0 (0 = as fast as PX4 answers), got {speed}")
        self.stepper = stepper
        self.companion = companion
        self.speed = speed
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind(address)
        self.listener.listen(1)
        self.listener.settimeout(ACCEPT_TIMEOUT_S)
        self.address = self.listener.getsockname()
        self.meter = RateMeter()
        self.connections = 0
        self.connected = False  # True while a PX4 connection is being served
        self._stop = threading.Event()
        self._t_offset_s = 0.0
        self._counted_s = 0.0  # of the current vehicle's time, already in _t_offset_s
        self._next_companion_s = 0.0
        self._encoder = mav.MAVLink(None, SIMULATOR_SYSID, SIMULATOR_COMPID)

    def now_s(self) -> float:
        """Simulation time since the first frame [s], continuing across PX4 restarts."""
        v = self.stepper.physics.vehicle
        return self._t_offset_s + (v.t_s - self._counted_s if v is not None else 0.0)

    def stop(self) -> None:
        self._stop.set()

    def run(self, duration_s: float | None = None) -> None:
        """Serve PX4 connections until :meth:`stop` or ``duration_s`` of simulation time."""
        while not self._stop.is_set() and not self._done(duration_s):
            try:
                conn, peer = self.listener.accept()
            except TimeoutError:
                continue
            self.connections += 1
            log.info("PX4 connected from %s:%d", *peer)
            self.connected = True
            try:
                self._serve(conn, duration_s)
            finally:
                conn.close()
                v = self.stepper.physics.vehicle
                self._t_offset_s = self.now_s()  # counted once: the vehicle stays until reset
                self._counted_s = v.t_s if v is not None else 0.0
                self.connected = False
            log.info("PX4 connection closed at t=%.1f s", self.now_s())

    def _done(self, duration_s: float | None) -> bool:
        return duration_s is not None and self.now_s() >= duration_s

    def _serve(self, conn: socket.socket, duration_s: float | None) -> None:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.setblocking(False)
        parser = mav.MAVLink(None)
        parser.robust_parsing = True
        self.stepper.reset()
        self._counted_s = 0.0
        boot_clock: Clock = RealTimeClock(max(self.speed, 1.0))
        run_clock: Clock = RealTimeClock(self.speed) if self.speed > 0.0 else LockstepClock()
        boot_clock.start(0.0)
        clock = boot_clock
        next_stats = time.monotonic() + STATS_EVERY_S
        while not self._stop.is_set() and not self._done(duration_s):
            if self.stepper.has_controls:
                if clock is boot_clock:
                    clock = run_clock
                    clock.start(self.stepper.physics.require().t_s)
                    log.info("PX4 answers: lock-step from t=%.3f s", self.now_s())
                if not self._wait_for_controls(conn, parser):
                    return
            elif self._read(conn, parser) is None:
                return
            t = self.stepper.physics.require().t_s + 1.0 / self.stepper.frame_rate_hz
            if not clock.behind(t):
                time.sleep(max(0.0, clock.deadline(t) - time.monotonic()))
            self.meter.first_frame()
            messages = self.stepper.advance()
            if not self._send(conn, b"".join(m.pack(self._encoder) for m in messages)):
                return
            self._companion()
            if time.monotonic() >= next_stats:
                next_stats += STATS_EVERY_S
                r = self.rate()
                log.info(
                    "t=%.1f %.0f frames/s (%.2fx real time), %s",
                    self.now_s(), r.frames_per_s, r.realtime_factor, self.stepper.stats.summary(),
                )  # fmt: skip

    @staticmethod
    def _send(conn: socket.socket, data: bytes) -> bool:
        """Write a whole frame (blocking up to :data:`SEND_TIMEOUT_S`: a frame is never cut);
        False when PX4 is gone or stopped reading."""
        conn.settimeout(SEND_TIMEOUT_S)
        try:
            conn.sendall(data)
        except OSError:  # reset, broken pipe, timeout
            return False
        finally:
            conn.setblocking(False)
        return True

    def _read(self, conn: socket.socket, parser: Any) -> bool | None:
        """Handle every message waiting: True if the answer to the latest sensors was among
        them, False if not, None when PX4 closed the connection."""
        answered = False
        while True:
            try:
                data = conn.recv(65536)
            except BlockingIOError:
                return answered
            except ConnectionResetError:
                return None
            if not data:
                return None
            for msg in parser.parse_buffer(data) or []:
                answered = self.stepper.handle(msg) or answered

    def _wait_for_controls(self, conn: socket.socket, parser: Any) -> bool:
        """Block until PX4 answers the latest sensors (or the timeout, counted), taking
        everything that arrives; False when PX4 closed the connection."""
        deadline = time.monotonic() + WAIT_TIMEOUT_S
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                self.stepper.stats.timeouts += 1
                return True
            readable, _, _ = select.select([conn], [], [], remaining)
            if readable:
                answered = self._read(conn, parser)
                if answered is None:
                    return False
                if answered:
                    return True

    def _companion(self) -> None:
        now = self.now_s()
        if self.companion is not None and now >= self._next_companion_s:
            self._next_companion_s = now + COMPANION_PERIOD_S
            self.companion.tick(now, self.stepper.physics.vehicle)

    def rate(self) -> RateReport:
        """Frames per wall second since the last call (or start) and the real-time factor."""
        return self.meter.rate(self.stepper.stats.frames, self.stepper.frame_rate_hz)

    def overall_rate(self) -> RateReport:
        """Frames per wall second from the first frame until now, and the real-time factor."""
        return self.meter.overall(self.stepper.stats.frames, self.stepper.frame_rate_hz)

    def close(self) -> None:
        self.listener.close()
        if self.companion is not None:
            self.companion.close()
