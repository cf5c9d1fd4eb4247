"""``FRAME_ACK``: tell the built-in SITL which camera frame the newest setpoint answered, so that
with ``clock.gcs_latency_s`` it waits for a loaded ground station instead of flying on
(``sitl.pacing``). Simulator only: a real vehicle is never sent it."""

from __future__ import annotations

from typing import Any

from core.mavlink.encodings import FRAME_ACK
from gcs.frames.frame import Frame


class FrameAck:
    """Sends NAMED_VALUE_INT ``FRAME_ACK`` = frame seq on the vehicle's pymavlink connection
    (a backend without one, e.g. mavsdk, sends nothing and the SITL is not paced)."""

    def __init__(self, vehicle: Any) -> None:
        self._conn = getattr(vehicle, "connection", None)

    def send(self, frame: Frame) -> None:
        """After the setpoint that answers ``frame``, on the same link (so it arrives after)."""
        if self._conn is None:
            return
        t_ms = round(frame.t_s * 1e3) & 0xFFFFFFFF
        self._conn.send(
            self._conn.mav.named_value_int_encode(t_ms, FRAME_ACK.encode(), frame.seq & 0x7FFFFFFF)
        )
