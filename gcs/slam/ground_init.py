"""The initial metric map from one faultless altitude: synthetic ground-plane depth, eq. (2.8).

The ray l = [(u - cx)/f, (v - cy)/f, 1] of each keypoint meets the floor z = 0 at depth
d = (n . n) / (l . n), n the camera-frame vector to the foot of the camera on the floor
(:meth:`CameraModel.intersect_plane`). The camera pose comes from the altitude and the IMU attitude;
the world frame is z up with its origin on the floor below the vehicle. Used only here (and as a
prior); the altimeter is never read again after initialisation.
"""

from __future__ import annotations

import numpy as np

from core.camera.model import CameraModel, Extrinsics
from gcs.slam.features import Features
from plugins.base import FloatArray

MIN_GRAZING_DEG = 15.0  # rays flatter than this above the floor give unreliable depth


def init_pose(camera: CameraModel, altitude_m: float, q_body_to_world: FloatArray) -> Extrinsics:
    """Camera extrinsics of the vehicle at (0, 0, altitude_m) with attitude ``q_body_to_world``."""
    if not np.isfinite(altitude_m) or altitude_m <= 0.0:
        raise ValueError(
            f"initialisation altitude must be a positive number of metres, got {altitude_m}"
        )
    return camera.world_to_camera(np.array([0.0, 0.0, altitude_m]), q_body_to_world)


def ground_map_points(
    camera: CameraModel, extr: Extrinsics, features: Features
) -> tuple[FloatArray, np.ndarray]:
    """Floor points (M, 3) under the keypoints whose rays hit the floor steeply enough, and the
    indices (M,) of those keypoints."""
    points, depth = camera.intersect_plane(features.uv_px, extr, plane_z_m=0.0)
    rays_w = points - extr.centre_m
    with np.errstate(invalid="ignore"):
        sin_grazing = -rays_w[:, 2] / np.linalg.norm(rays_w, axis=1)
        ok = np.isfinite(depth) & (sin_grazing > np.sin(np.radians(MIN_GRAZING_DEG)))
    idx = np.flatnonzero(ok)
    return points[idx], idx
