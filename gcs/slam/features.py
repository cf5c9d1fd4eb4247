"""ORB keypoints and descriptors of one frame (the SLAM's only image processing)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from plugins.base import FloatArray


@dataclass(frozen=True, slots=True)
class Features:
    """Keypoints of one frame.

    uv_px: (N, 2) pixel positions; octave: (N,) pyramid level; desc: (N, 32) ORB descriptors;
    sigma_px: (N,) position noise, 1 px scaled by the level's scale factor.
    """

    uv_px: FloatArray
    octave: np.ndarray
    desc: np.ndarray
    sigma_px: FloatArray

    def __len__(self) -> int:
        return len(self.uv_px)

    @classmethod
    def empty(cls) -> Features:
        return cls(
            np.zeros((0, 2)),
            np.zeros(0, dtype=np.int32),
            np.zeros((0, 32), dtype=np.uint8),
            np.zeros(0),
        )


def level_to_image_maps(
    width_px: int, height_px: int, n_levels: int, scale_factor: float
) -> FloatArray:
    """(n_levels, 2, 2) per-level [scale, offset] of x and y mapping an ORB keypoint to pixels.

    cv2.ORB reports ``pt = p_level * scaleFactor**level``, but each pyramid level is a
    ``cv2.resize`` (pixel centres aligned, sizes rounded) of the previous one, so the true image
    position is ``(p_level + 0.5) * W / W_level - 0.5`` composed over the levels: up to ~0.7 px
    of bias at the top level, which would bend the map under a scale change (descent).
    """
    maps = np.zeros((n_levels, 2, 2))
    maps[0] = [[1.0, 0.0], [1.0, 0.0]]
    prev = np.array([width_px, height_px], dtype=np.float64)
    for level in range(1, n_levels):
        scale = scale_factor**level
        size = np.array([round(width_px / scale), round(height_px / scale)], dtype=np.float64)
        step = prev / size  # x_prev = (x + 0.5) * step - 0.5
        a_prev, b_prev = maps[level - 1, :, 0], maps[level - 1, :, 1]
        maps[level, :, 0] = a_prev * step
        maps[level, :, 1] = a_prev * (0.5 * step - 0.5) + b_prev
        prev = size
    return maps


class OrbExtractor:
    """cv2.ORB with settings chosen for speed at 320x240 (FAST score, few pyramid levels);
    keypoints are returned at their exact image positions (see :func:`level_to_image_maps`)."""

    def __init__(
        self, n_features: int, n_levels: int, scale_factor: float, fast_threshold: int
    ) -> None:
        self.scale_factor = scale_factor
        self.n_levels = n_levels
        self._maps: dict[tuple[int, int], FloatArray] = {}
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
        if not isinstance(image, np.ndarray) or image.ndim not in (2, 3):
            raise ValueError("SLAM images must be (H, W) grey or (H, W, 3) BGR numpy arrays")
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        if image.dtype != np.uint8:
            raise ValueError(f"SLAM images must be uint8, got {image.dtype}")
        keypoints, desc = self._orb.detectAndCompute(image, None)
        if desc is None or not keypoints:
            return Features.empty()
        octave = np.array([kp.octave for kp in keypoints], dtype=np.int32)
        shape = (image.shape[1], image.shape[0])
        if shape not in self._maps:
            self._maps[shape] = level_to_image_maps(*shape, self.n_levels, self.scale_factor)
        maps = self._maps[shape][octave]
        reported = np.array([kp.pt for kp in keypoints], dtype=np.float64)
        scale = self.scale_factor ** octave.astype(np.float64)
        uv = (reported / scale[:, None]) * maps[:, :, 0] + maps[:, :, 1]
        return Features(uv, octave, desc, scale)
