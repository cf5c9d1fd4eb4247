"""ORB keypoints and descriptors of one frame (the SLAM's only image processing)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from plugins.base import FloatArray


@dataclass(frozen=True, slots=True)
class Features:
    """Keypoints of one frame.

    uv_px: (N, 2) pixel positions; octave: (N,) pyramid level; desc: (N, 32) ORB descriptors.
    """

    uv_px: FloatArray
    octave: np.ndarray
    desc: np.ndarray

    def __len__(self) -> int:
        return len(self.uv_px)

    @classmethod
    def empty(cls) -> Features:
        return cls(np.zeros((0, 2)), np.zeros(0, dtype=np.int32), np.zeros((0, 32), dtype=np.uint8))


class OrbExtractor:
    """cv2.ORB with settings chosen for speed at 320x240 (FAST score, few pyramid levels)."""

    def __init__(
        self, n_features: int, n_levels: int, scale_factor: float, fast_threshold: int
    ) -> None:
        self.scale_factor = scale_factor
        self._orb = cv2.ORB_create(
            nfeatures=n_features,
            scaleFactor=scale_factor,
            nlevels=n_levels,
            edgeThreshold=15,
            patchSize=15,
            fastThreshold=fast_threshold,
            scoreType=cv2.ORB_FAST_SCORE,
        )

    def extract(self, image: np.ndarray) -> Features:
        """Keypoints of a grey (H, W) or BGR (H, W, 3) uint8 image."""
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        if image.dtype != np.uint8:
            raise ValueError(f"SLAM images must be uint8, got {image.dtype}")
        keypoints, desc = self._orb.detectAndCompute(image, None)
        if desc is None or not keypoints:
            return Features.empty()
        uv = np.array([kp.pt for kp in keypoints], dtype=np.float64)
        octave = np.array([kp.octave for kp in keypoints], dtype=np.int32)
        return Features(uv, octave, desc)
