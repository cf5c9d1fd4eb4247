"""Camera pose from 2-D/3-D matches: a weighted, robust Gauss-Newton refinement in which each
keypoint counts with the noise of its pyramid level (sigma = scale_factor ** octave px), so
coarse-level corners do not tilt the pose. It starts from the motion model's prediction when
that holds most matches (ORB-SLAM's "track with motion model"), else from cv2.solvePnPRansac."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from core.camera.model import Extrinsics
from gcs.slam.geometry import extrinsics_from_rvec, rvec_of
from plugins.base import FloatArray

CHI2_2DOF_95 = 5.991  # inlier test on the normalised squared reprojection error
HUBER_SIGMAS = 1.345 * 1.5
GAUSS_NEWTON_STEPS = 6
STEP_CONVERGED = 1e-5  # |(rotation [rad], translation [m])| of a Gauss-Newton step
MOTION_MODEL_MIN_INLIER_RATIO = 0.6  # the prediction's refinement must keep this many matches


@dataclass(frozen=True, slots=True)
class PnpResult:
    """A solved pose (None when PnP failed) and the inlier mask over the given matches."""

    pose: Extrinsics | None
    inliers: np.ndarray

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())


def _skew(p: FloatArray) -> FloatArray:
    """3x3 skew matrix [p]_x."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def normalised_errors(
    pose: Extrinsics, points_w: FloatArray, uv_px: FloatArray, sigma_px: FloatArray, k: FloatArray
) -> FloatArray:
    """Squared reprojection errors divided by sigma^2 (inf behind the camera)."""
    pc = pose.to_camera(points_w)
    front = pc[:, 2] > 1e-6
    z = np.where(front, pc[:, 2], 1.0)
    uv = pc[:, :2] / z[:, None] * [k[0, 0], k[1, 1]] + k[:2, 2]
    e2 = np.sum((uv - uv_px) ** 2, axis=1) / sigma_px**2
    return np.where(front, e2, np.inf)


@dataclass(frozen=True, slots=True)
class TiltPrior:
    """Gravity direction in the camera frame from the IMU (unit (3,)) and its 1-sigma [rad].

    The world z axis seen from the camera is ``r_cw @ e_z``; the IMU's roll and pitch are
    gravity-referenced and do not drift, and they remove the near-ambiguity between a small
    tilt and a small sideways shift of a narrow camera looking down at a plane.
    """

    up_cam: FloatArray
    sigma_rad: float


def refine_pose(
    pose: Extrinsics,
    points_w: FloatArray,
    uv_px: FloatArray,
    sigma_px: FloatArray,
    k: FloatArray,
    tilt: TiltPrior | None = None,
) -> Extrinsics:
    """Gauss-Newton with Huber weights on e / sigma (plus the optional tilt prior); the pose is
    perturbed as R <- exp(w) R, t <- t + d."""
    r, t = pose.r_cw, pose.t_cw
    f = np.array([k[0, 0], k[1, 1]])
    for _ in range(GAUSS_NEWTON_STEPS):
        rx = points_w @ r.T
        pc = rx + t
        z = np.maximum(pc[:, 2], 1e-6)
        uv = pc[:, :2] / z[:, None] * f + k[:2, 2]
        res = (uv - uv_px) / sigma_px[:, None]  # (N, 2)
        # d(uv)/d(pc), (N, 2, 3)
        # d(uv)/d(pc) rows a_u = (fx/z, 0, -fx x/z^2), a_v = (0, fy/z, -fy y/z^2); with
        # d(pc)/dw = -[rx]_x the rotation part of a row a is (rx x a).
        jac = np.zeros((len(pc), 2, 6))
        au0, au2 = f[0] / z, -f[0] * pc[:, 0] / z**2
        av1, av2 = f[1] / z, -f[1] * pc[:, 1] / z**2
        px, py, pz = rx[:, 0], rx[:, 1], rx[:, 2]
        jac[:, 0, 0], jac[:, 0, 1], jac[:, 0, 2] = py * au2, pz * au0 - px * au2, -py * au0
        jac[:, 1, 0], jac[:, 1, 1], jac[:, 1, 2] = py * av2 - pz * av1, -px * av2, px * av1
        jac[:, 0, 3], jac[:, 0, 5] = au0, au2
        jac[:, 1, 4], jac[:, 1, 5] = av1, av2
        jac /= sigma_px[:, None, None]
        norm = np.sqrt(res[:, 0] ** 2 + res[:, 1] ** 2)
        w = np.where(norm <= HUBER_SIGMAS, 1.0, HUBER_SIGMAS / np.maximum(norm, 1e-12))
        jac_rows = jac.reshape(-1, 6)  # (2N, 6): a BLAS product, not an einsum
        jw_rows = jac_rows * np.repeat(w, 2)[:, None]
        h = jw_rows.T @ jac_rows
        g = jw_rows.T @ res.reshape(-1)
        if tilt is not None:
            up = r[:, 2]  # r_cw @ e_z; d(up)/dw = -[up]_x
            j_tilt = np.zeros((3, 6))
            j_tilt[:, :3] = -_skew(up) / tilt.sigma_rad
            res_tilt = (up - tilt.up_cam) / tilt.sigma_rad
            h += j_tilt.T @ j_tilt
            g += j_tilt.T @ res_tilt
        try:
            step = -np.linalg.solve(h, g)
        except np.linalg.LinAlgError:
            break
        r = cv2.Rodrigues(step[:3])[0] @ r
        t = t + step[3:]
        if np.linalg.norm(step) < STEP_CONVERGED:
            break
    return Extrinsics(r_cw=r, t_cw=t)


def solve_pnp(
    points_w: FloatArray,
    uv_px: FloatArray,
    sigma_px: FloatArray,
    k: FloatArray,
    guess: Extrinsics | None,
    reprojection_px: float,
    iterations: int,
    tilt: TiltPrior | None = None,
) -> PnpResult:
    """Robust pose of the camera seeing world points ``points_w`` (N, 3) at pixels ``uv_px``
    (N, 2) with per-keypoint noise ``sigma_px`` (N,).

    From ``guess`` (the motion model's prediction) when its robust refinement keeps at least
    MOTION_MODEL_MIN_INLIER_RATIO of the matches; else RANSAC (cv2.solvePnPRansac, threshold
    ``reprojection_px``, starting from ``guess`` if given) picks the inliers. Either way the
    pose is refined twice, re-selecting inliers by a chi-square test on the sigma-normalised
    error between the passes.
    """
    n = len(points_w)
    none = PnpResult(None, np.zeros(n, dtype=bool))
    if n < 6:
        return none
    obj = np.ascontiguousarray(points_w, dtype=np.float64)
    img = np.ascontiguousarray(uv_px, dtype=np.float64)
    if guess is not None:
        predicted = _refine_and_select(guess, np.ones(n, dtype=bool), obj, img, sigma_px, k, tilt)
        if predicted.n_inliers >= max(6.0, MOTION_MODEL_MIN_INLIER_RATIO * n):
            return predicted
    start = _ransac(obj, img, k, guess, reprojection_px, iterations)
    if start is None:
        return none
    return _refine_and_select(*start, obj, img, sigma_px, k, tilt)


def _ransac(
    obj: FloatArray,
    img: FloatArray,
    k: FloatArray,
    guess: Extrinsics | None,
    reprojection_px: float,
    iterations: int,
) -> tuple[Extrinsics, np.ndarray] | None:
    """cv2.solvePnPRansac's pose and inlier mask (None when it fails or keeps under 6)."""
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
        return None
    inliers = np.zeros(len(obj), dtype=bool)
    inliers[idx.ravel()] = True
    return extrinsics_from_rvec(rvec, tvec), inliers


def _refine_and_select(
    pose: Extrinsics,
    inliers: np.ndarray,
    obj: FloatArray,
    img: FloatArray,
    sigma_px: FloatArray,
    k: FloatArray,
    tilt: TiltPrior | None,
) -> PnpResult:
    """Two rounds of: refine on ``inliers``, then re-select them by the chi-square test."""
    for _ in range(2):
        pose = refine_pose(pose, obj[inliers], img[inliers], sigma_px[inliers], k, tilt)
        inliers = normalised_errors(pose, obj, img, sigma_px, k) < CHI2_2DOF_95
        if inliers.sum() < 6:
            return PnpResult(None, np.zeros(len(obj), dtype=bool))
    return PnpResult(pose, inliers)
