"""SLAM per-frame budget: ORB features and pyramid levels against accuracy, fair under load.

Renders each flight once (gcs.slam.flights, JPEG 70 as on the link) and feeds every frame to
one SLAM per configuration, in an order that rotates frame by frame, so a busy machine slows
every configuration alike; prints per configuration the median and p95 time of a ``track``
call, its ratio to the first configuration (the baseline, measured in the same run), the ATE
after alignment (% of path) and the tracked fraction.

Usage: python benchmarks/bench_slam_budget.py [--configs 600x6 400x4 300x4 300x3]
       [--flights hover-descent-hold table-pass] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

import cv2
import numpy as np

from core.camera.model import CameraModel
from core.settings import SlamSettings
from core.vehicle_settings import CameraSettings
from gcs.slam.evaluation import ate_rmse
from gcs.slam.slam import MetricMonoSlam
from lab.slam.flights import hover_descent_hold, imu_attitude, render_flight, table_pass

JPEG_QUALITY = 70


def parse_config(text: str) -> tuple[int, int]:
    features, levels = text.lower().split("x")
    return int(features), int(levels)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="+", default=["600x6", "400x4", "300x4", "300x3"])
    ap.add_argument("--flights", nargs="+", default=["hover-descent-hold", "table-pass"])
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    cv2.setNumThreads(1)
    configs = [parse_config(c) for c in a.configs]
    makers = {"hover-descent-hold": hover_descent_hold, "table-pass": table_pass}
    camera_settings = CameraSettings()
    camera = CameraModel.from_settings(camera_settings)
    print(f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'flight':<19}{'features x levels':>18}{'ms med':>8}{'ms p95':>8}{'x base':>8}"
          f"{'ATE %':>7}{'tracked':>8}")  # fmt: skip
    for name in a.flights:
        flight = makers[name](np.random.default_rng(a.seed))
        frames = list(render_flight(flight, camera_settings, a.seed, JPEG_QUALITY))
        hints = imu_attitude(flight, np.random.default_rng(a.seed + 1000))
        slams = [
            MetricMonoSlam(camera, SlamSettings(n_features=f, n_levels=lv)) for f, lv in configs
        ]
        for s in slams:
            if not s.initialise(frames[0], flight.t_s[0], flight.pos_m[0, 2], hints[0]):
                raise RuntimeError(f"{name}: SLAM initialisation failed")
        n, k = len(frames), len(slams)
        times, pos, ok = np.zeros((k, n)), np.zeros((k, n, 3)), np.zeros((k, n), dtype=bool)
        pos[:, 0] = [0.0, 0.0, flight.pos_m[0, 2]]
        ok[:, 0] = True
        for i in range(1, n):
            for j in range(k):
                c = (i + j) % k  # rotate who goes first
                t0 = time.perf_counter()
                p = slams[c].track(frames[i], flight.t_s[i], hints[i])
                times[c, i] = time.perf_counter() - t0
                pos[c, i], ok[c, i] = p.pos_m, p.ok
        ref = flight.pos_m - flight.pos_m[0] * [1.0, 1.0, 0.0]
        base = np.median(times[0, 1:])
        for c, (f, lv) in enumerate(configs):
            med = np.median(times[c, 1:])
            ate = ate_rmse(pos[c], ref, align=True)
            print(
                f"{name:<19}{f'{f} x {lv}':>18}{1e3 * med:8.2f}"
                f"{1e3 * np.percentile(times[c, 1:], 95):8.2f}{med / base:8.2f}"
                f"{100 * ate / flight.path_length_m:7.2f}{100 * ok[c].mean():7.1f}%"
            )


if __name__ == "__main__":
    main()
