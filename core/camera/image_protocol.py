"""The MAVLink image protocol's encoder (docs/image-protocol.md): one JPEG frame as
CAMERA_TRIGGER + DATA_TRANSMISSION_HANDSHAKE (repeated), ENCAPSULATED_DATA chunks and parity
chunks. Pure: it returns pymavlink message objects; the sender packs them with its own ids and
sequence numbers. Used by the simulator's camera and by the GCS to record frames of a video
source into its .tlog; ``gcs.frames.reassembler`` is the decoder.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from core.camera import fec

PAYLOAD_BYTES = 253  # ENCAPSULATED_DATA.data length
MAX_PACKETS = 0xFFFF  # DATA_TRANSMISSION_HANDSHAKE.packets is uint16

# The message factory only builds message objects; ids are applied by the sender's pack().
_MAV = mavlink2.MAVLink(None, srcSystem=1, srcComponent=mavlink2.MAV_COMP_ID_CAMERA)


def jpeg_encode(image: np.ndarray, quality: int) -> bytes:
    """JPEG bytes of a grayscale or BGR uint8 image."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError(f"JPEG encoding failed for an image of shape {image.shape}")
    return bytes(buf.tobytes())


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
