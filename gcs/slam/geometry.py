"""Pose helpers the SLAM needs beyond :mod:`core.camera.model` (which owns intrinsics, mount,
world-to-camera extrinsics and projection).

Conventions: world frame z up; quaternions Hamilton ``[w, x, y, z]`` rotating body vectors into
the world; camera poses are :class:`Extrinsics` ``X_cam = r_cw @ X_world + t_cw`` (OpenCV).
"""

from __future__ import annotations

import cv2
import numpy as np

from core.camera.model import CameraModel, Extrinsics
from plugins.base import FloatArray


def matrix_to_quat(r: FloatArray) -> FloatArray:
    """Unit quaternion ``[w, x, y, z]`` (w >= 0) of a 3x3 rotation matrix (Shepperd's method)."""
    m = np.asarray(r, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    out = np.array(q) / np.linalg.norm(q)
    return out if out[0] >= 0.0 else -out


def extrinsics_from_rvec(rvec: FloatArray, tvec: FloatArray) -> Extrinsics:
    """Extrinsics of an OpenCV (rvec, tvec) pair."""
    r_cw = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3, 1))[0]
    return Extrinsics(r_cw=r_cw, t_cw=np.asarray(tvec, dtype=np.float64).reshape(3).copy())


def rvec_of(extr: Extrinsics) -> FloatArray:
    """OpenCV Rodrigues vector (3, 1) of ``extr.r_cw``."""
    return cv2.Rodrigues(extr.r_cw)[0]


def body_pose(camera: CameraModel, extr: Extrinsics) -> tuple[FloatArray, FloatArray]:
    """(pos_m (3,), q_body_to_world (4,)) of the body origin of a camera at pose ``extr``."""
    r_wb = extr.r_cw.T @ camera.r_bc.T
    pos = extr.centre_m - r_wb @ np.asarray(camera.offset_body_m, dtype=np.float64)
    return pos, matrix_to_quat(r_wb)


def projection_matrix(camera: CameraModel, extr: Extrinsics) -> FloatArray:
    """3x4 matrix ``K [R | t]`` (for cv2.triangulatePoints)."""
    return camera.k @ np.hstack([extr.r_cw, extr.t_cw[:, None]])


def in_image(camera: CameraModel, uv_px: FloatArray, margin_px: float = 0.0) -> np.ndarray:
    """Boolean mask of finite pixels inside the image shrunk by ``margin_px``."""
    u, v = uv_px[:, 0], uv_px[:, 1]
    with np.errstate(invalid="ignore"):
        return (
            (u >= margin_px)
            & (v >= margin_px)
            & (u <= camera.width_px - 1 - margin_px)
            & (v <= camera.height_px - 1 - margin_px)
        )
