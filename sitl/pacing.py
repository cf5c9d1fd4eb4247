"""Ground-station pacing of a real-time simulation: a loaded machine slows the simulation down
instead of delaying the commands.

A real-time SITL runs on whether or not the ground station keeps up; on a busy machine the
frame -> setpoint latency grows in vehicle time, and so does every control error that depends
on it. With ``clock.gcs_latency_s`` = L, the built-in SITL and ``gcs fly`` agree on a
simulator-only handshake: after each downward camera frame (MAVLink image stream, frame seq
n at simulation time t_n) the ground station answers its setpoint with ``NAMED_VALUE_INT``
``FRAME_ACK`` = n, and the simulation does not step past t_n + L before that ack (or a newer
one) arrives. A quiet ground station answers within L and never makes it wait; a late one
sees the vehicle exactly as an on-time one L after the frame. Not a lock-step: below L the
answer's own timing still varies, and the wall clock still paces the simulation.

Pacing starts with the first ack and stops when none comes within ``timeout_wall_s`` of
waiting (the ground station stopped answering): no frame then waits again until the next ack.
While it lands, ``gcs fly`` acks each frame as it arrives.

On a lossy link either half of the handshake can be lost. A ground station that has had no
frame for two frame periods says which frame is its newest (``FRAME_NONE`` = n): that acks n (a
lost ack arrives late instead of never), and a newer frame the simulation waits for never
reached the ground station (lost on the way), so the simulation stops waiting for it. A
ground station whose mission has ended says so (``FRAME_END``): pacing stops, as after a
timeout but without the 2 s stop, until the next ack.
"""

from __future__ import annotations

from core.mavlink.encodings import FRAME_ACK, FRAME_END, FRAME_NONE


class GcsPacer:
    """When the simulation must wait for the ground station (simulation times in s)."""

    def __init__(self, latency_s: float, timeout_wall_s: float = 2.0) -> None:
        if not 0.0 < latency_s <= 1.0:
            raise ValueError(f"gcs latency must be in (0, 1] s, got {latency_s}")
        self.latency_s = latency_s
        self.timeout_wall_s = timeout_wall_s
        self.active = False
        self._pending: tuple[int, float] | None = None  # (seq, t_s) of the newest frame
        self._acked_seq = -1
        self.waits = 0
        self.timeouts = 0
        self.frames_not_received = 0  # released by FRAME_NONE: the GCS never got them
        self.ended = 0  # FRAME_END received

    def on_message(self, name: str, value: int) -> None:
        """The ground station's NAMED_VALUE_INT ``name`` (one of
        ``core.mavlink.encodings.PACING_MESSAGES``) = ``value``."""
        if name == FRAME_END:
            self.ended += 1
            self.active = False
        elif name in (FRAME_ACK, FRAME_NONE):
            self.ack(value, newest=name == FRAME_NONE)

    def frame_sent(self, seq: int, t_s: float) -> None:
        self._pending = (seq, t_s)

    def ack(self, seq: int, newest: bool = False) -> None:
        """The ground station's FRAME_ACK of frame ``seq`` (newer ones answer older ones too);
        ``newest``: its FRAME_NONE, ``seq`` being its newest frame, so a newer one that waits
        for its answer never reached it."""
        if newest and self._pending is not None and self._pending[0] > max(seq, self._acked_seq):
            self.frames_not_received += 1
            seq = self._pending[0]
        self._acked_seq = max(self._acked_seq, seq)
        self.active = True

    def must_wait(self, now_s: float) -> bool:
        """True when stepping on from ``now_s`` would pass a frame's deadline unanswered."""
        if not self.active or self._pending is None:
            return False
        seq, t_s = self._pending
        return seq > self._acked_seq and now_s >= t_s + self.latency_s - 1e-9

    def gave_up(self) -> None:
        """No ack within the timeout: stop pacing until the next ack."""
        self.timeouts += 1
        self.active = False
