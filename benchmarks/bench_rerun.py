"""Size of the rerun recording per minute of flight: the flight recorder (gcs.viz.rerun_view)
against the logger it replaced (raw pixels every frame, one 3-D point per pose per frame),
written side by side from the same frames in the same run.

The flight is synthetic but has the real flight's data rates and content: gcs.slam.flights'
hover-descent-hold (1 m, descent to 0.48 m, hold with x-y drift and +-0.1 m excursions)
stretched to N minutes, rendered by the SITL's camera at 15 Hz (320x240 grey, JPEG quality 70,
as the MAVLink image stream carries it), tracked by the real SLAM (its keypoints, inliers,
poses and map), and the nine signals of a ``gcs fly`` step per frame.

    python benchmarks/bench_rerun.py [minutes]        (default 2; the docs quote 10)
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import rerun as rr

from core.camera.image_protocol import jpeg_encode
from core.camera.model import CameraModel
from core.settings import RerunSettings, SlamSettings, load_settings
from gcs.frames.frame import Frame
from gcs.slam.slam import MetricMonoSlam
from gcs.viz.rerun_view import FlightView
from gcs.viz.scene import Scene
from lab.slam.flights import hover_descent_hold
from sitl.camera.renderer import Renderer

TARGET_MB_PER_10_MIN = 160.0
SEED = 0


class PreviousLogger:
    """The logging calls of gcs/viz/rerun_view.py before issue 16 (commit b57f954), as the
    mission made them: the decoded image, coloured features, one 3-D point per pose, scalars."""

    def __init__(self, path: Path) -> None:
        self.rec = rr.RecordingStream("gebridge", recording_id="previous")
        self.rec.save(path)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def step(self, frame: Frame, kp: np.ndarray, inl: np.ndarray, pos, truth, values) -> None:
        rec = self.rec
        rec.set_time("sim_time", duration=frame.t_s)
        rec.log("camera/image", rr.Image(frame.image))
        if len(kp):
            colors = np.where(inl[:, None], [[0, 220, 0]], [[230, 40, 40]]).astype(np.uint8)
            rec.log("camera/features", rr.Points2D(kp, colors=colors, radii=1.5))
        for name, p, color in (("slam", pos, [40, 120, 255]), ("truth", truth, [250, 250, 250])):
            rec.log(f"world/{name}", rr.Points3D([p], colors=[color], radii=0.005))
        for name, value in values.items():
            rec.log(f"signals/{name}", rr.Scalars(float(value)))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()


def main() -> None:
    minutes = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    settings = load_settings()
    flight = hover_descent_hold(np.random.default_rng(SEED), duration_s=60.0 * minutes)
    renderer = Renderer(settings.camera, settings.world, SEED)  # the flown floor texture
    camera = CameraModel.from_settings(settings.camera)
    slam = MetricMonoSlam(camera, SlamSettings())
    out = Path(tempfile.mkdtemp(prefix="bench_rerun_"))
    scene = Scene.from_settings(settings, camera)
    paths = {name: out / f"{name}.rrd" for name in ("previous", "new", "new every 2nd")}
    views = {
        name: FlightView(RerunSettings(mode="file", camera_every_n=n), paths[name], name, scene)
        for name, n in (("new", 1), ("new every 2nd", 2))
    }
    old = PreviousLogger(paths["previous"])
    log_s = dict.fromkeys(paths, 0.0)
    jpeg_bytes = 0
    n = len(flight.t_s)
    print(f"{minutes:g} min synthetic flight: {n} frames at 15 Hz, 320x240 grey JPEG q70")
    for i, (t, pos, q, vel) in enumerate(
        zip(flight.t_s, flight.pos_m, flight.q_body_to_world, flight.vel_m_s, strict=True)
    ):
        jpeg = jpeg_encode(renderer.render(pos, q, vel), settings.camera.jpeg_quality)
        jpeg_bytes += len(jpeg)
        image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_UNCHANGED)
        frame = Frame(float(t), i, image, jpeg)
        if i == 0:
            slam.initialise(image, t, pos[2], q)
            est_pos, est_q = np.array([0.0, 0.0, pos[2]]), q
        else:
            p = slam.track(image, t, q)
            est_pos, est_q = p.pos_m, p.q_body_to_world
        kp, inl = slam.keypoints_px, slam.inlier_mask
        values = {
            "z_ref": 0.48, "y_r": pos[2] + 0.1 * flight.fault[i], "y_v": est_pos[2],
            "truth_z": pos[2], "J": 0.05 + 0.5 * flight.fault[i], "fault": float(flight.fault[i]),
            "delta_hat": 0.1 * flight.fault[i], "delta_true": 0.1 * flight.fault[i],
            "vz_cmd": float(vel[2]),
        }  # fmt: skip
        for name, view in views.items():
            t0 = time.perf_counter()
            view.camera(frame, kp, inl)
            view.poses(t, est_pos, est_q, pos)
            view.slam_map(t, slam.map)
            view.signals(t, values)
            log_s[name] += time.perf_counter() - t0
        t0 = time.perf_counter()
        old.step(frame, kp, inl, est_pos, pos, values)
        log_s["previous"] += time.perf_counter() - t0
    for view in views.values():
        view.close()
    old.close()
    print(f"received JPEGs alone: {jpeg_bytes / 1e6 / minutes:.2f} MB/min")
    print(f"{'logger':14s} {'MB':>9s} {'MB/min':>8s} {'MB/10 min':>10s} {'ms/frame':>9s}")
    sizes = {}
    for name, path in paths.items():
        sizes[name] = path.stat().st_size / 1e6
        rate = sizes[name] / minutes
        print(
            f"{name:14s} {sizes[name]:9.2f} {rate:8.2f} {10 * rate:10.1f}"
            f" {1e3 * log_s[name] / n:9.3f}"
        )
        path.unlink()
    out.rmdir()
    per_10 = 10 * sizes["new"] / minutes
    verdict = "meets" if per_10 < TARGET_MB_PER_10_MIN else "MISSES"
    print(
        f"new / previous size: {sizes['new'] / sizes['previous']:.3f}; a 10-minute flight:"
        f" {per_10:.1f} MB ({verdict} the target < {TARGET_MB_PER_10_MIN:.0f} MB)"
    )


if __name__ == "__main__":
    main()
