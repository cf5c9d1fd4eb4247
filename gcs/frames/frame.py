"""The unit every frame source yields."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Frame:
    """A decoded camera image.

    t_s: exposure time [s] in the vehicle's clock (CAMERA_TRIGGER.time_usec) for MAVLink
    frames, receive time in the ground station's clock for a video source.
    seq: frame number from the source. image: (H, W) grayscale or (H, W, 3) BGR uint8.
    jpeg: the JPEG the image was decoded from, when it came as one (the MAVLink image
    protocol), kept so that a recording stores it as received.
    """

    t_s: float
    seq: int
    image: np.ndarray
    jpeg: bytes | None = None
