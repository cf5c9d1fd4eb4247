"""Optional local bundle adjustment: scipy.optimize.least_squares (TRF, Huber loss, analytic sparse
Jacobian) over the newest keyframes and the points they observe.

The gauge and the metric scale stay fixed: the oldest keyframe of the window, every keyframe
outside it and the points of the initial ground-plane map (eq. 2.8) are held constant; only the
newer keyframe poses and the triangulated points move. Residuals are reprojection errors divided
by the keypoint's level noise (sigma = scale ** octave px). On by default (SlamSettings.refine);
it runs with the keyframe, after the setpoint (MetricMonoSlam.update_map).
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import csr_matrix

from core.camera.model import CameraModel, Extrinsics
from gcs.slam.map import SlamMap
from plugins.base import FloatArray

HUBER_SIGMAS = 2.0
MAX_EVALUATIONS = 8


def _rotations(rvecs: FloatArray) -> FloatArray:
    return np.array([cv2.Rodrigues(np.ascontiguousarray(v))[0] for v in rvecs])


def refine_window(camera: CameraModel, slam_map: SlamMap, window: int) -> float:
    """Adjust the newest ``window`` keyframes (all but the oldest of them, never the first) and
    the triangulated points they see. Returns the RMS normalised residual (0: nothing done)."""
    kfs = slam_map.keyframes
    free_kf = [kf.kf_id for kf in kfs[-window:][1:] if kf.kf_id != 0]
    if not free_kf:
        return 0.0
    anchored = kfs[0].point_ids[kfs[0].point_ids >= 0]
    seen = np.unique(np.concatenate([kfs[i].point_ids for i in free_kf]))
    free_pt = np.setdiff1d(seen[seen >= 0], anchored)
    free_pt = free_pt[slam_map.alive[free_pt]]
    # Observations of free points, or of any point by a free keyframe.
    kf_slot = np.full(len(kfs), -1)
    kf_slot[free_kf] = np.arange(len(free_kf))
    pt_slot = np.full(len(slam_map.points_m), -1)
    pt_slot[free_pt] = np.arange(len(free_pt))
    o_kf, o_pt, o_uv, o_sig = [], [], [], []
    for kf in kfs:
        kp = np.flatnonzero(kf.point_ids >= 0)
        pid = kf.point_ids[kp]
        use = (pt_slot[pid] >= 0) | ((kf_slot[kf.kf_id] >= 0) & slam_map.alive[pid])
        o_kf.append(np.full(int(use.sum()), kf.kf_id))
        o_pt.append(pid[use])
        o_uv.append(kf.features.uv_px[kp[use]])
        o_sig.append(kf.features.sigma_px[kp[use]])
    obs_kf, obs_pt = np.concatenate(o_kf), np.concatenate(o_pt)
    uv, sigma = np.concatenate(o_uv), np.concatenate(o_sig)
    obs_kf_slot, obs_pt_slot = kf_slot[obs_kf], pt_slot[obs_pt]
    n_kf, n_pt, n_obs = len(free_kf), len(free_pt), len(obs_kf)
    if n_obs < 6 * n_kf + 3 * n_pt:
        return 0.0
    r0 = np.array([kf.pose.r_cw for kf in kfs])
    t0 = np.array([kf.pose.t_cw for kf in kfs])
    f = np.diag(camera.k)[:2]  # (fx, fy)
    c = camera.k[:2, 2]

    def unpack(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        r, t = r0.copy(), t0.copy()
        r[free_kf] = _rotations(x[: 3 * n_kf].reshape(n_kf, 3)) @ r0[free_kf]
        t[free_kf] = x[3 * n_kf : 6 * n_kf].reshape(n_kf, 3)
        pts = slam_map.points_m.copy()
        pts[free_pt] = x[6 * n_kf :].reshape(n_pt, 3)
        return r, t, pts

    def project(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        r, t, pts = unpack(x)
        rx = np.einsum("nij,nj->ni", r[obs_kf], pts[obs_pt])
        pc = rx + t[obs_kf]
        return r, rx, pc

    def residuals(x: FloatArray) -> FloatArray:
        _, _, pc = project(x)
        z = np.maximum(pc[:, 2], 1e-6)
        return ((pc[:, :2] / z[:, None] * f + c - uv) / sigma[:, None]).ravel()

    rows = np.repeat(np.arange(2 * n_obs), 9).reshape(n_obs, 2, 9)
    cols = np.zeros((n_obs, 2, 9), dtype=np.int64)
    has_pt, has_kf = obs_pt_slot >= 0, obs_kf_slot >= 0
    pt_cols = 6 * n_kf + 3 * np.maximum(obs_pt_slot, 0)[:, None] + np.arange(3)
    rot_cols = 3 * np.maximum(obs_kf_slot, 0)[:, None] + np.arange(3)
    tr_cols = 3 * n_kf + 3 * np.maximum(obs_kf_slot, 0)[:, None] + np.arange(3)
    cols[:, :, :3] = pt_cols[:, None, :]
    cols[:, :, 3:6] = rot_cols[:, None, :]
    cols[:, :, 6:] = tr_cols[:, None, :]
    mask = np.zeros((n_obs, 2, 9), dtype=bool)
    mask[has_pt, :, :3] = True
    mask[has_kf, :, 3:] = True

    def jacobian(x: FloatArray) -> csr_matrix:
        r, rx, pc = project(x)
        z = np.maximum(pc[:, 2], 1e-6)
        d_uv = np.zeros((n_obs, 2, 3))
        d_uv[:, 0, 0] = f[0] / z
        d_uv[:, 1, 1] = f[1] / z
        d_uv[:, 0, 2] = -f[0] * pc[:, 0] / z**2
        d_uv[:, 1, 2] = -f[1] * pc[:, 1] / z**2
        d_uv /= sigma[:, None, None]
        skew = np.zeros((n_obs, 3, 3))
        skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -rx[:, 2], rx[:, 1], -rx[:, 0]
        skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = rx[:, 2], -rx[:, 1], rx[:, 0]
        vals = np.concatenate([d_uv @ r[obs_kf], d_uv @ -skew, d_uv], axis=2)
        return csr_matrix(
            (vals[mask], (rows[mask], cols[mask])), shape=(2 * n_obs, 6 * n_kf + 3 * n_pt)
        )

    x0 = np.concatenate(
        [np.zeros(3 * n_kf), t0[free_kf].ravel(), slam_map.points_m[free_pt].ravel()]
    )
    sol = least_squares(
        residuals,
        x0,
        jac=jacobian,
        loss="huber",
        f_scale=HUBER_SIGMAS,
        max_nfev=MAX_EVALUATIONS,
        x_scale="jac",
        method="trf",
        tr_solver="lsmr",
    )
    r, t, pts = unpack(sol.x)
    for kf_id in free_kf:
        kfs[kf_id].pose = Extrinsics(r_cw=r[kf_id], t_cw=t[kf_id])
    slam_map.points_m[free_pt] = pts[free_pt]
    return float(np.sqrt(np.mean(sol.fun**2)))
