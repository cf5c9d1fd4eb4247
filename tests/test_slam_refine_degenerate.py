"""The local bundle adjustment on windows whose normal equations are singular: it must not
raise (a keyframe refine ran inside the vision step and a LinAlgError ended a flight), it
keeps the map as it was and says so."""

from __future__ import annotations

import numpy as np
from test_slam_refine import _perturb, _window

from core.camera.model import CameraModel
from gcs.slam.refine import refine_window, solve_schur_lm, window_problem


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
