"""Focus of expansion (FoE) from sparse flow tracks (thesis 5.3.4).

Corners (Shi-Tomasi) of the frame ``gap`` frames back are tracked into the current frame
(pyramidal Lucas-Kanade); each track is a flow line; the FoE is the least-squares intersection
of the lines, with RANSAC over line pairs (inliers: perpendicular distance below ``tol_px`` and
flow pointing away from the FoE, as in forward motion). Pixel coordinates (u right, v down,
origin top-left); ``v`` is the thesis's vertical FoE signal (Fig. 5-22).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True, slots=True)
class Foe:
    """FoE pixel (u_px, v_px), inliers of the fit and tracks used."""

    u_px: float
    v_px: float
    inliers: int
    tracks: int


def sparse_tracks(prev: np.ndarray, cur: np.ndarray, max_corners: int = 200) -> np.ndarray:
    """(K, 4) tracks [u0, v0, u1, v1] of corners of ``prev`` found in ``cur`` (gray uint8)."""
    pts = cv2.goodFeaturesToTrack(prev, max_corners, 0.01, 5)
    if pts is None:
        return np.empty((0, 4))
    nxt, status, _err = cv2.calcOpticalFlowPyrLK(prev, cur, pts, None, winSize=(15, 15))
    ok = status.ravel() == 1
    return np.hstack([pts.reshape(-1, 2)[ok], nxt.reshape(-1, 2)[ok]]).astype(np.float64)


def intersect_lines(p: np.ndarray, n: np.ndarray) -> np.ndarray | None:
    """Least-squares point minimising sum (n_i . (x - p_i))^2; None if degenerate."""
    a = n
    b = np.einsum("ij,ij->i", n, p)
    ata = a.T @ a
    if np.linalg.cond(ata) > 1e8:
        return None
    return np.linalg.solve(ata, a.T @ b)


def fit_foe(
    tracks: np.ndarray,
    rng: np.random.Generator,
    min_flow_px: float = 0.3,
    tol_px: float = 2.0,
    iterations: int = 100,
) -> Foe | None:
    """RANSAC least-squares FoE of tracks (K, 4); None with fewer than 5 moving tracks or no
    consensus of at least 5 lines."""
    d = tracks[:, 2:] - tracks[:, :2]
    length = np.linalg.norm(d, axis=1)
    keep = length > min_flow_px
    p, d, length = tracks[keep, :2], d[keep], length[keep]
    if len(p) < 5:
        return None
    n = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    # All RANSAC hypotheses at once: intersections of random line pairs (Cramer's rule).
    i = rng.integers(0, len(p), iterations)
    j = (i + rng.integers(1, len(p), iterations)) % len(p)
    c = np.einsum("ij,ij->i", n, p)
    det = n[i, 0] * n[j, 1] - n[i, 1] * n[j, 0]
    ok = np.abs(det) > 1e-6
    if not ok.any():
        return None
    i, j, det = i[ok], j[ok], det[ok]
    hyp = np.column_stack(
        [(c[i] * n[j, 1] - c[j] * n[i, 1]) / det, (n[i, 0] * c[j] - n[j, 0] * c[i]) / det]
    )  # (M, 2)
    rel = p[None, :, :] - hyp[:, None, :]  # (M, K, 2)
    dist = np.abs(np.einsum("kj,mkj->mk", n, rel))
    outward = np.einsum("kj,mkj->mk", d, rel) > 0.0
    counts = ((dist < tol_px) & outward).sum(axis=1)
    best = _inliers(hyp[int(np.argmax(counts))], p, n, d, tol_px)
    if best.sum() < 5:
        return None
    x = intersect_lines(p[best], n[best])
    if x is None:
        return None
    return Foe(float(x[0]), float(x[1]), int(_inliers(x, p, n, d, tol_px).sum()), len(p))


def _inliers(x: np.ndarray, p: np.ndarray, n: np.ndarray, d: np.ndarray, tol: float) -> np.ndarray:
    dist = np.abs(np.einsum("ij,ij->i", n, x - p))
    outward = np.einsum("ij,ij->i", p - x, d) > 0.0
    return (dist < tol) & outward


class FoeTracker:
    """Feed frames in order; each call returns the FoE of the tracks from ``gap`` frames back
    (None until then, or when the fit fails)."""

    def __init__(self, rng: np.random.Generator, gap: int = 4) -> None:
        if gap < 1:
            raise ValueError(f"gap must be >= 1, got {gap}")
        self.rng = rng
        self._frames: deque[np.ndarray] = deque(maxlen=gap + 1)

    def update(self, gray: np.ndarray) -> Foe | None:
        self._frames.append(gray)
        if len(self._frames) < self._frames.maxlen:  # type: ignore[operator]
            return None
        return fit_foe(sparse_tracks(self._frames[0], gray), self.rng)
