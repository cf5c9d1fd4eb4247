"""Optional local bundle adjustment (scipy.optimize.least_squares, Huber loss) over a window of
the newest keyframes and the points they observe.

The gauge and the metric scale stay fixed: the oldest keyframe of the window, every keyframe
outside it and the points of the initial ground-plane map are held constant; only the newer
keyframe poses and the triangulated points move. Off by default (SlamSettings.refine).
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from gcs.slam.geometry import extrinsics_from_rvec, rvec_of
from gcs.slam.map import SlamMap
from sitl.camera.model import CameraModel

HUBER_PX = 2.0
MAX_EVALUATIONS = 20


def refine_window(camera: CameraModel, slam_map: SlamMap, window: int) -> float:
    """Adjust the newest ``window`` keyframes (all but the oldest of them) and the points they
    triangulated. Returns the RMS reprojection error [px] after the adjustment (0 if nothing to do)."""
    kfs = slam_map.keyframes
    if len(kfs) < 3:
        return 0.0
    free_kfs = [kf.kf_id for kf in kfs[-window:]][1:]
    free_kfs = [i for i in free_kfs if i != 0]
    seen = np.unique(np.concatenate([kfs[i].point_ids for i in free_kfs]))
    anchored = slam_map.keyframes[0].point_ids
    free_pts = np.setdiff1d(seen[seen >= 0], anchored[anchored >= 0])
    free_pts = free_pts[slam_map.alive[free_pts]]
    if not free_kfs or len(free_pts) == 0:
        return 0.0
    pt_slot = {int(p): j for j, p in enumerate(free_pts)}
    kf_slot = {kf_id: j for j, kf_id in enumerate(free_kfs)}
    obs_kf, obs_pt, obs_uv = [], [], []
    for kf in kfs:
        for kp, pid in enumerate(kf.point_ids):
            if pid >= 0 and int(pid) in pt_slot:
                obs_kf.append(kf.kf_id)
                obs_pt.append(int(pid))
                obs_uv.append(kf.features.uv_px[kp])
    obs_kf_a, obs_pt_a, uv = np.array(obs_kf), np.array(obs_pt), np.array(obs_uv)
    n_kf, n_pt, n_obs = len(free_kfs), len(free_pts), len(obs_kf_a)
    x0 = np.concatenate(
        [np.concatenate([np.r_[rvec_of(kfs[i].pose).ravel(), kfs[i].pose.t_cw]
                         for i in free_kfs]),
         slam_map.points_m[free_pts].ravel()]
    )
    fixed_rt = {kf.kf_id: (kf.pose.r_cw, kf.pose.t_cw) for kf in kfs if kf.kf_id not in kf_slot}
    kf_idx = np.array([kf_slot.get(int(i), -1) for i in obs_kf_a])
    pt_idx = np.array([pt_slot[int(p)] for p in obs_pt_a])

    def residuals(x: np.ndarray) -> np.ndarray:
        poses = x[: 6 * n_kf].reshape(n_kf, 6)
        pts = x[6 * n_kf :].reshape(n_pt, 3)[pt_idx]
        rot = {j: cv2.Rodrigues(poses[j, :3])[0] for j in range(n_kf)}
        pc = np.empty_like(pts)
        for o in range(n_obs):
            if kf_idx[o] >= 0:
                r, t = rot[kf_idx[o]], poses[kf_idx[o], 3:]
            else:
                r, t = fixed_rt[int(obs_kf_a[o])]
            pc[o] = r @ pts[o] + t
        z = np.maximum(pc[:, 2], 1e-6)
        proj = pc[:, :2] / z[:, None] * camera.focal_px + camera.k[:2, 2]
        return (proj - uv).ravel()

    sparsity = lil_matrix((2 * n_obs, len(x0)), dtype=np.int8)
    rows = np.arange(n_obs)
    for c in range(3):
        sparsity[2 * rows, 6 * n_kf + 3 * pt_idx + c] = 1
        sparsity[2 * rows + 1, 6 * n_kf + 3 * pt_idx + c] = 1
    moving = kf_idx >= 0
    for c in range(6):
        sparsity[2 * rows[moving], 6 * kf_idx[moving] + c] = 1
        sparsity[2 * rows[moving] + 1, 6 * kf_idx[moving] + c] = 1
    sol = least_squares(
        residuals, x0, jac_sparsity=sparsity, loss="huber", f_scale=HUBER_PX,
        max_nfev=MAX_EVALUATIONS, x_scale="jac", method="trf",
    )
    poses = sol.x[: 6 * n_kf].reshape(n_kf, 6)
    for kf_id, j in kf_slot.items():
        kfs[kf_id].pose = extrinsics_from_rvec(poses[j, :3], poses[j, 3:])
    slam_map.points_m[free_pts] = sol.x[6 * n_kf :].reshape(n_pt, 3)
    return float(np.sqrt(np.mean(sol.fun**2)))
