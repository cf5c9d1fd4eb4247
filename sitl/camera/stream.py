"""The SITL camera: frames rendered on schedule and encoded as MAVLink image-transmission
messages by ``core.camera.image_protocol`` (see docs/image-protocol.md).

One frame = CAMERA_TRIGGER (time_usec = simulation time of the exposure, seq = frame number) and
DATA_TRANSMISSION_HANDSHAKE (type JPEG, size, width, height, packets, payload, jpg_quality),
both repeated ``camera.header_copies`` times, then ``packets`` ENCAPSULATED_DATA messages
(seqnr 0..packets-1, 253 data bytes each, the last zero padded), then parity chunks
(``core.camera.fec``: seqnr >= 0x8000) that let a receiver rebuild lost data chunks.
Encoding is pure: it returns pymavlink message objects; the sender packs them with its own
system/component ids and sequence numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from core.camera.image_protocol import frame_messages, jpeg_encode
from core.vehicle_settings import CameraSettings, WorldSettings
from sitl.camera.renderer import Renderer
from sitl.camera.rtp_sender import RtpH264Sender


class ImageStreamer:
    """Turns frames into MAVLink messages, numbering frames 0, 1, 2, ..."""

    def __init__(self, camera: CameraSettings) -> None:
        self.quality = camera.jpeg_quality
        self.parity_fraction = camera.fec_parity_fraction
        self.header_copies = camera.header_copies
        self.seq = 0

    def encode(self, frame: np.ndarray, t_s: float) -> list[mavlink2.MAVLink_message]:
        """Messages for one frame exposed at simulation time t_s [s]."""
        jpeg = jpeg_encode(frame, self.quality)
        height, width = frame.shape[:2]
        msgs = frame_messages(
            jpeg,
            width,
            height,
            self.quality,
            t_s,
            self.seq,
            self.parity_fraction,
            self.header_copies,
        )
        self.seq += 1
        return msgs


@dataclass(frozen=True, slots=True)
class CapturedFrame:
    """A rendered frame and the messages that carry it."""

    t_s: float
    seq: int
    image: np.ndarray
    messages: list[mavlink2.MAVLink_message]

    @property
    def handshake(self) -> mavlink2.MAVLink_message:
        """The DATA_TRANSMISSION_HANDSHAKE (a frame sent in the MAVLink image protocol)."""
        return self.messages[1]

    @property
    def jpeg_bytes(self) -> int:
        """Size of the JPEG (from the handshake; 0 when the frame went by RTP only)."""
        return int(self.handshake.size) if self.messages else 0

    @property
    def jpeg(self) -> bytes:
        """The JPEG the data chunks carry (empty when the frame went by RTP only)."""
        if not self.messages:
            return b""
        packets = self.handshake.packets
        data = [m for m in self.messages if m.get_type() == "ENCAPSULATED_DATA"][:packets]
        return b"".join(bytes(m.data) for m in data)[: self.jpeg_bytes]


class CameraFeed:
    """Renders and encodes frames from the true pose at ``camera.rate_hz``.

    Frame k is due at t = k / rate_hz (simulation time); a late caller gets the frame that
    is due and the schedule skips the missed ones instead of bursting.
    """

    def __init__(
        self, camera: CameraSettings, world: WorldSettings, seed: int | np.random.SeedSequence
    ) -> None:
        self.renderer = Renderer(camera, world, seed)
        self.streamer = ImageStreamer(camera)
        self.rtp = None if camera.rtp_url is None else _rtp_sender(camera, seed)
        self.mavlink_images = camera.mavlink_images or self.rtp is None
        self.period_s = 1.0 / camera.rate_hz
        self._next_slot = 0  # frame k is due at k * period_s

    def capture(
        self,
        t_s: float,
        pos_m: np.ndarray,
        q_body_to_world: np.ndarray,
        vel_m_s: np.ndarray | None = None,
    ) -> CapturedFrame:
        """Render and encode one frame now, regardless of the schedule."""
        return self._publish(t_s, self.renderer.render(pos_m, q_body_to_world, vel_m_s))

    def poll(self, t_s: float, state: object) -> CapturedFrame | None:
        """The due frame for a VehicleState-like state (pos_m, q_body_to_world, vel_m_s)."""
        slot = t_s / self.period_s + 1e-6  # tolerate float error in the caller's clock
        if slot < self._next_slot:
            return None
        self._next_slot = math.floor(slot) + 1
        return self._publish(t_s, self.renderer.render_state(state))

    def _publish(self, t_s: float, image: np.ndarray) -> CapturedFrame:
        seq = self.streamer.seq
        if self.rtp is not None:
            self.rtp.send(image, t_s)
        if not self.mavlink_images:  # RTP only: no JPEG, no messages
            self.streamer.seq += 1
            return CapturedFrame(t_s, seq, image, [])
        return CapturedFrame(t_s, seq, image, self.streamer.encode(image, t_s))

    def close(self) -> None:
        if self.rtp is not None:
            self.rtp.close()


def _rtp_sender(camera: CameraSettings, seed: int | np.random.SeedSequence) -> RtpH264Sender:
    """The RTP sender of ``camera.rtp_url``, its SSRC and first sequence number from the seed."""
    ssrc, first_sequence = np.random.default_rng(seed).integers(0, 2**32, size=2)
    return RtpH264Sender(
        str(camera.rtp_url),
        camera.width_px,
        camera.height_px,
        camera.rate_hz,
        bitrate_bps=camera.rtp_bitrate_bps,
        ssrc=int(ssrc),
        first_sequence=int(first_sequence),
    )
