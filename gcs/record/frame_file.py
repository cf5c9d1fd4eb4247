"""The recording's camera frames in a compact side file beside the .tlog
(``record.images: side_file``), instead of the image stream's packets inside it.

The side file (``flight.mjpeg``) is the processed frames' JPEGs one after the other, exactly
as received (a MAVLink frame's bytes as reassembled, so a replay decodes the same pixels; a
video source's frame JPEG-encoded as in the .tlog mode), readable by any MJPEG tool
(``ffmpeg -f mjpeg -i flight.mjpeg``). The .tlog points to each frame with a note
(:meth:`gcs.record.tlog_notes.TlogNotes.frame_jpeg`: its time, number, offset and length)
and carries no DATA_TRANSMISSION_HANDSHAKE / ENCAPSULATED_DATA of the camera: without the
FEC parity, the repeated headers and the 27 bytes of framing per 253-byte chunk the whole
recording takes 0.64x the bytes at the default camera (10.3 instead of 16.1 MB per simulated
minute, docs/reliability.md). CAMERA_TRIGGER stays in the .tlog.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from core.mavlink.encodings import packet_message_id
from gcs.frames.frame import Frame
from gcs.link.connection import PacketTap

FRAME_FILE = "flight.mjpeg"
IMAGE_CHUNK_IDS = frozenset({130, 131})  # DATA_TRANSMISSION_HANDSHAKE, ENCAPSULATED_DATA


class FrameFileError(ValueError):
    """A frame note that does not point at a JPEG of the side file."""


def without_image_chunks(tap: PacketTap) -> PacketTap:
    """``tap`` for every packet but the image stream's handshakes and chunks."""

    def filtered(packet: bytes, unix_time_s: float) -> None:
        if packet_message_id(packet) not in IMAGE_CHUNK_IDS:
            tap(packet, unix_time_s)

    return filtered


class FrameFileWriter:
    """Appends JPEGs to the side file; :meth:`write` returns where each went."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file = path.open("wb")
        self.bytes_written = 0

    def write(self, jpeg: bytes) -> tuple[int, int]:
        """Append one JPEG; (offset, length) [bytes] in the file."""
        offset = self.bytes_written
        self._file.write(jpeg)
        self._file.flush()  # a crash loses no frame the .tlog points to
        self.bytes_written += len(jpeg)
        return offset, len(jpeg)

    def close(self) -> None:
        self._file.close()


class FrameFileReader:
    """Reads the frames the .tlog's notes point to."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def frame(self, t_s: float, seq: int, offset: int, length: int) -> Frame:
        """The frame at ``offset`` (``length`` bytes), decoded as the reassembler decodes."""
        try:
            with self.path.open("rb") as f:
                f.seek(offset)
                jpeg = f.read(length)
        except OSError as err:
            raise FrameFileError(
                f"{self.path}: the .tlog points to frames in it: {type(err).__name__}: {err}"
            ) from None
        image = None
        if len(jpeg) == length and jpeg[:2] == b"\xff\xd8":
            image = cv2.imdecode(np.frombuffer(jpeg, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise FrameFileError(
                f"{self.path}: no JPEG at bytes {offset}..{offset + length} (frame {seq})"
            )
        return Frame(t_s=t_s, seq=seq, image=image, jpeg=jpeg)
