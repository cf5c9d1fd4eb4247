"""The flight in rerun: camera with tracked features, SLAM and true trajectories, map points,
altitude signals, residual J, fault flag, estimated delta and commands.

Entity layout (timeline ``sim_time`` in seconds of simulation/vehicle time):
``camera/image``, ``camera/features`` (inliers green, others red), ``world/slam`` and
``world/truth`` (one point per frame, z up; the blueprint's 3D view shows every point up to the
time cursor, so the trajectories draw without re-logging them), ``world/map``,
``signals/<name>`` scalars.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from core.settings import RerunSettings

TIMELINE = "sim_time"


class FlightView:
    """One rerun recording of one flight. ``mode`` off gives a view that logs nothing."""

    def __init__(self, settings: RerunSettings, rrd_path: Path | None, run_name: str) -> None:
        self.enabled = settings.mode != "off"
        self.rrd_path = rrd_path if settings.mode == "file" else None
        if not self.enabled:
            return
        self.rec = rr.RecordingStream("gebridge", recording_id=run_name)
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
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.rec.send_blueprint(_blueprint())

    def _at(self, t_s: float) -> None:
        self.rec.set_time(TIMELINE, duration=t_s)

    def camera(
        self,
        t_s: float,
        image: np.ndarray,
        keypoints_px: np.ndarray | None = None,
        inliers: np.ndarray | None = None,
    ) -> None:
        """The received frame and its tracked features (N, 2) px with an inlier mask (N,)."""
        if not self.enabled:
            return
        self._at(t_s)
        self.rec.log("camera/image", rr.Image(image))
        if keypoints_px is not None and len(keypoints_px):
            mask = np.zeros(len(keypoints_px), bool) if inliers is None else inliers.astype(bool)
            colors = np.where(mask[:, None], [[0, 220, 0]], [[230, 40, 40]]).astype(np.uint8)
            self.rec.log("camera/features", rr.Points2D(keypoints_px, colors=colors, radii=1.5))

    def poses(
        self, t_s: float, slam_pos_m: np.ndarray | None, truth_pos_m: np.ndarray | None
    ) -> None:
        """The SLAM and (when known) true positions, world z up [m]: one point each."""
        if not self.enabled:
            return
        self._at(t_s)
        for name, pos, color in (
            ("slam", slam_pos_m, [40, 120, 255]),
            ("truth", truth_pos_m, [250, 250, 250]),
        ):
            if pos is not None:
                self.rec.log(
                    f"world/{name}",
                    rr.Points3D([np.asarray(pos, float)], colors=[color], radii=0.005),
                )

    def map_points(self, t_s: float, points_m: np.ndarray) -> None:
        if not self.enabled or not len(points_m):
            return
        self._at(t_s)
        self.rec.log("world/map", rr.Points3D(points_m, colors=[[255, 170, 0]], radii=0.004))

    def signals(self, t_s: float, values: dict[str, float]) -> None:
        """Scalars such as z_ref, y_r, y_v, truth_z, J, fault, delta_hat, vz_cmd."""
        if not self.enabled:
            return
        self._at(t_s)
        for name, value in values.items():
            if value is not None and np.isfinite(value):
                self.rec.log(f"signals/{name}", rr.Scalars(float(value)))

    def event(self, t_s: float, text: str, level: str = "INFO") -> None:
        if not self.enabled:
            return
        self._at(t_s)
        self.rec.log("events", rr.TextLog(text, level=level))

    def close(self) -> None:
        if self.enabled:
            self.rec.flush()
            self.rec.disconnect()
            self.enabled = False


def _blueprint() -> rrb.Blueprint:
    """3D view with the whole trajectory up to the cursor, camera, and the signal plots."""
    history = rrb.VisibleTimeRange(
        TIMELINE,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", time_ranges=history),
            rrb.Vertical(
                rrb.Spatial2DView(origin="camera"),
                rrb.TimeSeriesView(origin="signals"),
            ),
        )
    )
