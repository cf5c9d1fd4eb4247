"""The unit every frame source yields."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Frame:
    """A decoded camera image.

    t_s: exposure time [s] in the vehicle's clock (CAMERA_TRIGGER.time_usec) for MAVLink
    frames; for a video source, the capture time in the ground station's clock where the
    stream carries one (RTP timestamps, PTS), else the receive time.
    seq: frame number from the source. image: (H, W) grayscale or (H, W, 3) BGR uint8.
    jpeg: the JPEG the image was decoded from, when it came as one (the MAVLink image
    protocol), kept so that a recording stores it as received.
    latency_s: measured capture -> receive delay [s, wall] when the source can measure it
    (RTCP sender reports on a synchronised clock), else None.
    """

    t_s: float
    seq: int
    image: np.ndarray
    jpeg: bytes | None = None
    latency_s: float | None = None
