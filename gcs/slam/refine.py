"""Local bundle adjustment over the newest keyframes and the points they observe:
Levenberg-Marquardt on the Huber-weighted reprojection errors, with the points eliminated by the
Schur complement so each step solves one dense system of 6 x (free keyframes) unknowns.

The gauge and the metric scale stay fixed: the oldest keyframe of the window, every keyframe
outside it and the points of the initial ground-plane map (eq. 2.8) are held constant; only the
newer keyframe poses and the triangulated points seen at least twice move. Residuals are
reprojection errors [px] divided by the keypoint's level noise (sigma = scale ** octave px). On by
default (SlamSettings.refine); it runs with the keyframe, after the setpoint
(MetricMonoSlam.update_map). ``benchmarks/bench_refine.py`` compares it with scipy's sparse
trust-region solver on the same problems.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.camera.model import CameraModel, Extrinsics
from gcs.slam.map import SlamMap
from plugins.base import FloatArray

HUBER_SIGMAS = 2.0  # residuals beyond this many sigmas count linearly
MAX_ITERATIONS = 8
INITIAL_DAMPING = 1e-3  # Marquardt: the normal equations' diagonal is scaled by (1 + damping)
MIN_RELATIVE_DECREASE = 1e-6
CHI2_GATE_2DOF = 5.991  # 95 % of a 2-dof chi-square: observations beyond it are erased


@dataclass(frozen=True, slots=True)
class WindowState:
    """Every keyframe's world-to-camera rotation (K, 3, 3) and translation (K, 3) [m], and every
    map point (P, 3) [m, world z up]; the problem moves only its free entries."""

    r_cw: FloatArray
    t_cw: FloatArray
    points_m: FloatArray


@dataclass(frozen=True, slots=True)
class WindowProblem:
    """The observations the window's adjustment uses. ``obs_*`` index per observation the
    keyframe and the point (global ids) and their free slots (-1: held constant)."""

    free_kf: np.ndarray
    free_pt: np.ndarray
    obs_kf: np.ndarray
    obs_pt: np.ndarray
    obs_kf_slot: np.ndarray
    obs_pt_slot: np.ndarray
    uv_px: FloatArray
    sigma_px: FloatArray
    focal_px: FloatArray
    centre_px: FloatArray

    def residuals(self, s: WindowState) -> FloatArray:
        """Normalised reprojection errors (n_obs, 2)."""
        return self._project(s)[0]

    def linearise(self, s: WindowState) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Residuals (n_obs, 2), their Jacobians by the pose increment (n_obs, 2, 6: a rotation
        vector applied on the left, then the translation) and by the point (n_obs, 2, 3)."""
        res, r, rx, pc = self._project(s)
        z = np.maximum(pc[:, 2], 1e-6)
        f = self.focal_px
        d_uv = np.zeros((len(z), 2, 3))
        d_uv[:, 0, 0] = f[0] / z
        d_uv[:, 1, 1] = f[1] / z
        d_uv[:, 0, 2] = -f[0] * pc[:, 0] / z**2
        d_uv[:, 1, 2] = -f[1] * pc[:, 1] / z**2
        d_uv /= self.sigma_px[:, None, None]
        skew = np.zeros((len(z), 3, 3))
        skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -rx[:, 2], rx[:, 1], -rx[:, 0]
        skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = rx[:, 2], -rx[:, 1], rx[:, 0]
        j_pose = np.concatenate([d_uv @ -skew, d_uv], axis=2)
        return res, j_pose, d_uv @ r

    def outliers(self, s: WindowState) -> np.ndarray:
        """Observations (n_obs,) beyond the chi-square gate or behind their camera."""
        res, _, _, pc = self._project(s)
        return (np.sum(res**2, axis=1) > CHI2_GATE_2DOF) | (pc[:, 2] <= 0.0)

    def retract(self, s: WindowState, d_pose: FloatArray, d_point: FloatArray) -> WindowState:
        """``s`` moved by pose increments (n_kf, 6) and point increments (n_pt, 3)."""
        r, t, pts = s.r_cw.copy(), s.t_cw.copy(), s.points_m.copy()
        r[self.free_kf] = Rotation.from_rotvec(d_pose[:, :3]).as_matrix() @ r[self.free_kf]
        t[self.free_kf] += d_pose[:, 3:]
        pts[self.free_pt] += d_point
        return WindowState(r, t, pts)

    def _project(self, s: WindowState) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        r = s.r_cw[self.obs_kf]
        rx = (r @ s.points_m[self.obs_pt][:, :, None])[:, :, 0]
        pc = rx + s.t_cw[self.obs_kf]
        z = np.maximum(pc[:, 2], 1e-6)
        uv = pc[:, :2] / z[:, None] * self.focal_px + self.centre_px
        return (uv - self.uv_px) / self.sigma_px[:, None], r, rx, pc


def window_problem(
    camera: CameraModel, slam_map: SlamMap, window: int
) -> tuple[WindowProblem, WindowState] | None:
    """The adjustment of the newest ``window`` keyframes (all but the oldest of them, never the
    first) and the triangulated points they see; None when there is nothing to adjust or too
    few observations to determine it."""
    kfs = slam_map.keyframes
    free_kf = np.array([kf.kf_id for kf in kfs[-window:][1:] if kf.kf_id != 0], dtype=np.int64)
    if not len(free_kf):
        return None
    anchored = kfs[0].point_ids[kfs[0].point_ids >= 0]
    seen = np.concatenate([kfs[i].point_ids for i in free_kf])
    seen = np.setdiff1d(np.unique(seen[seen >= 0]), anchored)
    seen = seen[slam_map.alive[seen]]
    free_pt = seen[slam_map.n_observations()[seen] >= 2]  # a single view leaves the depth free
    kf_slot = np.full(len(kfs), -1)
    kf_slot[free_kf] = np.arange(len(free_kf))
    pt_slot = np.full(len(slam_map.points_m), -1)
    pt_slot[free_pt] = np.arange(len(free_pt))
    o_kf, o_pt, o_uv, o_sig = [], [], [], []
    for kf in kfs:  # observations of free points, or of any live point by a free keyframe
        kp = np.flatnonzero(kf.point_ids >= 0)
        pid = kf.point_ids[kp]
        use = (pt_slot[pid] >= 0) | ((kf_slot[kf.kf_id] >= 0) & slam_map.alive[pid])
        o_kf.append(np.full(int(use.sum()), kf.kf_id))
        o_pt.append(pid[use])
        o_uv.append(kf.features.uv_px[kp[use]])
        o_sig.append(kf.features.sigma_px[kp[use]])
    obs_kf, obs_pt = np.concatenate(o_kf), np.concatenate(o_pt)
    if len(obs_kf) < 6 * len(free_kf) + 3 * len(free_pt):
        return None
    problem = WindowProblem(
        free_kf,
        free_pt,
        obs_kf,
        obs_pt,
        kf_slot[obs_kf],
        pt_slot[obs_pt],
        np.concatenate(o_uv),
        np.concatenate(o_sig),
        np.diag(camera.k)[:2].copy(),
        camera.k[:2, 2].copy(),
    )
    state = WindowState(
        np.array([kf.pose.r_cw for kf in kfs]),
        np.array([kf.pose.t_cw for kf in kfs]),
        slam_map.points_m,
    )
    return problem, state


def huber_cost(res: FloatArray) -> float:
    """0.5 * sum of the Huber loss of each residual component (scale HUBER_SIGMAS)."""
    a = np.abs(res)
    k = HUBER_SIGMAS
    return float(0.5 * np.sum(np.where(a <= k, a * a, 2 * k * a - k * k)))


def _sum_by(index: np.ndarray, values: FloatArray, n: int) -> FloatArray:
    """Sum of ``values`` (m, ...) per ``index`` (m,) into n rows."""
    flat = values.reshape(len(index), int(np.prod(values.shape[1:])))
    sums = [np.bincount(index, weights=column, minlength=n) for column in flat.T]
    return np.stack(sums, axis=1).astype(np.float64).reshape(n, *values.shape[1:])


def _damped_step(
    u: FloatArray,
    v: FloatArray,
    g_pose: FloatArray,
    g_point: FloatArray,
    coupling_rows: FloatArray,
    damping: float,
) -> tuple[FloatArray, FloatArray] | None:
    """The Marquardt-damped Gauss-Newton step: pose increments (n_kf, 6) and point increments
    (n_pt, 3) from the pose blocks ``u`` (n_kf, 6, 6), point blocks ``v`` (n_pt, 3, 3), their
    gradients and the pose-point coupling (n_pt, 6 n_kf, 3). None when the system is singular
    or the step not finite (Marquardt's scaling leaves a zero diagonal at zero)."""
    n_kf, k6 = len(u), 6 * len(u)
    u_d = u + damping * u * np.eye(6)
    try:
        v_inv = np.linalg.inv(v + damping * v * np.eye(3))
        y = coupling_rows @ v_inv  # (n_pt, 6 n_kf, 3)
        schur = -(
            y.transpose(1, 0, 2).reshape(k6, -1)
            @ coupling_rows.transpose(1, 0, 2).reshape(k6, -1).T
        )
        for i in range(n_kf):
            schur[6 * i : 6 * i + 6, 6 * i : 6 * i + 6] += u_d[i]
        rhs = -g_pose.ravel() + (y @ g_point[:, :, None]).sum(axis=0)[:, 0]
        d_pose = np.linalg.solve(schur, rhs)
    except np.linalg.LinAlgError:
        return None
    back = g_point + (coupling_rows.transpose(0, 2, 1) @ d_pose)
    d_point = -(v_inv @ back[:, :, None])[:, :, 0]
    if not (np.all(np.isfinite(d_pose)) and np.all(np.isfinite(d_point))):
        return None
    return d_pose.reshape(n_kf, 6), d_point


def solve_schur_lm(
    problem: WindowProblem, state: WindowState, max_iterations: int = MAX_ITERATIONS
) -> tuple[WindowState, FloatArray, bool]:
    """Levenberg-Marquardt on the iteratively reweighted (Huber) normal equations, the points
    eliminated by the Schur complement. Returns the adjusted state, its residuals and whether
    the solve stopped at a singular system (the state is then the last accepted one: the
    input when the first system is singular)."""
    n_kf, n_pt = len(problem.free_kf), len(problem.free_pt)
    ks, ps = problem.obs_kf_slot, problem.obs_pt_slot
    has_kf, has_pt = ks >= 0, ps >= 0
    both = has_kf & has_pt
    res, j_pose, j_point = problem.linearise(state)
    cost, damping = huber_cost(res), INITIAL_DAMPING
    for _ in range(max_iterations):
        a = np.abs(res)
        w = np.where(a <= HUBER_SIGMAS, 1.0, HUBER_SIGMAS / np.maximum(a, 1e-12))
        wj_pose, wj_point = j_pose * w[:, :, None], j_point * w[:, :, None]
        wt_pose = wj_pose.transpose(0, 2, 1)
        wt_point = wj_point.transpose(0, 2, 1)
        u = _sum_by(ks[has_kf], wt_pose[has_kf] @ j_pose[has_kf], n_kf)
        g_pose = _sum_by(ks[has_kf], wt_pose[has_kf] @ res[has_kf, :, None], n_kf)[:, :, 0]
        v = _sum_by(ps[has_pt], wt_point[has_pt] @ j_point[has_pt], n_pt)
        g_point = _sum_by(ps[has_pt], wt_point[has_pt] @ res[has_pt, :, None], n_pt)[:, :, 0]
        pair = ps[both] * n_kf + ks[both]
        coupling = _sum_by(pair, wt_pose[both] @ j_point[both], n_pt * n_kf)
        coupling_rows = coupling.reshape(n_pt, 6 * n_kf, 3)  # point p: 6 x 3 per keyframe
        while True:
            step = _damped_step(u, v, g_pose, g_point, coupling_rows, damping)
            if step is None:  # singular even damped (a point or keyframe left unconstrained)
                return state, res, True
            trial = problem.retract(state, *step)
            trial_res = problem.residuals(trial)
            trial_cost = huber_cost(trial_res)
            if trial_cost < cost:
                damping = max(damping / 10.0, 1e-9)
                break
            damping *= 10.0
            if damping > 1e6:
                return state, res, False
        decrease = cost - trial_cost
        state, cost = trial, trial_cost
        if decrease < MIN_RELATIVE_DECREASE * cost:
            break
        res, j_pose, j_point = problem.linearise(state)
    return state, problem.residuals(state), False


@dataclass(frozen=True, slots=True)
class RefineResult:
    """What one refine did: the RMS normalised residual (0: nothing adjusted) and whether a
    solve met a singular system (it then kept its last accepted step, or nothing)."""

    rms: float
    singular: bool


def refine_window(camera: CameraModel, slam_map: SlamMap, window: int) -> RefineResult:
    """Adjust the newest ``window`` keyframes and their points in place (see the module
    docstring), as ORB-SLAM does: after a first solve, observations beyond the chi-square gate
    are erased, free points left with fewer than two views are killed, and the window is
    solved again without them. Never raises on a degenerate window: a singular system ends
    the solve (flagged in the result) and the map keeps its last accepted state."""
    rms, singular = 0.0, False
    for _ in range(2):
        built = window_problem(camera, slam_map, window)
        if built is None:
            break
        problem, state = built
        state, res, stopped = solve_schur_lm(problem, state)
        singular |= stopped
        for kf_id in problem.free_kf:
            pose = Extrinsics(r_cw=state.r_cw[kf_id], t_cw=state.t_cw[kf_id])
            slam_map.keyframes[kf_id].pose = pose
        slam_map.points_m[problem.free_pt] = state.points_m[problem.free_pt]
        rms = float(np.sqrt(np.mean(res**2)))
        bad = problem.outliers(state)
        if stopped or not bad.any():
            break
        slam_map.erase_observations(problem.obs_kf[bad], problem.obs_pt[bad])
        lonely = problem.free_pt[slam_map.n_observations()[problem.free_pt] < 2]
        slam_map.kill(lonely)
    return RefineResult(rms, singular)
