"""The flight in rerun: the received JPEG with its tracked features in a camera frustum at the
SLAM pose, the SLAM map, the SLAM and true paths, the floor and tables, and the signals in one
plot per unit (entity layout and views: :mod:`gcs.viz.layout`).

Size: the JPEG as received (no raw pixels), the map only at keyframes (at most every
``MAP_PERIOD_S``), the paths as segments (:mod:`gcs.viz.trail`); a recording grows linearly
with the flight (``benchmarks/bench_rerun.py`` measures MB per minute).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np
import rerun as rr

from core.settings import RerunSettings
from gcs.frames.frame import Frame
from gcs.slam.map import SlamMap
from gcs.viz.layout import CAMERA, EVENTS, IMAGE, SIGNALS, TIMELINE, VEHICLE, blueprint
from gcs.viz.scene import Scene
from gcs.viz.trail import Trail

SIGNAL_PERIOD_S = 1.0
"""Signals are sent in columns at most this often [s of vehicle time] (live viewers lag by it)."""
MAP_PERIOD_S = 2.0
"""The map is re-logged at a new keyframe only when this much vehicle time has passed [s]."""
FRUSTUM_DEPTH_M = 0.25  # where the 3-D view draws the image plane in front of the camera
VIDEO_JPEG_QUALITY = 80  # for frames that came decoded (video sources), re-encoded for rerun
FILE_BATCHING = rr.ChunkBatcherConfig(flush_tick=5.0, flush_num_bytes=8 * 2**20, flush_num_rows=500)
"""A file gets chunks of about 2 s of a flight (500 rows: ~16 entities at 15 Hz) rather than one
per entity every 200 ms (rerun's default, made for live viewers): each chunk costs ~1 kB of
metadata in the file and in the writer's memory until the file is closed."""
TRACKED_RGB, UNTRACKED_RGB = (0, 220, 0), (230, 40, 40)
PATH_RGB = {"slam": (40, 120, 255), "truth": (60, 200, 90)}
MAP_RGB = (255, 170, 0)


class FlightView:
    """One rerun recording of one flight; ``mode`` off gives a view that logs nothing.

    scene: the floor, boxes and camera rig (None: no floor, boxes or frustum).
    """

    def __init__(
        self,
        settings: RerunSettings,
        rrd_path: Path | None,
        run_name: str,
        scene: Scene | None = None,
    ) -> None:
        self.enabled = settings.mode != "off"
        self.rrd_path = rrd_path if settings.mode == "file" else None
        if not self.enabled:
            return
        batching = FILE_BATCHING if settings.mode == "file" else None
        self.rec = rr.RecordingStream("gebridge", recording_id=run_name, batcher_config=batching)
        if settings.mode == "file":
            if rrd_path is None:
                raise ValueError("rerun mode 'file' needs a path for the .rrd recording")
            rrd_path.parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(rrd_path)
        elif settings.mode == "spawn":
            self.rec.spawn()
        elif settings.address:
            self.rec.connect_grpc(settings.address)
        else:
            self.rec.connect_grpc()
        self.rec.send_blueprint(blueprint(scene))
        self._trails = {"slam": Trail(), "truth": Trail()}
        self._map_logged: tuple[int, float] = (0, -np.inf)  # (keyframes added, time) last map
        self._last_t_s = 0.0
        self._pending: dict[str, list[tuple[float, float]]] = defaultdict(list)
        self._signals_sent_s = -np.inf
        self._camera_every_n = settings.camera_every_n
        self._frames_seen = 0
        self._log_static(scene)

    def _log_static(self, scene: Scene | None) -> None:
        log = self.rec.log
        log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for series in SIGNALS.values():
            style = rr.SeriesLines(
                colors=[series.color],
                names=[series.label],
                widths=[1.5],
                interpolation_mode="StepAfter" if series.steps else "Linear",
            )
            log(series.entity, style, static=True)
        if scene is None:
            return
        corners = scene.floor_corners_m()
        log(
            "world/floor",
            rr.Mesh3D(
                vertex_positions=corners,
                triangle_indices=[[0, 1, 2], [0, 2, 3]],
                albedo_factor=[120, 120, 128, 255],
            ),
            static=True,
        )
        if len(scene.box_mins_m):
            log(
                "world/boxes",
                rr.Boxes3D(
                    mins=scene.box_mins_m,
                    sizes=scene.box_sizes_m,
                    colors=[[150, 105, 60, 200]],
                    fill_mode="Solid",
                    labels=["table"] * len(scene.box_mins_m),
                ),
                static=True,
            )
        if scene.rig is not None:
            rig = scene.rig
            log(
                CAMERA,
                rr.Transform3D(translation=rig.offset_body_m, mat3x3=rig.r_body_camera),
                static=True,
            )
            log(
                IMAGE,
                rr.Pinhole(
                    image_from_camera=rig.k_px,
                    resolution=[rig.width_px, rig.height_px],
                    image_plane_distance=FRUSTUM_DEPTH_M,
                ),
                static=True,
            )

    def _at(self, t_s: float) -> None:
        self._last_t_s = t_s
        self.rec.set_time(TIMELINE, duration=t_s)

    def camera(
        self,
        frame: Frame,
        keypoints_px: np.ndarray | None = None,
        tracked: np.ndarray | None = None,
    ) -> None:
        """The frame as received (its JPEG; a decoded video frame is re-encoded) and its
        features (N, 2) px, ``tracked`` (N,) marking those matched to the map; every
        ``camera_every_n``-th frame only."""
        if not self.enabled:
            return
        self._frames_seen += 1
        if (self._frames_seen - 1) % self._camera_every_n:
            return
        self._at(frame.t_s)
        jpeg = np.frombuffer(_jpeg_of(frame), np.uint8)  # bytes would be converted one by one
        self.rec.log(IMAGE, rr.EncodedImage(contents=jpeg, media_type="image/jpeg"))
        if keypoints_px is None:
            return
        mask = np.zeros(len(keypoints_px), bool) if tracked is None else tracked.astype(bool)
        for name, rows, color in (
            ("tracked", mask, TRACKED_RGB),
            ("untracked", ~mask, UNTRACKED_RGB),
        ):
            points = np.asarray(keypoints_px, np.float32)[rows]
            self.rec.log(f"{IMAGE}/{name}", rr.Points2D(points, colors=[color], radii=1.5))

    def poses(
        self,
        t_s: float,
        slam_pos_m: np.ndarray,
        slam_q_wxyz: np.ndarray,
        truth_pos_m: np.ndarray | None,
    ) -> None:
        """The SLAM body pose (moves the camera frustum) and, when known, the true position;
        world z up [m], ``slam_q_wxyz`` body to world [w, x, y, z]."""
        if not self.enabled:
            return
        self._at(t_s)
        w, x, y, z = (float(v) for v in slam_q_wxyz)
        self.rec.log(
            VEHICLE,
            rr.Transform3D(translation=slam_pos_m, quaternion=rr.Quaternion(xyzw=[x, y, z, w])),
        )
        self._trail("slam", t_s, slam_pos_m)
        if truth_pos_m is not None:
            self.rec.log(
                "world/truth/position",
                rr.Points3D([truth_pos_m], colors=[PATH_RGB["truth"]], radii=0.01),
            )
            self._trail("truth", t_s, truth_pos_m)

    def _trail(self, name: str, t_s: float, pos_m: np.ndarray) -> None:
        for index, points in self._trails[name].add(t_s, pos_m):
            self._log_segment(name, index, points)

    def _log_segment(self, name: str, index: int, points: np.ndarray) -> None:
        self.rec.log(
            f"world/{name}/path/{index:04d}",
            rr.LineStrips3D([points.astype(np.float32)], colors=[PATH_RGB[name]], radii=0.005),
        )

    def slam_map(self, t_s: float, slam_map: SlamMap) -> None:
        """The live map points at a new keyframe (at most every MAP_PERIOD_S)."""
        if not self.enabled:
            return
        keyframes, logged_s = self._map_logged
        if slam_map.keyframes_added == keyframes or t_s - logged_s < MAP_PERIOD_S:
            return
        self._map_logged = (slam_map.keyframes_added, t_s)
        self._at(t_s)
        points = slam_map.points_m[slam_map.alive].astype(np.float32)
        self.rec.log("world/map", rr.Points3D(points, colors=[MAP_RGB], radii=0.004))

    def signals(self, t_s: float, values: dict[str, float | None]) -> None:
        """Scalars by the keys of :data:`gcs.viz.layout.SIGNALS`; None / nan are skipped.
        Buffered and sent as columns every SIGNAL_PERIOD_S (one call per signal, not per
        step)."""
        if not self.enabled:
            return
        for key, value in values.items():
            if key not in SIGNALS:
                raise ValueError(f"unknown signal {key!r}; known: {', '.join(SIGNALS)}")
            if value is not None and np.isfinite(value):
                self._pending[SIGNALS[key].entity].append((t_s, float(value)))
        if t_s - self._signals_sent_s >= SIGNAL_PERIOD_S:
            self._send_signals(t_s)

    def _send_signals(self, t_s: float) -> None:
        for entity, rows in self._pending.items():
            if rows:
                times, scalars = zip(*rows, strict=True)
                self.rec.send_columns(
                    entity,
                    indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                    columns=rr.Scalars.columns(scalars=scalars),
                )
                rows.clear()
        self._signals_sent_s = t_s

    def event(self, t_s: float, text: str, level: str = "INFO") -> None:
        if not self.enabled:
            return
        self._at(t_s)
        self.rec.log(EVENTS, rr.TextLog(text, level=level))

    def close(self) -> None:
        if not self.enabled:
            return
        self._send_signals(self._last_t_s)
        self._at(self._last_t_s)
        for name, trail in self._trails.items():
            for index, points in trail.flush():
                self._log_segment(name, index, points)
        self.rec.flush()
        self.rec.disconnect()
        self.enabled = False


def _jpeg_of(frame: Frame) -> bytes:
    if frame.jpeg is not None:
        return frame.jpeg
    ok, buf = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, VIDEO_JPEG_QUALITY])
    if not ok:
        raise ValueError(f"could not JPEG-encode a frame of shape {frame.image.shape}")
    return buf.tobytes()
