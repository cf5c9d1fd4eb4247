"""Camera frames as MAVLink image-transmission messages (see docs/image-protocol.md).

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

import cv2
import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from core.camera import fec
from core.vehicle_settings import CameraSettings, WorldSettings
from sitl.camera.renderer import Renderer

PAYLOAD_BYTES = 253  # ENCAPSULATED_DATA.data length
MAX_PACKETS = 0xFFFF  # DATA_TRANSMISSION_HANDSHAKE.packets is uint16

# The message factory only builds message objects; ids are applied by the sender's pack().
_MAV = mavlink2.MAVLink(None, srcSystem=1, srcComponent=mavlink2.MAV_COMP_ID_CAMERA)


def jpeg_encode(image: np.ndarray, quality: int) -> bytes:
    """JPEG bytes of a grayscale or BGR uint8 image."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError(f"JPEG encoding failed for an image of shape {image.shape}")
    return buf.tobytes()


def frame_messages(
    jpeg: bytes,
    width: int,
    height: int,
    quality: int,
    t_s: float,
    seq: int,
    parity_fraction: float = 0.0,
    header_copies: int = 1,
) -> list[mavlink2.MAVLink_message]:
    """The messages of one frame: trigger and handshake (``header_copies`` times, so that a
    lost one does not lose the frame), the data chunks in seqnr order, then
    ceil(parity_fraction x data chunks) parity chunks (per group). ``parity_fraction`` 0 and
    one header copy: the plain protocol."""
    packets = math.ceil(len(jpeg) / PAYLOAD_BYTES)
    if not 0 < packets <= MAX_PACKETS:
        raise ValueError(f"a {len(jpeg)}-byte image does not fit 1..{MAX_PACKETS} packets")
    if header_copies < 1:
        raise ValueError(f"header_copies must be >= 1, got {header_copies}")
    header = [
        _MAV.camera_trigger_encode(round(t_s * 1e6), seq & 0xFFFFFFFF),
        _MAV.data_transmission_handshake_encode(
            mavlink2.MAVLINK_DATA_STREAM_IMG_JPEG,
            len(jpeg),
            width,
            height,
            packets,
            PAYLOAD_BYTES,
            quality,
        ),
    ]
    msgs: list[mavlink2.MAVLink_message] = header * header_copies
    padded = jpeg + bytes(packets * PAYLOAD_BYTES - len(jpeg))
    chunks = [padded[i * PAYLOAD_BYTES : (i + 1) * PAYLOAD_BYTES] for i in range(packets)]
    msgs += [_MAV.encapsulated_data_encode(i, chunk) for i, chunk in enumerate(chunks)]
    tag = fec.frame_tag(seq)
    for p, parity in enumerate(fec.encode_parity(chunks, parity_fraction)):
        msgs.append(_MAV.encapsulated_data_encode(fec.parity_seqnr(tag, p), parity))
    return msgs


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
        return self.messages[1]

    @property
    def jpeg_bytes(self) -> int:
        """Size of the JPEG (from the handshake)."""
        return int(self.handshake.size)

    @property
    def jpeg(self) -> bytes:
        """The JPEG the data chunks carry."""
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
        return CapturedFrame(t_s, seq, image, self.streamer.encode(image, t_s))
