"""The GE detector's input: 100x100 gray frames and the dense optical flow between two of them
(thesis 5.3.1)."""

from __future__ import annotations

import cv2
import numpy as np

FRAME_PX = 100
"""Side of the square frames the detector sees (thesis 5.3.1: images resized to 100x100)."""
FARNEBACK = {
    "pyr_scale": 0.5,
    "levels": 3,
    "winsize": 9,
    "iterations": 3,
    "poly_n": 5,
    "poly_sigma": 1.1,
    "flags": 0,
}


def dense_flow(prev: np.ndarray, cur: np.ndarray) -> np.ndarray:
    """Farneback flow (H, W, 2) float32 [px/frame] from gray frame ``prev`` to ``cur``."""
    return cv2.calcOpticalFlowFarneback(prev, cur, None, **FARNEBACK)


def to_frame(camera_image: np.ndarray) -> np.ndarray:
    """The detector's (FRAME_PX, FRAME_PX) gray frame from a rendered image."""
    gray = (
        camera_image if camera_image.ndim == 2 else cv2.cvtColor(camera_image, cv2.COLOR_BGR2GRAY)
    )
    return cv2.resize(gray, (FRAME_PX, FRAME_PX), interpolation=cv2.INTER_AREA)
