"""The SLAM facade the ground station calls at the vision rate: metric monocular ORB SLAM.

Initialised once from a faultless altitude and the IMU attitude (synthetic ground-plane depth,
thesis eq. 2.8), it then tracks each frame against its own map (projection-guided ORB matching +
PnP RANSAC), adds keyframes and triangulates new points between them with its own poses. It never
reads the altimeter again, so it stays metric while the altimeter fails and a table under the
vehicle is mapped at its true height instead of bending the floor.

World frame: z up, origin on the floor below the vehicle at initialisation, axes those of the
attitude given to :meth:`MetricMonoSlam.initialise` (so the vehicle's yaw in the SLAM frame starts
equal to its IMU yaw). Poses are of the vehicle body origin (metres, ``[w, x, y, z]``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import cv2
import numpy as np

from core.camera.model import CameraModel, Extrinsics, quat_to_rotation
from core.settings import SlamSettings
from gcs.slam.features import Features, OrbExtractor
from gcs.slam.geometry import body_pose
from gcs.slam.ground_init import ground_map_points, init_pose
from gcs.slam.local_map import match_local
from gcs.slam.map import Keyframe, SlamMap
from gcs.slam.refine import refine_window
from gcs.slam.relocalise import relocalise
from gcs.slam.tracking import PnpResult, TiltPrior, solve_pnp
from gcs.slam.triangulation import triangulate
from plugins.base import FloatArray

SlamState = Literal["ok", "lost", "relocalised"]

WIDE_RADIUS_FACTOR = 3.0  # search radius multiplier when the prediction was poor
PARTNER_WINDOW = 6  # ... chosen by baseline among this many of the newest
MIN_FRAMES_BETWEEN_KEYFRAMES = 2
KEYFRAME_MIN_TRACKED_FACTOR = 4
"""A keyframe also when fewer than this many times ``min_inliers`` points are tracked (the view
is changing faster than the distance rule sees, e.g. a table edge passing underneath)."""
MIN_DEPTH_M = 0.05  # floor of the scene depth used to scale the keyframe distance
MIN_DEPTH_FRACTION = 0.3
"""New points must lie at least this share of the keyframe's median scene depth in front of the
camera: at a table edge a nearly lost view's pose error can put a whole triangulation a few cm in
front of the lens, which the next frames then track with the camera frozen in place."""
VELOCITY_SMOOTHING = 0.3  # first-order filter gain on frame-to-frame velocity (pose jitter)


@dataclass(frozen=True, slots=True)
class SlamPose:
    """Pose of the vehicle body origin at ``t_s`` in the SLAM world frame (z up, metres).

    ok: the frame was tracked; otherwise pos_m / q_body_to_world repeat the last good pose.
    n_inliers: PnP inliers of this frame; state: "ok", "lost" or "relocalised" (this frame
    recovered from a loss by matching against the whole map).
    """

    t_s: float
    ok: bool
    pos_m: FloatArray
    q_body_to_world: FloatArray
    n_inliers: int
    state: SlamState


class MetricMonoSlam:
    """Metric monocular SLAM on one camera (see the module docstring for frames)."""

    def __init__(self, camera: CameraModel, settings: SlamSettings) -> None:
        """``camera``: the frames' camera; with ``settings.track_width_px`` the SLAM tracks at
        the pyramid level no wider than that (``self.camera``, ``self.level``), reducing each
        frame with ``cv2.pyrDown`` (keypoints shown on the frame stay in frame pixels)."""
        self.frame_camera = camera
        self.level = 0
        while (
            settings.track_width_px is not None
            and camera.pyramid_level(self.level).width_px > settings.track_width_px
        ):
            self.level += 1
        self.camera = camera.pyramid_level(self.level)
        self.settings = settings
        self.map = SlamMap()
        self._orb = OrbExtractor(
            settings.n_features, settings.n_levels, settings.scale_factor, settings.fast_threshold
        )
        self._pose: Extrinsics | None = None
        self._init_depth_m = 1.0
        self._t_s = 0.0
        self._velocity_m_s = np.zeros(3)
        self._lost = False
        self._frames_since_keyframe = 0
        self._pending_map: tuple[float, Features, np.ndarray, np.ndarray] | None = None
        self._hint_at_pose: FloatArray | None = None
        self._hint_pending: FloatArray | None = None
        self.keypoints_px: FloatArray = np.zeros((0, 2))  # detected (image) positions
        self._detected_px: FloatArray = self.keypoints_px
        self.inlier_mask: np.ndarray = np.zeros(0, dtype=bool)
        self.refine_singular = 0  # keyframe refines cut short by a singular system

    @property
    def initialised(self) -> bool:
        return self._pose is not None

    @property
    def map_points_m(self) -> FloatArray:
        """Live map points (N, 3), world frame [m]."""
        return self.map.points_m[self.map.alive]

    def initialise(
        self, image: np.ndarray, t_s: float, altitude_m: float, attitude_q_body_to_world: FloatArray
    ) -> bool:
        """Build the initial map from one faultless altitude [m] and the IMU attitude.

        Every keypoint gets the synthetic ground-plane depth of eq. (2.8). Returns False (and
        stays uninitialised) when the frame has too few usable keypoints.
        """
        pose = init_pose(self.camera, altitude_m, attitude_q_body_to_world)
        features = self._features(image)
        points, idx = ground_map_points(self.camera, pose, features)
        if len(idx) < 2 * self.settings.min_inliers:
            return False
        self.map = SlamMap()
        ids = self.map.add_points(points, pose.centre_m, features, idx)
        point_ids = np.full(len(features), -1, dtype=np.int64)
        point_ids[idx] = ids
        self.map.add_keyframe(t_s, pose, features, point_ids)
        self._pose, self._t_s, self._velocity_m_s = pose, t_s, np.zeros(3)
        self._init_depth_m = self._median_depth_m(pose, ids)
        self._lost, self._frames_since_keyframe = False, 0
        self._pending_map = None
        self._hint_at_pose = quat_to_rotation(attitude_q_body_to_world)
        self.keypoints_px, self.inlier_mask = self._detected_px, point_ids >= 0
        return True

    def track(
        self, image: np.ndarray, t_s: float, attitude_hint_q: FloatArray | None = None
    ) -> SlamPose:
        """Pose of the vehicle when ``image`` was taken at ``t_s`` [s].

        attitude_hint_q: IMU attitude (same world frame as at initialisation). Its change since
        the last tracked frame predicts where map points appear; its gravity direction is a
        prior on the camera tilt (``SlamSettings.tilt_prior_deg``, 0 = vision only).

        The map update this frame calls for (a keyframe and its triangulation) is deferred:
        :meth:`update_map` runs it, e.g. after the pose has been used for a setpoint, and the
        next ``track`` runs it first if nobody did, so the results are the same either way.
        """
        if self._pose is None:
            raise RuntimeError("MetricMonoSlam.track called before a successful initialise()")
        self.update_map()
        features = self._features(image)
        predicted = self._predict(t_s, attitude_hint_q)
        state: SlamState = "lost"
        tracked = None if self._lost else self._track_local(features, predicted)
        if tracked is None:
            tracked = relocalise(
                self.camera,
                self.map,
                features,
                self.settings.match_radius_px,
                self.settings.reprojection_px,
                self.settings.min_inliers,
            )
            if tracked is not None:
                state = "relocalised"
        else:
            state = "ok"
        self.keypoints_px = self._detected_px
        self.inlier_mask = np.zeros(len(features), dtype=bool)
        if tracked is None:
            self._lost = True
            self._velocity_m_s = np.zeros(3)
            return self._output(t_s, False, 0, "lost")
        result, pt_ids, kp_ids = tracked
        assert result.pose is not None
        self.inlier_mask[kp_ids[result.inliers]] = True
        self._accept(t_s, result.pose, state == "relocalised")
        self._lost = False
        self._pending_map = (t_s, features, pt_ids[result.inliers], kp_ids[result.inliers])
        return self._output(t_s, True, result.n_inliers, state)

    def update_map(self) -> None:
        """Run the deferred map update of the last tracked frame (no-op if none)."""
        if self._pending_map is not None:
            pending, self._pending_map = self._pending_map, None
            self._maybe_add_keyframe(*pending)

    def _features(self, image: np.ndarray) -> Features:
        """ORB features of a frame of the camera's size (the frame camera's, reduced to the
        tracking level), at ideal (undistorted) pixels; the detected image positions stay in
        ``keypoints_px`` for display, in the frame's pixels."""
        frame_size = (self.frame_camera.height_px, self.frame_camera.width_px)
        level = self.level if self.level and image.shape[:2] == frame_size else 0
        for _ in range(level):
            image = cv2.pyrDown(image)
        self.camera.check_image(image)  # any other size is refused with a clear error
        features = self._orb.extract(image)
        self._detected_px = (features.uv_px + 0.5) * 2**level - 0.5
        if not self.camera.distorted:
            return features
        return replace(features, uv_px=self.camera.undistort_px(features.uv_px))

    def _predict(self, t_s: float, attitude_hint_q: FloatArray | None) -> Extrinsics:
        """Constant-velocity prediction of the camera pose, rotated by the IMU's attitude change
        since the last tracked frame when a hint is given (the increment, not the absolute
        attitude: the SLAM's own rotation may carry a small offset consistent with its map)."""
        assert self._pose is not None
        dt = max(0.0, t_s - self._t_s)
        centre = self._pose.centre_m + self._velocity_m_s * dt
        r_cw = self._pose.r_cw
        hint = None if attitude_hint_q is None else quat_to_rotation(attitude_hint_q)
        if hint is not None and self._hint_at_pose is not None:
            # camera-frame rotation increment: R_cw_new = R_bc^T dR_b^T R_bc R_cw_old
            delta_b = hint.T @ self._hint_at_pose
            r_cw = self.camera.r_bc.T @ delta_b @ self.camera.r_bc @ r_cw
        self._hint_pending = hint
        return Extrinsics(r_cw=r_cw, t_cw=-r_cw @ centre)

    def _track_local(
        self, features: Features, predicted: Extrinsics
    ) -> tuple[PnpResult, np.ndarray, np.ndarray] | None:
        s = self.settings
        radius = s.match_radius_px
        pt_ids, kp_ids, visible = match_local(self.camera, self.map, predicted, features, radius)
        if len(pt_ids) < 2 * s.min_inliers:
            pt_ids, kp_ids, visible = match_local(
                self.camera, self.map, predicted, features, WIDE_RADIUS_FACTOR * radius
            )
        result = solve_pnp(
            self.map.points_m[pt_ids],
            features.uv_px[kp_ids],
            features.sigma_px[kp_ids],
            self.camera.k,
            predicted,
            s.reprojection_px,
            s.ransac_iterations,
            self._tilt_prior(),
        )
        self.map.record_tracking(visible, pt_ids[result.inliers])
        if result.pose is None or result.n_inliers < s.min_inliers:
            return None
        return result, pt_ids, kp_ids

    def _tilt_prior(self) -> TiltPrior | None:
        """The IMU's gravity direction for this frame, when a hint came and the prior is on."""
        if self._hint_pending is None or self.settings.tilt_prior_deg <= 0.0:
            return None
        up_cam = self.camera.r_bc.T @ self._hint_pending.T @ np.array([0.0, 0.0, 1.0])
        return TiltPrior(up_cam, np.radians(self.settings.tilt_prior_deg))

    def _accept(self, t_s: float, pose: Extrinsics, relocalised: bool) -> None:
        assert self._pose is not None
        dt = t_s - self._t_s
        if dt > 0.0 and not relocalised:
            measured = (pose.centre_m - self._pose.centre_m) / dt
            self._velocity_m_s += VELOCITY_SMOOTHING * (measured - self._velocity_m_s)
        else:
            self._velocity_m_s = np.zeros(3)
        self._pose, self._t_s = pose, t_s
        self._hint_at_pose = self._hint_pending

    def _maybe_add_keyframe(
        self, t_s: float, features: Features, pt_ids: np.ndarray, kp_ids: np.ndarray
    ) -> None:
        """Add a keyframe when the camera is far from every keyframe or sees too little of the
        nearest one; triangulate new points against the previous keyframes."""
        assert self._pose is not None
        s = self.settings
        self._frames_since_keyframe += 1
        weak = len(pt_ids) < KEYFRAME_MIN_TRACKED_FACTOR * s.min_inliers
        if self._frames_since_keyframe < MIN_FRAMES_BETWEEN_KEYFRAMES and not weak:
            return
        nearest = self._nearest_keyframe(self._pose.centre_m)
        distance = float(np.linalg.norm(nearest.pose.centre_m - self._pose.centre_m))
        # Parallax and scale change go with baseline / depth: the translation that triggers a
        # keyframe shrinks with the depth of the scene (the floor, or a table top under it).
        depth_ratio = self._median_depth_m(self._pose, pt_ids) / self._init_depth_m
        if (
            distance < s.keyframe_translation_m * depth_ratio
            and len(pt_ids) >= s.keyframe_inlier_ratio * nearest.n_tracked
            and not weak
        ):
            return
        point_ids = np.full(len(features), -1, dtype=np.int64)
        point_ids[kp_ids] = pt_ids
        previous = self._triangulation_partners(self._pose.centre_m)
        kf = self.map.add_keyframe(t_s, self._pose, features, point_ids)
        for other in previous:
            new = triangulate(
                self.camera,
                other,
                kf,
                s.min_parallax_deg,
                s.reprojection_px,
                MIN_DEPTH_FRACTION * depth_ratio * self._init_depth_m,
            )
            ids = self.map.add_points(new.points_m, kf.pose.centre_m, features, new.idx_b)
            kf.point_ids[new.idx_b] = ids
            other.point_ids[new.idx_a] = ids
        self.map.cull()
        if s.refine:
            if refine_window(self.camera, self.map, s.refine_window).singular:
                self.refine_singular += 1
            self._pose = kf.pose
        if len(self.map.keyframes) > s.max_keyframes:  # a long hover: keep the memory flat
            self.map.forget_keyframe(protect_newest=max(s.refine_window, PARTNER_WINDOW))
        self._frames_since_keyframe = 0

    def _median_depth_m(self, pose: Extrinsics, point_ids: np.ndarray) -> float:
        """Median depth [m] of map points ``point_ids`` in the camera of ``pose`` (at least
        MIN_DEPTH_M)."""
        if not len(point_ids):
            return MIN_DEPTH_M
        depth = (self.map.points_m[point_ids] @ pose.r_cw.T + pose.t_cw)[:, 2]
        return max(float(np.median(depth)), MIN_DEPTH_M)

    def _triangulation_partners(self, centre_m: FloatArray) -> list[Keyframe]:
        """The newest keyframe (most overlap) and, among the last PARTNER_WINDOW, the one with
        the widest baseline to ``centre_m`` (depth from a wide baseline is more accurate)."""
        recent = self.map.keyframes[-PARTNER_WINDOW:]
        baselines = [float(np.linalg.norm(kf.pose.centre_m - centre_m)) for kf in recent]
        widest = recent[int(np.argmax(baselines))]
        return [widest] if widest is recent[-1] else [widest, recent[-1]]

    def _nearest_keyframe(self, centre_m: FloatArray) -> Keyframe:
        centres = np.array([kf.pose.centre_m for kf in self.map.keyframes])
        return self.map.keyframes[int(np.argmin(np.linalg.norm(centres - centre_m, axis=1)))]

    def _output(self, t_s: float, ok: bool, n_inliers: int, state: SlamState) -> SlamPose:
        assert self._pose is not None
        pos, q = body_pose(self.camera, self._pose)
        return SlamPose(t_s, ok, pos, q, n_inliers, state)
