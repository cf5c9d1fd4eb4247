"""Trajectory error metrics in the style of evo (Grupp 2017): ATE and RPE of positions.

The SLAM is metric and in the world frame, so the absolute trajectory error is reported both
raw (no alignment) and after a rigid SE(3) alignment (Umeyama, no scale), as ``evo_ape`` does.
Positions in metres; quaternions ``[w, x, y, z]`` body to world.
"""

from __future__ import annotations

import numpy as np

from core.camera.model import quat_to_rotation
from plugins.base import FloatArray


def rigid_alignment(est_m: FloatArray, ref_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(R, t) minimising sum |R est + t - ref|^2 over (N, 3) point pairs (Umeyama, no scale)."""
    mu_e, mu_r = est_m.mean(axis=0), ref_m.mean(axis=0)
    cov = (ref_m - mu_r).T @ (est_m - mu_e) / len(est_m)
    u, _, vt = np.linalg.svd(cov)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    r = u @ d @ vt
    return r, mu_r - r @ mu_e


def ate_rmse(est_m: FloatArray, ref_m: FloatArray, align: bool) -> float:
    """Root-mean-square position error [m], optionally after a rigid alignment."""
    if align:
        r, t = rigid_alignment(est_m, ref_m)
        est_m = est_m @ r.T + t
    return float(np.sqrt(np.mean(np.sum((est_m - ref_m) ** 2, axis=1))))


def rpe_rmse(
    t_s: FloatArray,
    est_m: FloatArray,
    est_q: FloatArray,
    ref_m: FloatArray,
    ref_q: FloatArray,
    delta_s: float,
) -> float:
    """RMS translation of the relative pose error over ``delta_s`` [m] (evo_rpe, unit = seconds).

    For each pair (i, j = i + delta): E = (Ref_i^-1 Ref_j)^-1 (Est_i^-1 Est_j), error |t(E)|.
    """
    j = np.searchsorted(t_s, t_s + delta_s - 1e-9)  # first sample at or after t + delta
    i = np.flatnonzero(j < len(t_s))
    if len(i) == 0:
        return float("nan")
    errs = []
    for a, b in zip(i, j[i], strict=True):
        ra, rb = quat_to_rotation(ref_q[a]), quat_to_rotation(ref_q[b])
        ea = quat_to_rotation(est_q[a])
        d_ref_r, d_ref_t = ra.T @ rb, ra.T @ (ref_m[b] - ref_m[a])
        d_est_t = ea.T @ (est_m[b] - est_m[a])
        errs.append(np.linalg.norm(d_ref_r.T @ (d_est_t - d_ref_t)))
    return float(np.sqrt(np.mean(np.square(errs))))
