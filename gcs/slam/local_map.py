"""The local map of a predicted pose: map points that project into the image, matched to the
frame's keypoints near their predicted pixels."""

from __future__ import annotations

import numpy as np

from core.camera.model import CameraModel, Extrinsics
from gcs.slam.features import Features
from gcs.slam.geometry import in_image
from gcs.slam.map import SlamMap
from gcs.slam.matching import match_by_projection
from plugins.base import FloatArray

MIN_DEPTH_M = 0.05


def visible_points(
    camera: CameraModel, slam_map: SlamMap, pose: Extrinsics
) -> tuple[np.ndarray, np.ndarray, FloatArray]:
    """Ids of live map points in front of ``pose`` and inside the image, their pixels and the
    keypoint noise (scale ** level) they are predicted to appear with from there."""
    ids = slam_map.alive_ids()
    uv, depth = camera.project(slam_map.points_m[ids], pose)
    keep = (depth > MIN_DEPTH_M) & in_image(camera, uv)
    ids = ids[keep]
    distance = np.linalg.norm(slam_map.points_m[ids] - pose.centre_m, axis=1)
    return ids, uv[keep], slam_map.level0_distance_m[ids] / distance


def match_local(
    camera: CameraModel, slam_map: SlamMap, pose: Extrinsics, features: Features, radius_px: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(point ids, keypoint ids) of matches near the projections from ``pose``, and the ids of
    every visible point (for the map's visibility statistics)."""
    ids, uv, sigma = visible_points(camera, slam_map, pose)
    pi, ki = match_by_projection(
        uv, slam_map.desc[ids], sigma, features.uv_px, features.desc, features.sigma_px, radius_px
    )
    return ids[pi], ki, ids
