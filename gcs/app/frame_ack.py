"""``FRAME_ACK``: tell the built-in SITL which camera frame the newest setpoint answered, so that
with ``clock.gcs_latency_s`` = L it waits for a loaded ground station instead of flying on
(``sitl.pacing``). Simulator only: a real vehicle is never sent it.

The paced vehicle's clock cannot pass a frame's time + L before that frame is answered, nor
the next frame's time + L after: the ground station's clock (``VehicleClock``, wall-time
extrapolation of the newest timestamp) is limited alike, so the law's own timing (the command
in force, the inner-loop models) follows the vehicle's, not the wall clock's."""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import common as mavlink2

from core.mavlink.encodings import FRAME_ACK, FRAME_END, FRAME_NONE
from gcs.app.vehicle_clock import VehicleClock
from gcs.frames.frame import Frame
from gcs.link.api import Vehicle

END_COPIES = 3
"""``FRAME_END`` is sent this many times: on a lossy link one lost copy would otherwise leave
the vehicle waiting for its 2 s timeout (at 5 % loss all three are lost once in 8000)."""
TICK_S = 0.01
"""The SITL's control period: frame times lie on its ticks (``inner_loop.rate_hz`` 100 Hz)."""


class FrameAck:
    """Sends NAMED_VALUE_INT ``FRAME_ACK`` = frame seq through the vehicle's ``raw_sender``
    (a backend without one, e.g. mavsdk, sends nothing and the SITL is not paced), and limits
    ``clock`` to what the paced vehicle can have reached. Times [s] of the vehicle."""

    def __init__(
        self, vehicle: Vehicle, clock: VehicleClock, latency_s: float, frame_period_s: float
    ) -> None:
        self._send = vehicle.raw_sender
        self.clock = clock
        self.latency_s = latency_s
        self.frame_period_s = frame_period_s
        self._newest: Frame | None = None  # the newest frame answered
        self._unanswered: Frame | None = None  # received, its ack not sent yet
        self._last_sent_wall_s = 0.0  # time.monotonic() of the newest (re)send

    def received(self, frame: Frame) -> None:
        """A frame to answer: the vehicle waits at its time + L at the latest."""
        if self._send is not None:
            self._unanswered = frame
            self.clock.limit(frame.t_s + self.latency_s)

    def send(self, frame: Frame) -> None:
        """After the setpoint that answers ``frame``, on the same link (so it arrives after);
        the vehicle then runs on to the next frame's time + L at the latest."""
        if self._send is None:
            return
        self._send(_named_seq(FRAME_ACK, frame))
        self._newest, self._last_sent_wall_s = frame, time.monotonic()
        self._unanswered = None
        self.clock.limit(frame.t_s + self.frame_period_s + TICK_S + self.latency_s)

    def answer_unanswered(self) -> None:
        """Ack the frame received last if no setpoint answered it (the one that ended the
        vision loop), so that the vehicle does not wait for it."""
        if self._unanswered is not None:
            self.send(self._unanswered)

    def no_frame(self) -> None:
        """No frame came for a while: once that lasts two frame periods (wall, at the clock's
        rate), send ``FRAME_NONE`` with the newest frame's seq, and again every two periods. On
        a lossy link a lost ack or frame otherwise stops the paced vehicle until its 2 s wall
        timeout, as it waits for the ack while the ground station waits for the next frame (a
        soak at 2 % loss: 533 such stalls in 27 269 frames)."""
        if self._send is None or self._newest is None:
            return
        now = time.monotonic()
        if now - self._last_sent_wall_s >= 2.0 * self.frame_period_s / self.clock.rate:
            self._send(_named_seq(FRAME_NONE, self._newest))
            self._last_sent_wall_s = now

    def end(self) -> None:
        """The mission has ended: no more answers. The vehicle stops waiting for them at once,
        instead of after its 2 s wall timeout while the run's report is written."""
        if self._send is None or self._newest is None:
            return
        for _ in range(END_COPIES):
            self._send(mavlink2.MAVLink_named_value_int_message(0, FRAME_END.encode(), 0))


def _named_seq(name: str, frame: Frame) -> mavlink2.MAVLink_named_value_int_message:
    """NAMED_VALUE_INT ``name`` = ``frame``'s seq, stamped with its time [ms]."""
    t_ms = round(frame.t_s * 1e3) & 0xFFFFFFFF
    return mavlink2.MAVLink_named_value_int_message(t_ms, name.encode(), frame.seq & 0x7FFFFFFF)
