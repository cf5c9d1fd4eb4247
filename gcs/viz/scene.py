"""What the flight's 3-D view draws once: the floor, the world's boxes (tables) and the camera
rig (intrinsics and mount) that gives the moving frustum.

World frame z up, metres, origin at the take-off point (the SLAM frame starts there too: its
origin is the floor below the vehicle at initialisation). The GCS does not import the
simulator: the boxes come from the ``world`` section of the settings (the scenario adds its
table there), the rig from the SLAM's camera model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from core.settings import Settings
from plugins.base import FloatArray

FLOOR_MARGIN_M = 1.0  # floor drawn this far beyond the boxes and the take-off point
MIN_FLOOR_HALF_M = 1.5


@dataclass(frozen=True, slots=True)
class CameraRig:
    """A pinhole camera on the vehicle body.

    k_px: (3, 3) intrinsics [px]; width_px, height_px: image size; r_body_camera: (3, 3) whose
    columns are the camera (OpenCV: x right, y down, z forward) axes in the body frame (FLU);
    offset_body_m: camera centre in the body frame (3,) [m].
    """

    k_px: FloatArray
    width_px: int
    height_px: int
    r_body_camera: FloatArray
    offset_body_m: FloatArray

    @classmethod
    def of(cls, camera: Any) -> CameraRig:
        """From the SLAM's camera model (attributes k, width_px, height_px, r_bc,
        offset_body_m)."""
        return cls(
            np.asarray(camera.k, float),
            int(camera.width_px),
            int(camera.height_px),
            np.asarray(camera.r_bc, float),
            np.asarray(camera.offset_body_m, float),
        )


@dataclass(frozen=True, slots=True)
class Scene:
    """The static 3-D content: the floor square (half side [m], centred on floor_centre_m) at
    z = 0, boxes as (min corner (N, 3), size (N, 3)) [m], and the camera rig (None: no
    frustum)."""

    floor_centre_m: FloatArray
    floor_half_m: float
    box_mins_m: FloatArray
    box_sizes_m: FloatArray
    rig: CameraRig | None

    @classmethod
    def from_settings(cls, settings: Settings, camera: Any | None = None) -> Scene:
        """The floor and the boxes of ``settings.world``; ``camera``: the SLAM's camera model."""
        boxes = settings.world.boxes
        mins = np.array([[b.x_min_m, b.y_min_m, 0.0] for b in boxes]).reshape(-1, 3)
        maxs = np.array([[b.x_max_m, b.y_max_m, b.height_m] for b in boxes]).reshape(-1, 3)
        lo = np.minimum(mins[:, :2].min(axis=0, initial=0.0), 0.0)
        hi = np.maximum(maxs[:, :2].max(axis=0, initial=0.0), 0.0)
        centre = np.append((lo + hi) / 2.0, 0.0)
        half = max(float(np.max(hi - lo)) / 2.0 + FLOOR_MARGIN_M, MIN_FLOOR_HALF_M)
        rig = None if camera is None else CameraRig.of(camera)
        return cls(centre, half, mins, maxs - mins, rig)

    def floor_corners_m(self) -> FloatArray:
        """The floor square's 4 corners (4, 3), counter-clockwise seen from above."""
        signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
        return np.column_stack([self.floor_centre_m[:2] + self.floor_half_m * signs, np.zeros(4)])
