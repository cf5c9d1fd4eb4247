"""The SLAM map's keyframe budget (``slam.max_keyframes``): a long hover that keeps adding
keyframes over the same floor forgets the most redundant one, drops dead points and
renumbers both, so the map (and the GCS's memory) stays bounded while every keyframe still
sees the same 3-D points."""

from __future__ import annotations

import numpy as np

from core.camera.model import CameraModel, Extrinsics
from core.settings import load_settings
from gcs.slam.features import Features
from gcs.slam.map import SlamMap
from gcs.slam.refine import refine_window

LOOK_DOWN = np.diag([1.0, -1.0, -1.0])
BUDGET, PROTECT = 12, 6


def _features(n: int) -> Features:
    uv = np.zeros((n, 2))
    return Features(uv, np.zeros(n, np.int32), np.zeros((n, 32), np.uint8), np.ones(n))


def _hover_map(rng: np.random.Generator, n_keyframes: int) -> tuple[SlamMap, list[np.ndarray]]:
    """Keyframes 1 m up wandering within 5 cm, each triangulating 40 new points and seeing 40
    of the previous one's; some points die (culled). Returns the map and, per keyframe, the
    true 3-D points of its observations."""
    slam_map = SlamMap()
    seen_xyz: list[np.ndarray] = []
    for i in range(n_keyframes):
        centre = np.array([*rng.normal(0.0, 0.05, 2), 1.0])
        new = np.column_stack([rng.uniform(-0.5, 0.5, (40, 2)), np.zeros(40)])
        ids = slam_map.add_points(new, centre, _features(40), np.arange(40))
        old = slam_map.keyframes[-1].point_ids[:40] if slam_map.keyframes else np.full(40, -1)
        point_ids = np.concatenate([ids, old])
        pose = Extrinsics(r_cw=LOOK_DOWN, t_cw=-LOOK_DOWN @ centre)
        slam_map.add_keyframe(float(i), pose, _features(80), point_ids)
        slam_map.kill(ids[rng.random(40) < 0.1])
        if len(slam_map.keyframes) > BUDGET:
            slam_map.forget_keyframe(PROTECT)
        seen_xyz = [_observed(slam_map, kf.point_ids) for kf in slam_map.keyframes]
    return slam_map, seen_xyz


def _observed(slam_map: SlamMap, point_ids: np.ndarray) -> np.ndarray:
    out = np.full((len(point_ids), 3), np.nan)
    ok = point_ids >= 0
    out[ok] = slam_map.points_m[point_ids[ok]]
    return out


def test_the_map_stays_within_its_budget_over_a_long_hover() -> None:
    sizes = []
    slam_map = SlamMap()
    for n in (50, 200, 400):
        slam_map, _ = _hover_map(np.random.default_rng(n), n)
        sizes.append((len(slam_map.keyframes), len(slam_map.points_m)))
    assert all(k == BUDGET for k, _ in sizes), sizes
    assert sizes[-1][1] <= 2 * sizes[0][1], sizes  # no dead rows piling up with the length
    assert len(slam_map.points_m) == len(slam_map) and slam_map.alive.all()
    assert [kf.kf_id for kf in slam_map.keyframes] == list(range(BUDGET))
    assert slam_map.keyframes[0].t_s == 0.0  # the first keyframe (the gauge) is never forgotten
    assert [kf.t_s for kf in slam_map.keyframes[-PROTECT:]] == [float(t) for t in range(394, 400)]


def test_forgetting_keeps_every_observation_on_its_point() -> None:
    rng = np.random.default_rng(3)
    slam_map, _ = _hover_map(rng, BUDGET)  # at the budget: nothing forgotten yet
    before = {kf.t_s: _observed(slam_map, kf.point_ids) for kf in slam_map.keyframes}
    centre = np.array([0.0, 0.0, 1.0])
    pose = Extrinsics(r_cw=LOOK_DOWN, t_cw=-LOOK_DOWN @ centre)
    slam_map.add_keyframe(99.0, pose, _features(80), slam_map.keyframes[-1].point_ids.copy())
    before[99.0] = _observed(slam_map, slam_map.keyframes[-1].point_ids)
    centres = {kf.t_s: kf.pose.centre_m for kf in slam_map.keyframes}
    slam_map.forget_keyframe(PROTECT)
    (gone,) = set(before) - {kf.t_s for kf in slam_map.keyframes}
    nearest = {t: min(np.linalg.norm(c - o) for o in centres.values() if o is not c)
               for t, c in centres.items()}  # fmt: skip
    assert nearest[gone] == min(v for t, v in nearest.items() if 0 < t < 7)  # most redundant
    assert len(slam_map.keyframes) == BUDGET
    for kf in slam_map.keyframes:  # the same 3-D point behind every observation it kept
        now, was = _observed(slam_map, kf.point_ids), before[kf.t_s]
        kept = ~np.isnan(now[:, 0])
        np.testing.assert_array_equal(now[kept], was[kept])
        assert kept.sum() >= 0.9 * (~np.isnan(was[:, 0])).sum()  # only the forgotten one's went


def test_the_refine_runs_on_a_map_that_forgot_keyframes() -> None:
    settings = load_settings()
    camera = CameraModel.from_settings(settings.camera)
    slam_map, _ = _hover_map(np.random.default_rng(5), 60)
    result = refine_window(camera, slam_map, settings.slam.refine_window)
    assert np.isfinite(result.rms)
