"""Lock-step on the firmware's frame counter: every servo packet is one physics frame.

Rules (as ArduPilot's own JSON examples, ``libraries/SITL/examples/JSON``):

- first packet, a lower frame_count (the firmware restarted) or a new frame_rate: a fresh
  vehicle (same seed), then the step;
- the same frame_count again: the firmware did not get our reply (it resends after 1 s of
  silence): send the same reply again, do not step;
- a jump of k > 1: k - 1 frames were lost on the way; counted, one step (the firmware's time
  follows our timestamps, so skipped frames cost it nothing).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from sitl.ardupilot_json.physics import JsonPhysics
from sitl.ardupilot_json.servo_packet import ServoPacket


@dataclass(slots=True)
class FrameStats:
    """What the sequencer saw since start."""

    frames: int = 0
    duplicates: int = 0
    lost: int = 0
    resets: int = 0
    bad_packets: int = 0

    def summary(self) -> str:
        return " ".join(f"{f.name}={getattr(self, f.name)}" for f in fields(self))


class FrameSequencer:
    """Turns servo packets into physics steps and reply lines."""

    def __init__(self, physics: JsonPhysics) -> None:
        self.physics = physics
        self.stats = FrameStats()
        self._last_count: int | None = None
        self._last_reply = b""

    def handle(self, packet: ServoPacket) -> bytes:
        """The reply line for ``packet`` (stepping the physics unless it is a duplicate)."""
        last = self._last_count
        if (
            last is None
            or packet.frame_count < last
            or (packet.frame_rate_hz != self.physics.frame_rate_hz)
        ):
            if last is not None:
                self.stats.resets += 1
            self.physics.reset(packet.frame_rate_hz)
        elif packet.frame_count == last:
            self.stats.duplicates += 1
            return self._last_reply
        elif packet.frame_count > last + 1:
            self.stats.lost += packet.frame_count - last - 1
        self._last_count = packet.frame_count
        self.physics.step(packet.pwm_us)
        self.stats.frames += 1
        self._last_reply = self.physics.reply_line()
        return self._last_reply
