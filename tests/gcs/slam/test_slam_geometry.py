"""Unit checks of the SLAM's geometry pieces on real numbers (no mocks)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from core.camera.model import CameraModel, Extrinsics, quat_to_rotation
from gcs.slam.evaluation import ate_rmse, rigid_alignment, rpe_rmse
from gcs.slam.features import Features, level_to_image_maps
from gcs.slam.geometry import body_pose, matrix_to_quat
from gcs.slam.map import Keyframe
from gcs.slam.matching import hamming
from gcs.slam.tracking import refine_pose, solve_pnp
from gcs.slam.triangulation import triangulate
from sitl.state import euler_to_quat


def test_level_maps_recover_a_blob_seen_at_every_pyramid_level():
    """ORB levels are chained cv2.resize calls; the map must undo them to < 0.02 px."""
    maps = level_to_image_maps(320, 240, 6, 1.2)
    ys, xs = np.mgrid[:240, :320]
    cur = np.exp(-((xs - 201.3) ** 2 + (ys - 97.6) ** 2) / (2 * 6.0**2)).astype(np.float32)
    for level in range(1, 6):
        size = (round(320 / 1.2**level), round(240 / 1.2**level))
        cur = cv2.resize(cur, size, interpolation=cv2.INTER_LINEAR_EXACT)
        yy, xx = np.mgrid[: cur.shape[0], : cur.shape[1]]
        w = cur / cur.sum()
        u = (xx * w).sum() * maps[level, 0, 0] + maps[level, 0, 1]
        v = (yy * w).sum() * maps[level, 1, 0] + maps[level, 1, 1]
        assert abs(u - 201.3) < 0.02 and abs(v - 97.6) < 0.02


def test_quaternion_round_trip_and_body_pose():
    rng = np.random.default_rng(0)
    camera = CameraModel(offset_body_m=(0.05, 0.0, -0.02))
    for _ in range(20):
        q = euler_to_quat(*rng.uniform(-1.0, 1.0, (3, 1)))[0]
        assert np.allclose(
            quat_to_rotation(matrix_to_quat(quat_to_rotation(q))), quat_to_rotation(q)
        )
        pos = rng.uniform(-1.0, 1.0, 3)
        got_pos, got_q = body_pose(camera, camera.world_to_camera(pos, q))
        assert np.allclose(got_pos, pos) and np.allclose(
            quat_to_rotation(got_q), quat_to_rotation(q)
        )


def test_hamming_matches_bitwise_count():
    rng = np.random.default_rng(1)
    a = rng.integers(0, 256, (50, 32), dtype=np.uint8)
    b = rng.integers(0, 256, (50, 32), dtype=np.uint8)
    expected = [
        sum(bin(x ^ y).count("1") for x, y in zip(ra, rb, strict=True))
        for ra, rb in zip(a, b, strict=True)
    ]
    assert hamming(a, b).tolist() == expected


@pytest.mark.parametrize(
    ("n_outliers", "guess_rotation", "guess_shift"),
    [
        (40, np.zeros(3), np.array([0.01, -0.01, 0.01])),  # the prediction's refinement holds
        (130, np.array([0.0, 0.0, 0.35]), np.array([0.15, -0.1, 0.1])),  # too few: RANSAC
    ],
)
def test_pnp_recovers_pose_with_outliers(
    n_outliers: int, guess_rotation: np.ndarray, guess_shift: np.ndarray
):
    rng = np.random.default_rng(2)
    camera = CameraModel()
    truth = camera.world_to_camera(
        [0.1, -0.05, 0.6], euler_to_quat(*np.array([[0.02], [-0.03], [0.4]]))[0]
    )
    pts = np.column_stack([rng.uniform(-0.4, 0.6, 300), rng.uniform(-0.4, 0.3, 300), np.zeros(300)])
    uv, depth = camera.project(pts, truth)
    ok = np.isfinite(uv).all(axis=1) & (depth > 0)
    pts, uv = pts[ok], uv[ok] + rng.normal(0.0, 0.3, (ok.sum(), 2))
    uv[:n_outliers] += rng.uniform(20, 60, (n_outliers, 2))  # gross outliers
    guess = Extrinsics(cv2.Rodrigues(guess_rotation)[0] @ truth.r_cw, truth.t_cw + guess_shift)
    res = solve_pnp(pts, uv, np.ones(len(pts)), camera.k, guess, 2.0, 50)
    assert res.pose is not None
    assert np.linalg.norm(res.pose.centre_m - truth.centre_m) < 3e-3
    assert not res.inliers[:n_outliers].any() and res.inliers[n_outliers:].mean() > 0.9


def test_refine_pose_converges_from_a_perturbed_pose():
    rng = np.random.default_rng(3)
    camera = CameraModel()
    truth = camera.world_to_camera([0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0])
    pts = np.column_stack([rng.uniform(-0.5, 0.5, 100), rng.uniform(-0.5, 0.5, 100), np.zeros(100)])
    uv, _ = camera.project(pts, truth)
    keep = np.isfinite(uv).all(axis=1)
    start = Extrinsics(
        cv2.Rodrigues(np.array([0.01, -0.02, 0.01]))[0] @ truth.r_cw, truth.t_cw + 0.02
    )
    got = refine_pose(start, pts[keep], uv[keep], np.ones(keep.sum()), camera.k)
    assert np.linalg.norm(got.centre_m - truth.centre_m) < 1e-6


def test_ate_alignment_and_rpe():
    rng = np.random.default_rng(4)
    ref = np.cumsum(rng.normal(0.0, 0.01, (200, 3)), axis=0)
    r = quat_to_rotation(euler_to_quat(np.array([0.1]), np.array([-0.2]), np.array([0.7]))[0])
    est = ref @ r.T + [0.3, -0.1, 0.05]
    assert ate_rmse(est, ref, align=False) > 0.05
    assert ate_rmse(est, ref, align=True) == pytest.approx(0.0, abs=1e-9)
    r_back, _ = rigid_alignment(est, ref)
    assert np.allclose(r_back, r.T, atol=1e-9)
    t = np.arange(200) * 0.1
    q = np.tile([1.0, 0.0, 0.0, 0.0], (200, 1))
    assert rpe_rmse(t, ref, q, ref, q, 1.0) == pytest.approx(0.0, abs=1e-12)
    drifted = ref + np.outer(t, [0.01, 0.0, 0.0])  # 1 cm/s drift -> 1 cm per second
    assert rpe_rmse(t, drifted, q, ref, q, 1.0) == pytest.approx(0.01, rel=1e-6)


def test_triangulation_keeps_points_beyond_the_minimum_depth():
    """Two keyframes 1 m up, 3 cm apart, looking down: points 0.5 m and 0.08 m under them are
    triangulated; with a 0.2 m minimum depth only the far ones are kept."""
    rng = np.random.default_rng(5)
    camera = CameraModel()
    look_down = np.diag([1.0, -1.0, -1.0])
    kf_poses = [Extrinsics(look_down, -look_down @ np.array([x, 0.0, 1.0])) for x in (0.0, 0.03)]
    far = np.column_stack([rng.uniform(-0.2, 0.2, (40, 2)), np.full(40, 0.5)])
    near = np.column_stack([rng.uniform(-0.01, 0.04, (40, 2)), np.full(40, 0.92)])
    pts = np.vstack([far, near])
    desc = rng.integers(0, 256, (len(pts), 32), dtype=np.uint8)
    kfs = []
    for i, pose in enumerate(kf_poses):
        uv, _ = camera.project(pts, pose)
        n = len(uv)
        feats = Features(uv, np.zeros(n, np.int32), desc, np.ones(n))
        kfs.append(Keyframe(i, float(i), pose, feats, np.full(n, -1), 0))
    every = triangulate(camera, kfs[0], kfs[1], 1.0, 2.0, min_depth_m=0.05)
    far_only = triangulate(camera, kfs[0], kfs[1], 1.0, 2.0, min_depth_m=0.2)
    assert (every.idx_b >= 40).sum() > 30 and (every.idx_b < 40).sum() > 30
    assert (far_only.idx_b < 40).sum() == (every.idx_b < 40).sum()
    assert not (far_only.idx_b >= 40).any()
    assert np.allclose(far_only.points_m, pts[far_only.idx_b], atol=1e-6)
