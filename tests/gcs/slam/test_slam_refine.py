"""The SLAM's local bundle adjustment on a synthetic window with a known answer."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from core.camera.model import CameraModel, Extrinsics
from gcs.slam.features import Features
from gcs.slam.map import SlamMap
from gcs.slam.refine import refine_window, solve_schur_lm, window_problem

LOOK_DOWN = np.diag([1.0, -1.0, -1.0])  # camera x = world x, camera z = world down
N_ANCHOR = 120


def _features(uv_px: np.ndarray) -> Features:
    n = len(uv_px)
    return Features(uv_px, np.zeros(n, np.int32), np.zeros((n, 32), np.uint8), np.ones(n))


def _window(rng: np.random.Generator, camera: CameraModel, outliers: float = 0.0):
    """Six keyframes 1 m up moving along x over the floor and a 0.4 m table; kf 0 sees only
    the first N_ANCHOR points (its initial map), the others see every point in view. Returns
    the map, the true poses and the true points."""
    n = N_ANCHOR + 200
    pts = np.column_stack(
        [rng.uniform(-0.6, 1.0, n), rng.uniform(-0.5, 0.5, n),
         np.where(rng.random(n) < 0.4, 0.4, 0.0)]
    )  # fmt: skip
    slam_map = SlamMap()
    slam_map.add_points(pts, np.zeros(3), _features(np.zeros((n, 2))), np.arange(n))
    poses = []
    for i in range(6):
        centre = np.array([0.08 * i, 0.01 * i, 1.0])
        pose = Extrinsics(r_cw=LOOK_DOWN, t_cw=-LOOK_DOWN @ centre)
        poses.append(pose)
        pc = pose.to_camera(pts)
        uv = pc[:, :2] / pc[:, 2:] * np.diag(camera.k)[:2] + camera.k[:2, 2]
        seen = (uv[:, 0] > 0) & (uv[:, 0] < camera.width_px)
        seen &= (uv[:, 1] > 0) & (uv[:, 1] < camera.height_px)
        if i == 0:
            seen &= np.arange(n) < N_ANCHOR
        idx = np.flatnonzero(seen)
        obs = uv[idx] + rng.normal(0.0, 0.2, (len(idx), 2))
        bad = rng.random(len(idx)) < outliers
        obs[bad] += rng.choice([-1.0, 1.0], (int(bad.sum()), 2)) * 25.0
        slam_map.add_keyframe(i * 0.5, pose, _features(obs), idx)
    return slam_map, poses, pts


def _perturb(slam_map: SlamMap, rng: np.random.Generator) -> None:
    """The keyframes a window of 5 frees (all but the first two) moved by ~0.5 deg and ~1 cm;
    every point it frees (not in the initial map, seen at least twice) by ~1 cm."""
    for kf in slam_map.keyframes[2:]:
        rot = Rotation.from_rotvec(rng.normal(0.0, np.radians(0.5), 3)).as_matrix()
        kf.pose = Extrinsics(r_cw=rot @ kf.pose.r_cw, t_cw=kf.pose.t_cw + rng.normal(0, 0.01, 3))
    anchored = slam_map.keyframes[0].point_ids
    free = np.setdiff1d(np.flatnonzero(slam_map.n_observations() >= 2), anchored)
    slam_map.points_m[free] += rng.normal(0.0, 0.01, (len(free), 3))


def _centre_errors_mm(slam_map: SlamMap, poses: list[Extrinsics]) -> np.ndarray:
    return np.array(
        [1e3 * np.linalg.norm(kf.pose.centre_m - p.centre_m)
         for kf, p in zip(slam_map.keyframes, poses, strict=True)]
    )  # fmt: skip


def test_refine_recovers_the_window_and_keeps_the_gauge():
    rng = np.random.default_rng(3)
    camera = CameraModel()
    slam_map, poses, pts = _window(rng, camera)
    _perturb(slam_map, rng)
    held = [kf.pose for kf in slam_map.keyframes[:2]]
    before = _centre_errors_mm(slam_map, poses)
    rms = refine_window(camera, slam_map, window=5).rms
    after = _centre_errors_mm(slam_map, poses)
    assert before[2:].min() > 3.0  # the perturbation was real
    assert after[2:].max() < 1.0, after  # free keyframes back within 1 mm
    assert 0.1 < rms < 0.4  # the 0.2 px observation noise, not the perturbation
    for kf, pose in zip(slam_map.keyframes[:2], held, strict=True):  # gauge: oldest two fixed
        assert kf.pose is pose
    anchored = slam_map.keyframes[0].point_ids
    assert np.array_equal(slam_map.points_m[anchored], pts[anchored])  # the initial ground map
    free = np.setdiff1d(np.flatnonzero(slam_map.n_observations() >= 2), anchored)
    # The points reach the optimum the solver finds when started from the truth (their own
    # error there, ~3 mm, is the 0.2 px noise over 8-40 cm baselines).
    truth_map, _, _ = _window(np.random.default_rng(3), camera)
    refine_window(camera, truth_map, window=5)
    gap_mm = 1e3 * np.linalg.norm(slam_map.points_m[free] - truth_map.points_m[free], axis=1)
    assert np.median(gap_mm) < 0.1, np.median(gap_mm)


def test_refine_erases_gross_outliers():
    """5 % of observations 25 px off: the Huber solve, the chi-square erasure and the second
    solve bring the poses back within 1 mm; no point is thrown away by an outlier (a single
    Huber solve put two-view points kilometres off), and points left with one view die."""
    rng = np.random.default_rng(4)
    camera = CameraModel()
    slam_map, poses, pts = _window(rng, camera, outliers=0.05)
    _perturb(slam_map, rng)
    free = np.setdiff1d(
        np.flatnonzero(slam_map.n_observations() >= 2), slam_map.keyframes[0].point_ids
    )
    refine_window(camera, slam_map, window=5)
    assert _centre_errors_mm(slam_map, poses)[2:].max() < 1.0
    alive = free[slam_map.alive[free]]
    assert 0 < len(free) - len(alive) < 0.1 * len(free)
    assert np.linalg.norm(slam_map.points_m[alive] - pts[alive], axis=1).max() < 0.1


# -- windows whose normal equations are singular: the refine must not raise (a keyframe
# refine runs inside the vision step), keeps the map as it was and says so ------------------


def _snapshot(slam_map):
    return [kf.pose for kf in slam_map.keyframes], slam_map.points_m.copy()


def test_a_keyframe_without_observations_is_a_singular_window_left_as_it_was():
    """The newest keyframe lost every observation (all erased as outliers): its 6 pose
    unknowns have no residual, the reduced system is exactly singular."""
    rng = np.random.default_rng(5)
    camera = CameraModel()
    slam_map, _, _ = _window(rng, camera)
    _perturb(slam_map, rng)
    slam_map.keyframes[-1].point_ids[:] = -1
    built = window_problem(camera, slam_map, window=5)
    assert built is not None  # the others' observations still pass the count check
    poses, points = _snapshot(slam_map)
    result = refine_window(camera, slam_map, window=5)
    assert result.singular
    for kf, pose in zip(slam_map.keyframes, poses, strict=True):
        np.testing.assert_array_equal(kf.pose.r_cw, pose.r_cw)
        np.testing.assert_array_equal(kf.pose.t_cw, pose.t_cw)
    np.testing.assert_array_equal(slam_map.points_m, points)


def test_a_point_seen_along_one_ray_is_singular_too():
    """A free point whose views share one camera centre (no parallax) has a rank-2 point
    block: with the camera looking straight at it the depth column is exactly zero."""
    rng = np.random.default_rng(6)
    camera = CameraModel()
    slam_map, _, _ = _window(rng, camera)
    built = window_problem(camera, slam_map, window=5)
    assert built is not None
    problem, state = built
    pid = int(problem.free_pt[0])
    kf_ids = np.unique(problem.obs_kf[problem.obs_pt == pid])
    pose = slam_map.keyframes[int(kf_ids[0])].pose
    for k in kf_ids:  # every view of the point from the same pose
        slam_map.keyframes[int(k)].pose = pose
    slam_map.points_m[pid] = pose.centre_m + np.array([0.0, 0.0, -1.0])  # on the optical axis
    problem, state = window_problem(camera, slam_map, window=5)  # type: ignore[misc]
    kept, _, singular = solve_schur_lm(problem, state)
    assert singular  # np.linalg.inv raised 'Singular matrix' here before
    np.testing.assert_array_equal(kept.points_m, state.points_m)  # the first system: no step
    assert refine_window(camera, slam_map, window=5).singular
    assert np.all(np.isfinite(slam_map.points_m))
    for kf in slam_map.keyframes:
        assert np.all(np.isfinite(kf.pose.t_cw))


def test_a_well_posed_window_is_not_flagged():
    rng = np.random.default_rng(3)
    camera = CameraModel()
    slam_map, _, _ = _window(rng, camera)
    _perturb(slam_map, rng)
    assert not refine_window(camera, slam_map, window=5).singular
