"""New map points from two keyframes with known (SLAM) poses.

Candidate pairs are unmatched keypoints whose descriptors agree and which lie within
``EPIPOLAR_PX`` of each other's epipolar line. Each pair has two hypotheses:

- the floor prior: the ray of the newer keyframe meets the map's floor plane z = 0 (eq. 2.8
  with the SLAM's own pose, never the altimeter). Kept if it also reprojects within
  ``max_reprojection_px`` in the older keyframe while the pair is able to tell: moving the point
  by ``FLOOR_TEST_DEPTH`` of its depth must shift that reprojection by more than the tolerance
  (otherwise a table top seen from a short baseline would pass as floor). The plane pins the
  height exactly, so a long descent does not accumulate depth noise;
- otherwise cv2.triangulatePoints: kept if at least ``min_depth_m`` in front of both cameras,
  reprojecting within
  ``max_reprojection_px`` in both, with rays meeting at ``min_parallax_deg`` or more. A table top
  fails the floor test and is mapped at its triangulated height.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from core.camera.model import CameraModel, Extrinsics
from gcs.slam.geometry import projection_matrix
from gcs.slam.map import Keyframe
from gcs.slam.matching import best_unique, hamming
from plugins.base import FloatArray

EPIPOLAR_PX = 2.0
FLOOR_TEST_DEPTH = 0.25  # relative depth change the floor test must be able to detect


@dataclass(frozen=True, slots=True)
class NewPoints:
    """Triangulated points (N, 3) [m] and the keypoint indices in keyframes a and b."""

    points_m: FloatArray
    idx_a: np.ndarray
    idx_b: np.ndarray


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def fundamental(k: FloatArray, a: Extrinsics, b: Extrinsics) -> FloatArray:
    """F with x_b^T F x_a = 0 for pixels x_a in camera a and x_b in camera b."""
    r_ba = b.r_cw @ a.r_cw.T
    t_ba = b.t_cw - r_ba @ a.t_cw
    k_inv = np.linalg.inv(k)
    return k_inv.T @ _skew(t_ba) @ r_ba @ k_inv


def _epipolar_distance(f: FloatArray, uv_a: FloatArray, uv_b: FloatArray) -> FloatArray:
    """(Na, Nb) distance [px] of each point b from the epipolar line of each point a."""
    ha = np.column_stack([uv_a, np.ones(len(uv_a))])
    hb = np.column_stack([uv_b, np.ones(len(uv_b))])
    lines = ha @ f.T  # (Na, 3) lines in image b
    return np.abs(lines @ hb.T) / np.linalg.norm(lines[:, :2], axis=1)[:, None]


def triangulate(
    camera: CameraModel,
    kf_a: Keyframe,
    kf_b: Keyframe,
    min_parallax_deg: float,
    max_reprojection_px: float,
    min_depth_m: float = 0.05,
) -> NewPoints:
    """Points seen by both keyframes but not yet in the map, at least ``min_depth_m`` in front
    of both cameras."""
    free_a = np.flatnonzero(kf_a.point_ids < 0)
    free_b = np.flatnonzero(kf_b.point_ids < 0)
    empty = NewPoints(np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
    if len(free_a) == 0 or len(free_b) == 0:
        return empty
    fa, fb = kf_a.features, kf_b.features
    dist = _epipolar_distance(
        fundamental(camera.k, kf_a.pose, kf_b.pose), fa.uv_px[free_a], fb.uv_px[free_b]
    )
    ia, ib = np.nonzero(dist < EPIPOLAR_PX)
    ia, ib = free_a[ia], free_b[ib]
    qa, qb = best_unique(ia, ib, hamming(fa.desc[ia], fb.desc[ib]), ratio=0.8)
    if len(qa) == 0:
        return empty
    floor, depth_b = camera.intersect_plane(fb.uv_px[qb], kf_b.pose, plane_z_m=0.0)
    floor_ok = np.isfinite(depth_b)
    uv_floor_a, depth_a = camera.project(np.nan_to_num(floor), kf_a.pose)
    nearer = kf_b.pose.centre_m + (1.0 - FLOOR_TEST_DEPTH) * (floor - kf_b.pose.centre_m)
    uv_nearer_a, _ = camera.project(np.nan_to_num(nearer), kf_a.pose)
    with np.errstate(invalid="ignore"):
        floor_ok &= (
            (depth_a > 0.05)
            & (np.linalg.norm(uv_floor_a - fa.uv_px[qa], axis=1) < max_reprojection_px)
            & (np.linalg.norm(uv_nearer_a - uv_floor_a, axis=1) > 2.0 * max_reprojection_px)
        )
    pa, pb = projection_matrix(camera, kf_a.pose), projection_matrix(camera, kf_b.pose)
    xh = cv2.triangulatePoints(pa, pb, fa.uv_px[qa].T.copy(), fb.uv_px[qb].T.copy())
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (xh[:3] / xh[3]).T
    keep = np.isfinite(x).all(axis=1)
    for pose, uv in ((kf_a.pose, fa.uv_px[qa]), (kf_b.pose, fb.uv_px[qb])):
        proj, depth = camera.project(np.nan_to_num(x), pose)
        with np.errstate(invalid="ignore"):
            keep &= (depth > min_depth_m) & (
                np.linalg.norm(proj - uv, axis=1) < max_reprojection_px
            )
    ray_a = x - kf_a.pose.centre_m
    ray_b = x - kf_b.pose.centre_m
    cos = (ray_a * ray_b).sum(axis=1) / (
        np.linalg.norm(ray_a, axis=1) * np.linalg.norm(ray_b, axis=1) + 1e-12
    )
    keep &= cos < np.cos(np.radians(min_parallax_deg))
    x[floor_ok] = floor[floor_ok]
    keep |= floor_ok
    return NewPoints(x[keep], qa[keep], qb[keep])
