"""Camera faults injected into the vehicle's MAVLink image stream (a chaos-proxy filter).

The image protocol is CAMERA_TRIGGER (exposure time) -> DATA_TRANSMISSION_HANDSHAKE ->
ENCAPSULATED_DATA chunks. By the proxy time at a frame's trigger:

- ``stop`` windows: the camera sends nothing (no trigger, handshake or chunk);
- ``freeze`` windows: the frame carries the last good image again (new timestamps, as a hung
  camera driver re-sending its buffer does);
- ``black`` windows: the frame is an all-black JPEG of the same size;
- ``chunk_loss``: each chunk of a normal frame is lost with this probability (seeded).

Replaced frames are re-packed with the vehicle's system/component id, once per frame (copies
of the trigger pass, copies of the handshake are dropped) and without parity. Datagrams that
are not image messages, or not well-formed MAVLink, pass unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import cv2
import numpy as np
from pymavlink.dialects.v20 import common as mav

from lab.chaos.spec import ChaosSpecError, Window, in_any

CHUNK_BYTES = 253
TRIGGER, HANDSHAKE, CHUNK = (
    mav.MAVLINK_MSG_ID_CAMERA_TRIGGER,
    mav.MAVLINK_MSG_ID_DATA_TRANSMISSION_HANDSHAKE,
    mav.MAVLINK_MSG_ID_ENCAPSULATED_DATA,
)
IMAGE_IDS = frozenset({TRIGGER, HANDSHAKE, CHUNK})


@dataclass(frozen=True, slots=True)
class CameraFaultSpec:
    """Windows in proxy time [simulation s] and a chunk loss probability."""

    freeze: tuple[Window, ...] = field(default_factory=tuple)
    black: tuple[Window, ...] = field(default_factory=tuple)
    stop: tuple[Window, ...] = field(default_factory=tuple)
    chunk_loss: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.chunk_loss <= 1.0:
            raise ChaosSpecError(f"--camera-chunk-loss must be in [0, 1], got {self.chunk_loss}")

    @property
    def clean(self) -> bool:
        return not (self.freeze or self.black or self.stop or self.chunk_loss)


@dataclass(slots=True)
class CameraFaultStats:
    frames: int = 0
    frozen: int = 0
    blackened: int = 0
    stopped: int = 0
    chunks_dropped: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def split_messages(data: bytes) -> list[tuple[int, bytes]] | None:
    """(message id, raw bytes) of each MAVLink frame in ``data`` by its header (no CRC check);
    None when the datagram is not a clean sequence of frames."""
    out = []
    i = 0
    while i < len(data):
        magic = data[i]
        if magic == mav.PROTOCOL_MARKER_V2 and i + 10 <= len(data):
            signed = data[i + 2] & mav.MAVLINK_IFLAG_SIGNED
            n = 12 + data[i + 1] + (mav.MAVLINK_SIGNATURE_BLOCK_LEN if signed else 0)
            msg_id = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
        elif magic == mav.PROTOCOL_MARKER_V1 and i + 6 <= len(data):
            n, msg_id = 8 + data[i + 1], data[i + 5]
        else:
            return None
        if i + n > len(data):
            return None
        out.append((msg_id, data[i : i + n]))
        i += n
    return out


@dataclass(slots=True)
class _Capture:
    """The chunks of the current normal frame, kept to replay it while frozen."""

    width: int
    height: int
    size: int
    payload: int
    packets: int
    buf: bytearray
    next_chunk: int = 0


class CameraFaults:
    """A :data:`lab.chaos.proxy.DatagramFilter` for the vehicle-to-GCS direction."""

    def __init__(self, spec: CameraFaultSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self.stats = CameraFaultStats()
        self._parser = mav.MAVLink(None)
        self._parser.robust_parsing = True
        self._encoders: dict[tuple[int, int], mav.MAVLink] = {}
        self._mode = "normal"  # of the frame in progress: normal | freeze | black | stop
        self._capture: _Capture | None = None
        self._last_good: tuple[int, int, bytes] | None = None  # (width, height, jpeg)
        self._black: dict[tuple[int, int], bytes] = {}
        self._frame_key: tuple[int, int] | None = None  # (time_usec, seq) of the frame's trigger
        self._replaced = False  # the frame's substitute was sent (its copies are not)

    def __call__(self, data: bytes, t_s: float) -> list[bytes]:
        parts = split_messages(data)
        if parts is None or not any(msg_id in IMAGE_IDS for msg_id, _ in parts):
            return [data]
        out: list[bytes] = []
        for msg_id, raw in parts:
            if msg_id not in IMAGE_IDS:
                out.append(raw)
            elif msg_id == TRIGGER:
                out.extend(self._trigger(raw, t_s))
            elif msg_id == HANDSHAKE:
                out.extend(self._handshake(raw))
            else:
                out.extend(self._chunk(raw))
        return out

    def _decode(self, raw: bytes) -> Any | None:
        try:
            msgs = self._parser.parse_buffer(raw) or []
        except Exception:  # pymavlink raises bare Exceptions on some input
            msgs = []
        self._parser.buf, self._parser.buf_index = bytearray(), 0
        self._parser.expected_length = mav.HEADER_LEN_V1 + 2
        good = [m for m in msgs if m.get_type() not in ("BAD_DATA", "UNKNOWN")]
        return good[0] if len(good) == 1 else None

    def _trigger(self, raw: bytes, t_s: float) -> list[bytes]:
        msg = self._decode(raw)
        key = None if msg is None else (msg.time_usec, msg.seq)
        if key is not None and key == self._frame_key:  # a copy (camera.header_copies)
            return [] if self._mode == "stop" else [raw]
        self._frame_key, self._replaced = key, False
        self.stats.frames += 1
        self._capture = None
        s = self.spec
        if in_any(s.stop, t_s):
            self._mode = "stop"
            self.stats.stopped += 1
            return []
        if in_any(s.freeze, t_s) and self._last_good is not None:
            self._mode = "freeze"
        elif in_any(s.black, t_s):
            self._mode = "black"
        else:
            self._mode = "normal"
        return [raw]

    def _handshake(self, raw: bytes) -> list[bytes]:
        if self._mode == "stop":
            return []
        msg = self._decode(raw)
        if msg is None:
            return [raw]
        if self._mode == "normal":
            if msg.payload > 0 and msg.size > 0:
                self._capture = _Capture(
                    msg.width, msg.height, msg.size, msg.payload, msg.packets, bytearray()
                )
            return [raw]
        if self._replaced:  # a handshake copy of a frame already replaced
            return []
        self._replaced = True
        if self._mode == "freeze":
            assert self._last_good is not None
            width, height, jpeg = self._last_good
            self.stats.frozen += 1
        else:
            width, height, jpeg = msg.width, msg.height, self._black_jpeg(msg.width, msg.height)
            self.stats.blackened += 1
        return self._substitute(msg, width, height, jpeg)

    def _chunk(self, raw: bytes) -> list[bytes]:
        if self._mode != "normal":
            return []  # stopped, or the original chunks of a replaced frame
        self._keep(raw)
        lost = self.rng.random() < self.spec.chunk_loss
        if lost:
            self.stats.chunks_dropped += 1
            return []
        return [raw]

    def _keep(self, raw: bytes) -> None:
        c = self._capture
        if c is None:
            return
        msg = self._decode(raw)
        if msg is None or msg.seqnr != c.next_chunk:
            self._capture = None
            return
        c.buf += bytes(msg.data[: min(c.payload, c.size - len(c.buf))])
        c.next_chunk += 1
        if c.next_chunk == c.packets and len(c.buf) == c.size:
            self._last_good = (c.width, c.height, bytes(c.buf))
            self._capture = None

    def _black_jpeg(self, width: int, height: int) -> bytes:
        key = (width, height)
        if key not in self._black:
            ok, enc = cv2.imencode(".jpg", np.zeros((height, width), np.uint8))
            assert ok
            self._black[key] = enc.tobytes()
        return self._black[key]

    def _substitute(self, hs: Any, width: int, height: int, jpeg: bytes) -> list[bytes]:
        """Handshake and chunks of ``jpeg`` sent as the vehicle (one datagram each)."""
        sender = (hs.get_srcSystem(), hs.get_srcComponent())
        enc = self._encoders.setdefault(sender, mav.MAVLink(None, *sender))
        enc.seq = hs.get_seq()
        packets = math.ceil(len(jpeg) / CHUNK_BYTES)
        msgs = [
            mav.MAVLink_data_transmission_handshake_message(
                hs.type, len(jpeg), width, height, packets, CHUNK_BYTES, hs.jpg_quality
            )
        ]
        for i in range(packets):
            piece = jpeg[i * CHUNK_BYTES : (i + 1) * CHUNK_BYTES]
            msgs.append(mav.MAVLink_encapsulated_data_message(i, piece.ljust(CHUNK_BYTES, b"\0")))
        out = []
        for m in msgs:
            out.append(bytes(m.pack(enc)))
            enc.seq = (enc.seq + 1) % 256
        return out
