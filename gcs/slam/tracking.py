"""Camera pose from 2-D/3-D matches: cv2.solvePnPRansac, then Levenberg-Marquardt on the inliers."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from gcs.slam.geometry import extrinsics_from_rvec, rvec_of
from plugins.base import FloatArray
from sitl.camera.model import Extrinsics


@dataclass(frozen=True, slots=True)
class PnpResult:
    """A solved pose (None when PnP failed) and the inlier mask over the given matches."""

    pose: Extrinsics | None
    inliers: np.ndarray

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())


def solve_pnp(
    points_w: FloatArray,
    uv_px: FloatArray,
    k: FloatArray,
    guess: Extrinsics | None,
    reprojection_px: float,
    iterations: int,
) -> PnpResult:
    """Robust pose of the camera seeing world points ``points_w`` (N, 3) at pixels ``uv_px`` (N, 2).

    With a ``guess`` RANSAC starts from it (cv2 useExtrinsicGuess); the result is refined on the
    inliers by cv2.solvePnPRefineLM.
    """
    n = len(points_w)
    none = PnpResult(None, np.zeros(n, dtype=bool))
    if n < 6:
        return none
    obj = np.ascontiguousarray(points_w, dtype=np.float64)
    img = np.ascontiguousarray(uv_px, dtype=np.float64)
    if guess is not None:
        rvec0, tvec0 = rvec_of(guess), guess.t_cw.reshape(3, 1).copy()
    else:
        rvec0, tvec0 = np.zeros((3, 1)), np.zeros((3, 1))
    ok, rvec, tvec, idx = cv2.solvePnPRansac(
        obj,
        img,
        k,
        None,
        rvec0,
        tvec0,
        useExtrinsicGuess=guess is not None,
        iterationsCount=iterations,
        reprojectionError=reprojection_px,
        confidence=0.999,
        flags=cv2.SOLVEPNP_ITERATIVE,
    )
    if not ok or idx is None or len(idx) < 6:
        return none
    inliers = np.zeros(n, dtype=bool)
    inliers[idx.ravel()] = True
    rvec, tvec = cv2.solvePnPRefineLM(obj[inliers], img[inliers], k, None, rvec, tvec)
    pose = extrinsics_from_rvec(rvec, tvec)
    # Re-score every match against the refined pose so the mask matches the returned pose.
    pc = pose.to_camera(obj)
    front = pc[:, 2] > 1e-6
    uv = (pc[:, :2] / np.where(front, pc[:, 2], 1.0)[:, None]) @ k[:2, :2].T + k[:2, 2]
    err = np.linalg.norm(uv - img, axis=1)
    return PnpResult(pose, front & (err < reprojection_px))
