"""Recovery after tracking loss: match the frame against every map point, then PnP RANSAC.

No pose prior is used (the vehicle may have moved while lost); a candidate pose is accepted
only with enough inliers, after a second, projection-guided matching pass from that pose.
"""

from __future__ import annotations

import numpy as np

from core.camera.model import CameraModel
from gcs.slam.features import Features
from gcs.slam.local_map import match_local
from gcs.slam.map import SlamMap
from gcs.slam.matching import match_all
from gcs.slam.tracking import PnpResult, solve_pnp

RELOC_ITERATIONS = 300
RELOC_REPROJECTION_PX = 3.0


def relocalise(
    camera: CameraModel,
    slam_map: SlamMap,
    features: Features,
    radius_px: float,
    reprojection_px: float,
    min_inliers: int,
) -> tuple[PnpResult, np.ndarray, np.ndarray] | None:
    """(PnpResult, point ids (N,), keypoint ids (N,)) of the recovered pose, or None."""
    ids = slam_map.alive_ids()
    qi, ti = match_all(features.desc, slam_map.desc[ids])
    if len(qi) < min_inliers:
        return None
    first = solve_pnp(
        slam_map.points_m[ids[ti]],
        features.uv_px[qi],
        features.sigma_px[qi],
        camera.k,
        None,
        RELOC_REPROJECTION_PX,
        RELOC_ITERATIONS,
    )
    if first.pose is None or first.n_inliers < min_inliers:
        return None
    pt_ids, kp_ids, _ = match_local(camera, slam_map, first.pose, features, radius_px)
    result = solve_pnp(
        slam_map.points_m[pt_ids],
        features.uv_px[kp_ids],
        features.sigma_px[kp_ids],
        camera.k,
        first.pose,
        reprojection_px,
        RELOC_ITERATIONS,
    )
    if result.pose is None or result.n_inliers < min_inliers:
        return None
    return result, pt_ids, kp_ids
