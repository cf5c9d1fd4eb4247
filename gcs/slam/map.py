"""The SLAM's map: metric 3-D points with ORB descriptors, and the keyframes that observed them.

World frame z up, metres. Point ids are indices into the arrays, stable between
:meth:`SlamMap.forget_keyframe` calls (culled points stay as dead rows until then, so keyframe
observations never dangle); forgetting a keyframe renumbers keyframes and points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.camera.model import Extrinsics
from gcs.slam.features import Features
from plugins.base import FloatArray

MIN_VISIBLE_TO_CULL = 12
MIN_FOUND_RATIO = 0.25


@dataclass(slots=True)
class Keyframe:
    """A frame kept in the map. point_ids[i] is the map point of keypoint i, or -1;
    n_tracked: map points it tracked when it was inserted (before triangulating new ones)."""

    kf_id: int
    t_s: float
    pose: Extrinsics
    features: Features
    point_ids: np.ndarray
    n_tracked: int


class SlamMap:
    """Map points (positions, descriptors, visibility statistics) and keyframes.

    level0_distance_m: distance from which a point's descriptor would be seen at pyramid level 0
    (observed distance * scale ** octave), to predict its level from another distance.
    """

    def __init__(self) -> None:
        self.points_m = np.zeros((0, 3))
        self.desc = np.zeros((0, 32), dtype=np.uint8)
        self.level0_distance_m = np.zeros(0)
        self.alive = np.zeros(0, dtype=bool)
        self.n_visible = np.zeros(0, dtype=np.int64)
        self.n_found = np.zeros(0, dtype=np.int64)
        self.keyframes: list[Keyframe] = []
        self.keyframes_added = 0  # ever, forgotten ones included (the map changed when it grows)

    def __len__(self) -> int:
        return int(self.alive.sum())

    def add_points(
        self, points_m: FloatArray, centre_m: FloatArray, features: Features, idx: np.ndarray
    ) -> np.ndarray:
        """Append points (N, 3) seen as keypoints ``idx`` of ``features`` by a camera at
        ``centre_m``; returns their ids."""
        first = len(self.points_m)
        self.points_m = np.vstack([self.points_m, points_m])
        self.desc = np.vstack([self.desc, features.desc[idx]])
        distance = np.linalg.norm(points_m - centre_m, axis=1)
        self.level0_distance_m = np.concatenate(
            [self.level0_distance_m, distance * features.sigma_px[idx]]
        )
        self.alive = np.concatenate([self.alive, np.ones(len(points_m), dtype=bool)])
        self.n_visible = np.concatenate([self.n_visible, np.ones(len(points_m), dtype=np.int64)])
        self.n_found = np.concatenate([self.n_found, np.ones(len(points_m), dtype=np.int64)])
        return np.arange(first, first + len(points_m))

    def add_keyframe(
        self, t_s: float, pose: Extrinsics, features: Features, point_ids: np.ndarray
    ) -> Keyframe:
        kf = Keyframe(
            len(self.keyframes), t_s, pose, features, point_ids.copy(), int((point_ids >= 0).sum())
        )
        self.keyframes.append(kf)
        self.keyframes_added += 1
        matched = np.flatnonzero(point_ids >= 0)
        ids = point_ids[matched]
        # The newest view's descriptor follows the scale change of a descending camera.
        self.desc[ids] = features.desc[matched]
        distance = np.linalg.norm(self.points_m[ids] - pose.centre_m, axis=1)
        self.level0_distance_m[ids] = distance * features.sigma_px[matched]
        return kf

    def record_tracking(self, visible_ids: np.ndarray, found_ids: np.ndarray) -> None:
        """Count a frame in which ``visible_ids`` projected into view and ``found_ids`` matched."""
        self.n_visible[visible_ids] += 1
        self.n_found[found_ids] += 1

    def cull(self) -> int:
        """Kill points seen often but rarely matched (e.g. wrong depth); returns how many."""
        bad = (
            self.alive
            & (self.n_visible >= MIN_VISIBLE_TO_CULL)
            & (self.n_found < MIN_FOUND_RATIO * self.n_visible)
        )
        self.kill(np.flatnonzero(bad))
        return int(bad.sum())

    def kill(self, point_ids: np.ndarray) -> None:
        """Mark points dead and erase every keyframe's observation of them."""
        bad = np.zeros(len(self.points_m), dtype=bool)
        bad[point_ids] = True
        self.alive &= ~bad
        for kf in self.keyframes:
            kf.point_ids[(kf.point_ids >= 0) & bad[np.maximum(kf.point_ids, 0)]] = -1

    def erase_observations(self, kf_ids: np.ndarray, point_ids: np.ndarray) -> None:
        """Forget that keyframe ``kf_ids[i]`` saw point ``point_ids[i]`` (the point stays)."""
        for kf_id in np.unique(kf_ids):
            kf = self.keyframes[kf_id]
            kf.point_ids[np.isin(kf.point_ids, point_ids[kf_ids == kf_id])] = -1

    def forget_keyframe(self, protect_newest: int) -> None:
        """Forget the most redundant keyframe: the one nearest (camera centres) to another
        keyframe, never the first (the refine's gauge) nor the newest ``protect_newest``; then
        kill the points no keyframe observes any more and drop every dead point, renumbering
        keyframe ids (their list positions) and point ids (every keyframe's ``point_ids``)."""
        kfs = self.keyframes
        candidates = np.arange(1, len(kfs) - protect_newest)
        if not len(candidates):
            return
        centres = np.array([kf.pose.centre_m for kf in kfs])
        gaps = np.linalg.norm(centres[candidates, None, :] - centres[None, :, :], axis=2)
        gaps[np.arange(len(candidates)), candidates] = np.inf  # not itself
        del kfs[int(candidates[np.argmin(gaps.min(axis=1))])]
        for i, kf in enumerate(kfs):
            kf.kf_id = i
        self.alive &= self.n_observations() > 0
        self._drop_dead_points()

    def _drop_dead_points(self) -> None:
        keep = self.alive
        new_id = np.cumsum(keep) - 1
        for kf in self.keyframes:
            seen = kf.point_ids >= 0
            kf.point_ids[seen] = np.where(keep[kf.point_ids[seen]], new_id[kf.point_ids[seen]], -1)
        self.points_m, self.desc = self.points_m[keep], self.desc[keep]
        self.level0_distance_m = self.level0_distance_m[keep]
        self.n_visible, self.n_found = self.n_visible[keep], self.n_found[keep]
        self.alive = self.alive[keep]

    def n_observations(self) -> np.ndarray:
        """Keyframes observing each point (P,)."""
        counts = np.zeros(len(self.points_m), dtype=np.int64)
        for kf in self.keyframes:
            np.add.at(counts, kf.point_ids[kf.point_ids >= 0], 1)
        return counts

    def alive_ids(self) -> np.ndarray:
        return np.flatnonzero(self.alive)
