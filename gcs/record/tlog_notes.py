"""The ground station's own records written into the flight's .tlog.

They are recorded, not sent: the vehicle never sees them. With them a .tlog holds the whole
flight-log contract (``gcs convert``) and what ``gcs replay`` needs, not only what the vehicle
said. They come from their own component, :data:`NOTES_COMPONENT` (MAV_COMP_ID_LOG) of the
GCS's system, numbered 0, 1, 2, ... on their own, so tools that count sequence gaps per
component (pymavlink's ``mavloss``) see neither them nor the link's sent packets as lost.

- ``NAMED_VALUE_FLOAT`` per outer-loop step: the signals of :data:`NOTE_NAMES`.
- ``DEBUG_FLOAT_ARRAY`` :data:`FRAME_NOTE` per camera frame the mission took, written after the
  setpoint it gave (so it never delays one): time_usec = the frame's exposure time t, data =
  :data:`FRAME_FIELDS` as offsets from t [s, vehicle clock, float32; NaN when none]: the sample
  times of the altitude, vertical speed and attitude it was processed with, the guard's
  "now" and last-telemetry time and, on the SLAM's initialisation frame, the DISTANCE_SENSOR
  sample its scale came from (``gcs.app.slam_scale``), so that a replay uses exactly the same
  inputs.
- A frame of a video source (not in the .tlog otherwise) as image-protocol messages
  (:func:`frame_image`, JPEG quality :data:`VIDEO_JPEG_QUALITY`), before its ``FRAME_IN``.
- With ``record.images: side_file`` instead, every processed frame's JPEG goes to the side
  file (``gcs.record.frame_file``) and a ``DEBUG_FLOAT_ARRAY`` :data:`FRAME_JPEG_NOTE` points
  to it, before its ``FRAME_IN``: time_usec = t, array_id = the frame number (mod 65536), data
  = offset // 65536, offset % 65536, length [bytes] (exact in float32).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from core.camera.image_protocol import frame_messages, jpeg_encode
from core.flightlog.notes import NOTE_NAMES
from gcs.link.tlog import TlogWriter
from gcs.record.frame_file import FrameFileWriter

NOTES_COMPONENT = mavlink2.MAV_COMP_ID_LOG
"""The component id of the recorded-only notes (155, "logging component")."""

FRAME_NOTE = "FRAME_IN"
"""DEBUG_FLOAT_ARRAY name of the per-frame input record."""
FRAME_JPEG_NOTE = "FRAME_JPG"
"""DEBUG_FLOAT_ARRAY name of the pointer to a frame in the side file."""
FRAME_FIELDS = ("altitude_t", "vz_t", "attitude_t", "guard_now", "link_rx_t", "range_t")
"""The record's data, each minus the frame's time [s]."""
DEBUG_ARRAY_LENGTH = 58  # DEBUG_FLOAT_ARRAY.data
VIDEO_JPEG_QUALITY = 95
"""Recorded video frames are JPEG (the image protocol's type), so a replay of a video-source
flight sees them slightly changed, not bit-identical."""


class TlogNotes:
    """Packs GCS records from ``system``/``component`` into ``tlog``, numbering them."""

    def __init__(
        self,
        tlog: TlogWriter,
        system: int,
        component: int = NOTES_COMPONENT,
        frame_file: FrameFileWriter | None = None,
    ) -> None:
        self._tlog = tlog
        self.frame_file = frame_file  # record.images: side_file
        self._mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)

    def _record(self, msg: mavlink2.MAVLink_message) -> None:
        self._tlog.write(bytes(msg.pack(self._mav)))
        self._mav.seq = (self._mav.seq + 1) % 256

    def write(self, t_s: float, values: Mapping[str, float | None]) -> None:
        """Record ``values`` (flight-log column names) at vehicle time ``t_s`` [s]."""
        boot_ms = max(0, round(t_s * 1e3)) & 0xFFFFFFFF
        for column, value in values.items():
            if value is None or column not in NOTE_NAMES:
                continue
            self._record(
                self._mav.named_value_float_encode(boot_ms, NOTE_NAMES[column].encode(), value)
            )

    def frame_image(self, t_s: float, seq: int, image: np.ndarray) -> None:
        """Record one frame (exposure time ``t_s`` [s], vehicle clock) as the image protocol's
        trigger, handshake and chunks (no parity: the .tlog loses nothing)."""
        height, width = image.shape[:2]
        jpeg = jpeg_encode(image, VIDEO_JPEG_QUALITY)
        for msg in frame_messages(jpeg, width, height, VIDEO_JPEG_QUALITY, t_s, seq):
            self._record(msg)

    def frame(self, t_s: float, seq: int, image: np.ndarray, jpeg: bytes | None) -> None:
        """Record a processed frame's pixels: into the side file when there is one (``jpeg``
        as received, else ``image`` encoded), else a video source's frame (``jpeg`` None)
        into the .tlog; a MAVLink frame is in the .tlog already."""
        if self.frame_file is not None:
            data = jpeg if jpeg is not None else jpeg_encode(image, VIDEO_JPEG_QUALITY)
            self.frame_jpeg(t_s, seq, *self.frame_file.write(data))
        elif jpeg is None:
            self.frame_image(t_s, seq, image)

    def frame_jpeg(self, t_s: float, seq: int, offset: int, length: int) -> None:
        """Record that frame ``seq`` exposed at ``t_s`` [s] is ``length`` bytes of JPEG at
        ``offset`` of the side file."""
        data = [float(offset // 65536), float(offset % 65536), float(length)]
        data += [0.0] * (DEBUG_ARRAY_LENGTH - len(data))
        self._record(
            self._mav.debug_float_array_encode(
                max(0, round(t_s * 1e6)), FRAME_JPEG_NOTE.encode(), seq & 0xFFFF, data
            )
        )

    def frame_taken(
        self,
        frame_t_s: float,
        altitude_t_s: float | None,
        vz_t_s: float | None,
        attitude_t_s: float | None,
        guard_now_s: float | None = None,
        link_rx_s: float | None = None,
        range_t_s: float | None = None,
    ) -> None:
        """Record that the frame exposed at ``frame_t_s`` [s] is processed now, with the
        telemetry samples of these vehicle times [s] and the guard's times (None: none)."""
        times = (altitude_t_s, vz_t_s, attitude_t_s, guard_now_s, link_rx_s, range_t_s)
        data = [math.nan if v is None else v - frame_t_s for v in times]
        data += [0.0] * (DEBUG_ARRAY_LENGTH - len(data))  # trailing zeros are not sent
        self._record(
            self._mav.debug_float_array_encode(
                max(0, round(frame_t_s * 1e6)), FRAME_NOTE.encode(), 0, data
            )
        )
