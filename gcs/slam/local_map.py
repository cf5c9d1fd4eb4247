"""The local map of a predicted pose: map points that project into the image, matched to the
frame's keypoints near their predicted pixels."""

from __future__ import annotations

import numpy as np

from gcs.slam.features import Features
from gcs.slam.geometry import in_image
from gcs.slam.map import SlamMap
from gcs.slam.matching import match_by_projection
from sitl.camera.model import CameraModel, Extrinsics

MIN_DEPTH_M = 0.05


def visible_points(camera: CameraModel, slam_map: SlamMap, pose: Extrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Ids of live map points in front of ``pose`` and inside the image, and their pixels."""
    ids = slam_map.alive_ids()
    uv, depth = camera.project(slam_map.points_m[ids], pose)
    keep = (depth > MIN_DEPTH_M) & in_image(camera, uv)
    return ids[keep], uv[keep]


def match_local(
    camera: CameraModel, slam_map: SlamMap, pose: Extrinsics, features: Features, radius_px: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(point ids, keypoint ids) of matches near the projections from ``pose``, and the ids of
    every visible point (for the map's visibility statistics)."""
    ids, uv = visible_points(camera, slam_map, pose)
    pi, ki = match_by_projection(uv, slam_map.desc[ids], features.uv_px, features.desc, radius_px)
    return ids[pi], ki, ids
