"""Descriptor association: map points to keypoints near their predicted pixels, or globally.

Hamming distances are computed only for the candidate pairs that pass the pixel gate, with
``np.bitwise_count`` on 64-bit words (a full distance matrix would cost ~15 ms per frame).
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial import cKDTree

from plugins.base import FloatArray

MAX_HAMMING = 64  # of 256 bits
RATIO = 0.9  # best / second-best distance, within a gate
MAX_LEVEL_RATIO = 1.45  # keypoint vs predicted scale (about two pyramid levels of 1.2)


def hamming(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamming distance of two (N, 32) uint8 descriptor arrays."""
    return np.bitwise_count(a.view(np.uint64) ^ b.view(np.uint64)).sum(axis=1)


def _best_per_train(q: np.ndarray, t: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Of matches (query q, train t, distance d), keep the closest one per train item."""
    if len(q) == 0:
        return q, t
    order = np.lexsort((d, t))
    q, t = q[order], t[order]
    first = np.r_[True, t[1:] != t[:-1]]
    return q[first], t[first]


def best_unique(
    query: np.ndarray, train: np.ndarray, dist: np.ndarray, ratio: float
) -> tuple[np.ndarray, np.ndarray]:
    """One train item per query (best distance, ratio-tested), then one query per train item."""
    if len(query) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    order = np.lexsort((dist, query))
    q, t, d = query[order], train[order], dist[order]
    first = np.r_[True, q[1:] != q[:-1]]
    idx = np.flatnonzero(first)
    second = idx + 1
    has_second = ~np.r_[first[1:], True][idx]
    d_second = np.where(has_second, d[np.minimum(second, len(q) - 1)], np.iinfo(np.int64).max)
    keep = (d[idx] <= MAX_HAMMING) & (d[idx] < ratio * d_second)
    return _best_per_train(q[idx[keep]], t[idx[keep]], d[idx[keep]])


def match_by_projection(
    proj_uv: FloatArray,
    proj_desc: np.ndarray,
    proj_sigma: FloatArray,
    kp_uv: FloatArray,
    kp_desc: np.ndarray,
    kp_sigma: FloatArray,
    radius_px: float,
    ratio: float = RATIO,
) -> tuple[np.ndarray, np.ndarray]:
    """Indices (proj_i, kp_i) of projected map points matched to keypoints within ``radius_px``
    whose pyramid scale (sigma) is within MAX_LEVEL_RATIO of the predicted one."""
    if len(proj_uv) == 0 or len(kp_uv) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    pairs = cKDTree(proj_uv).sparse_distance_matrix(
        cKDTree(kp_uv), radius_px, output_type="ndarray"
    )
    qi, ti = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    level_ok = np.abs(np.log(kp_sigma[ti] / proj_sigma[qi])) <= np.log(MAX_LEVEL_RATIO)
    qi, ti = qi[level_ok], ti[level_ok]
    return best_unique(qi, ti, hamming(proj_desc[qi], kp_desc[ti]), ratio)


def match_all(
    query_desc: np.ndarray, train_desc: np.ndarray, ratio: float = 0.8
) -> tuple[np.ndarray, np.ndarray]:
    """Brute-force mutual-unique matches (query_i, train_i) with a ratio test (no geometry)."""
    if len(query_desc) < 2 or len(train_desc) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    knn = cv2.BFMatcher(cv2.NORM_HAMMING).knnMatch(query_desc, train_desc, k=2)
    q = np.array([m[0].queryIdx for m in knn if len(m) == 2], dtype=np.int64)
    t = np.array([m[0].trainIdx for m in knn if len(m) == 2], dtype=np.int64)
    d1 = np.array([m[0].distance for m in knn if len(m) == 2])
    d2 = np.array([m[1].distance for m in knn if len(m) == 2])
    keep = (d1 <= MAX_HAMMING) & (d1 < ratio * d2)
    return _best_per_train(q[keep], t[keep], d1[keep])
