"""Reassemble camera frames from MAVLink image-transmission messages (docs/image-protocol.md).

Pure and non-blocking: ``feed(msg)`` updates the state and returns a :class:`Frame` when the
message completed one. At most one frame is in assembly, and its buffer is bounded by
``max_size_bytes``; a handshake that claims more (or an inconsistent packet count, a size
out of range, a non-JPEG type) is rejected before anything is allocated, and the JPEG's own
header must agree with the handshake's width and height before it is decoded.

Chunks must arrive in increasing seqnr order, as they do over one MAVLink link: a seqnr
not above the previous one loses the current frame at once (later chunks of it are ignored
until the next handshake). Gaps are allowed: when parity chunks follow the data chunks
(``core.camera.fec``), lost data chunks are rebuilt from them as soon as enough have arrived.
A parity chunk tagged with another frame's number loses the current frame too, so chunks of
two frames are not spliced together. A frame still missing data when the next frame starts
is dropped. An exact copy of the chunk just taken (a UDP duplicate) is ignored and counted.
Copies of the trigger and handshake (``camera.header_copies``) before the first chunk are
ignored; the first of each that arrives, in either order, announces the frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import cv2
import numpy as np

from core.camera import fec
from gcs.frames.frame import Frame

JPEG_TYPE = 0  # MAVLINK_DATA_STREAM_IMG_JPEG
CHUNK_BYTES = 253  # ENCAPSULATED_DATA.data length


@dataclass(slots=True)
class FrameCounters:
    """What happened to the frames announced on the link."""

    completed: int = 0
    dropped_incomplete: int = 0  # chunks lost, or the frame had no CAMERA_TRIGGER stamp
    dropped_late: int = 0  # complete, but not newer than the last delivered frame, or slow
    bad_handshake: int = 0
    decode_errors: int = 0
    ignored_chunks: int = 0  # chunks with no frame in assembly
    duplicate_chunks: int = 0  # exact repeats of the previous chunk (dropped, frame kept)
    repeated_headers: int = 0  # trigger / handshake copies (camera.header_copies), ignored

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(slots=True)
class FecCounters:
    """What the parity chunks did (docs/image-protocol.md, "Parity")."""

    recovered_frames: int = 0  # completed after rebuilding lost data chunks from parity
    recovered_chunks: int = 0  # data chunks rebuilt
    unrecoverable: int = 0  # dropped still missing data although parity had arrived
    parity_unused: int = 0  # not needed: frame or group already complete, none in assembly
    bad_parity: int = 0  # block number beyond the code, or a short data field

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(slots=True)
class _Partial:
    t_s: float
    seq: int
    width: int
    height: int
    size: int
    packets: int
    payload: int
    started_s: float | None
    buf: bytearray
    got: bytearray  # 1 per data chunk received
    need: list[int]  # data chunks of each parity group
    have: list[int]  # chunks (data + parity) held per group
    parity: list[dict[int, bytes]]  # per group: block number -> parity block
    data_received: int = 0
    parity_bytes: int = 0
    parity_seen: bool = False
    last_seqnr: int = -1
    last_raw: bytes | None = None

    @property
    def groups(self) -> int:
        return len(self.need)

    @property
    def shape(self) -> tuple[int, int, int, int, int]:
        """What its handshake said: (width, height, size, packets, payload)."""
        return self.width, self.height, self.size, self.packets, self.payload


class FrameReassembler:
    """State machine: CAMERA_TRIGGER -> DATA_TRANSMISSION_HANDSHAKE -> ENCAPSULATED_DATA*.

    max_size_bytes: largest accepted image; max_dim_px: largest accepted width or height;
    timeout_s: a frame whose assembly spans more receive time than this (when ``now_s`` is
    given to ``feed``) is dropped as late. A frame stamped no later than the last delivered
    one is late too, unless it is more than clock_reset_s older: then the vehicle's clock
    restarted, and the frame is accepted.
    """

    def __init__(
        self,
        max_size_bytes: int = 512 * 1024,
        max_dim_px: int = 4096,
        timeout_s: float = 1.0,
        clock_reset_s: float = 5.0,
    ) -> None:
        if min(max_size_bytes, max_dim_px, timeout_s, clock_reset_s) <= 0:
            raise ValueError("max_size_bytes, max_dim_px, timeout_s, clock_reset_s must be > 0")
        self.max_size_bytes = max_size_bytes
        self.max_dim_px = max_dim_px
        self.timeout_s = timeout_s
        self.clock_reset_s = clock_reset_s
        self.counters = FrameCounters()
        self.fec = FecCounters()
        self._trigger: tuple[float, int] | None = None
        # a handshake that came before any copy of its trigger, and its receive time
        self._announced: tuple[tuple[int, int, int, int, int], float | None] | None = None
        self._partial: _Partial | None = None
        self._last_t_s = -math.inf

    @property
    def buffered_bytes(self) -> int:
        """Image and parity bytes held by the frame in assembly (0 if none); at most
        max_size_bytes (plus one byte per data chunk of bookkeeping)."""
        p = self._partial
        return len(p.buf) + p.parity_bytes if p is not None else 0

    def feed(self, msg: object, now_s: float | None = None) -> Frame | None:
        """Consume one pymavlink message; returns the frame it completed, if any.

        Messages other than the three of the protocol are ignored. now_s: receive time [s]
        (optional), used only for the assembly timeout.
        """
        get_type = getattr(msg, "get_type", None)
        kind = get_type() if callable(get_type) else None
        if kind == "CAMERA_TRIGGER":
            self._on_trigger(msg)
        elif kind == "DATA_TRANSMISSION_HANDSHAKE":
            self._on_handshake(msg, now_s)
        elif kind == "ENCAPSULATED_DATA":
            return self._on_chunk(msg, now_s)
        return None

    def _abandon(self) -> None:
        if self._partial is not None:
            self.counters.dropped_incomplete += 1
            self.fec.unrecoverable += self._partial.parity_seen
            self._partial = None

    def _fresh(self) -> _Partial | None:
        """The frame in assembly if it has taken no chunk yet (header copies may follow)."""
        p = self._partial
        return p if p is not None and p.last_seqnr < 0 else None

    def _on_trigger(self, msg: object) -> None:
        try:
            t_us, seq = int(msg.time_usec), int(msg.seq)  # type: ignore[attr-defined]
        except (AttributeError, TypeError, ValueError, OverflowError):
            self._abandon()
            self._trigger = self._announced = None
            return
        trigger = (t_us * 1e-6, seq)
        fresh = self._fresh()
        if trigger == self._trigger or (fresh is not None and (fresh.t_s, fresh.seq) == trigger):
            self.counters.repeated_headers += 1  # a copy (camera.header_copies)
            return
        self._abandon()
        self._trigger = trigger
        announced, self._announced = self._announced, None
        if announced is not None:  # its handshake came first: an earlier trigger copy was lost
            self._start(*announced)

    def _on_handshake(self, msg: object, now_s: float | None) -> None:
        shape = self._valid_handshake(msg)
        fresh = self._fresh()
        if shape is not None and fresh is not None:
            if shape == fresh.shape:
                self.counters.repeated_headers += 1  # a copy (camera.header_copies)
                return
            self._partial, self._trigger = None, (fresh.t_s, fresh.seq)  # a newer handshake
        self._abandon()
        if shape is None:
            self._trigger = None
            self.counters.bad_handshake += 1
            return
        if self._trigger is None:  # wait for a trigger copy; no frame without its exposure time
            if self._announced is not None and self._announced[0] == shape:
                self.counters.repeated_headers += 1
                return
            if self._announced is not None:  # another frame's, whose trigger never came
                self.counters.dropped_incomplete += 1
            self._announced = (shape, now_s)
            return
        self._start(shape, now_s)

    def _start(self, shape: tuple[int, int, int, int, int], now_s: float | None) -> None:
        """Begin assembling the frame of the pending trigger and ``shape``."""
        assert self._trigger is not None
        trigger, self._trigger = self._trigger, None
        width, height, size, packets, payload = shape
        groups = fec.groups(packets)
        self._partial = _Partial(
            t_s=trigger[0],
            seq=trigger[1],
            width=width,
            height=height,
            size=size,
            packets=packets,
            payload=payload,
            started_s=now_s,
            buf=bytearray(size),
            got=bytearray(packets),
            need=[fec.group_size(packets, g) for g in range(groups)],
            have=[0] * groups,
            parity=[{} for _ in range(groups)],
        )

    def _valid_handshake(self, msg: object) -> tuple[int, int, int, int, int] | None:
        """(width, height, size, packets, payload) if the handshake is acceptable."""
        try:
            kind = int(msg.type)  # type: ignore[attr-defined]
            size, packets = int(msg.size), int(msg.packets)  # type: ignore[attr-defined]
            width, height = int(msg.width), int(msg.height)  # type: ignore[attr-defined]
            payload = int(msg.payload)  # type: ignore[attr-defined]
        except (AttributeError, TypeError, ValueError, OverflowError):
            return None
        ok = (
            kind == JPEG_TYPE
            and 0 < size <= self.max_size_bytes
            and 0 < payload <= CHUNK_BYTES
            and packets == math.ceil(size / payload)
            and 0 < width <= self.max_dim_px
            and 0 < height <= self.max_dim_px
        )
        return (width, height, size, packets, payload) if ok else None

    def _on_chunk(self, msg: object, now_s: float | None) -> Frame | None:
        p = self._partial
        try:
            seqnr = int(msg.seqnr)  # type: ignore[attr-defined]
            raw = bytes(msg.data[: p.payload]) if p is not None else b""  # type: ignore[attr-defined]
        except (AttributeError, TypeError, ValueError, OverflowError):
            seqnr, raw = -1, b""
        is_parity = fec.PARITY_BASE <= seqnr <= 0xFFFF
        if p is None:
            if self._announced is not None:  # no trigger copy arrived before the data
                self._announced = None
                self.counters.dropped_incomplete += 1
            if is_parity:
                self.fec.parity_unused += 1
            else:
                self.counters.ignored_chunks += 1
            return None
        if seqnr == p.last_seqnr and raw == p.last_raw:
            self.counters.duplicate_chunks += 1
            return None
        if seqnr <= p.last_seqnr:
            self._abandon()
            return None
        if seqnr < p.packets:
            return self._on_data(p, seqnr, raw, now_s)
        if is_parity and fec.fec_possible(p.packets):
            return self._on_parity(p, seqnr, raw, now_s)
        self._abandon()  # beyond the frame: its end, and maybe the next handshake, were lost
        return None

    def _on_data(self, p: _Partial, seqnr: int, raw: bytes, now_s: float | None) -> Frame | None:
        start = seqnr * p.payload
        n = min(p.payload, p.size - start)
        if len(raw) < n:
            self._abandon()
            return None
        p.buf[start : start + n] = raw[:n]
        p.got[seqnr] = 1
        p.data_received += 1
        p.have[seqnr % p.groups] += 1
        p.last_seqnr, p.last_raw = seqnr, raw
        if p.data_received < p.packets:
            return None
        self._partial = None
        return self._complete(p, now_s)

    def _on_parity(self, p: _Partial, seqnr: int, raw: bytes, now_s: float | None) -> Frame | None:
        tag, index = fec.split_parity_seqnr(seqnr)
        if tag != fec.frame_tag(p.seq):  # another frame's parity: this frame's end was lost
            self._abandon()
            return None
        p.last_seqnr, p.last_raw = seqnr, raw
        p.parity_seen = True
        group, block = index % p.groups, p.need[index % p.groups] + index // p.groups
        if len(raw) != p.payload or block >= fec.BLOCKS_MAX:
            self.fec.bad_parity += 1
            return None
        room = len(p.buf) + p.parity_bytes + p.payload <= self.max_size_bytes
        if p.have[group] >= p.need[group] or not room:
            self.fec.parity_unused += 1
            return None
        p.parity[group][block] = raw
        p.parity_bytes += p.payload
        p.have[group] += 1
        if any(h < k for h, k in zip(p.have, p.need, strict=True)):
            return None
        self._partial = None
        self._rebuild(p)
        return self._complete(p, now_s)

    def _rebuild(self, p: _Partial) -> None:
        """Fill the lost data chunks of every group from its data and parity blocks."""
        g = p.groups
        for group, parity in enumerate(p.parity):
            if not parity:
                continue  # no data lost in this group
            chunks = range(group, p.packets, g)  # block i of the group is data chunk chunks[i]
            blocks = {i: self._data_block(p, c) for i, c in enumerate(chunks) if p.got[c]}
            blocks.update(parity)
            data = fec.recover_group(p.need[group], blocks)
            for i, c in enumerate(chunks):
                if not p.got[c]:
                    start = c * p.payload
                    p.buf[start : start + p.payload] = data[i][: p.size - start]
                    self.fec.recovered_chunks += 1
        self.fec.recovered_frames += 1

    @staticmethod
    def _data_block(p: _Partial, chunk: int) -> bytes:
        """Data chunk ``chunk`` as the sender coded it: payload bytes, zero padded."""
        start = chunk * p.payload
        return bytes(p.buf[start : start + p.payload]).ljust(p.payload, b"\0")

    def _complete(self, p: _Partial, now_s: float | None) -> Frame | None:
        slow = (
            now_s is not None and p.started_s is not None and now_s - p.started_s > self.timeout_s
        )
        stale = self._last_t_s - self.clock_reset_s <= p.t_s <= self._last_t_s
        if stale or slow:
            self.counters.dropped_late += 1
            return None
        if jpeg_dimensions(p.buf) != (p.width, p.height):
            self.counters.decode_errors += 1
            return None
        image = cv2.imdecode(np.frombuffer(p.buf, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        if image is None or image.shape[:2] != (p.height, p.width):
            self.counters.decode_errors += 1
            return None
        self._last_t_s = p.t_s
        self.counters.completed += 1
        return Frame(t_s=p.t_s, seq=p.seq, image=image, jpeg=bytes(p.buf))


_SOF_MARKERS = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
_STANDALONE_MARKERS = frozenset([0x01, *range(0xD0, 0xD8)])


def jpeg_dimensions(buf: bytes | bytearray) -> tuple[int, int] | None:
    """(width, height) from a JPEG's SOF segment, None if it is not a well-formed JPEG header."""
    if len(buf) < 4 or buf[0] != 0xFF or buf[1] != 0xD8:
        return None
    i = 2
    while i + 4 <= len(buf):
        if buf[i] != 0xFF:
            return None
        marker = buf[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker in _STANDALONE_MARKERS:
            i += 2
            continue
        if marker in (0xD9, 0xDA):  # end of image or start of scan before any SOF
            return None
        length = (buf[i + 2] << 8) | buf[i + 3]
        if length < 2:
            return None
        if marker in _SOF_MARKERS:
            if i + 9 > len(buf):
                return None
            height = (buf[i + 5] << 8) | buf[i + 6]
            width = (buf[i + 7] << 8) | buf[i + 8]
            return width, height
        i += 2 + length
    return None
