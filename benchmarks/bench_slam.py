"""Benchmark of the metric monocular SLAM on rendered flights with ground truth.

Flights (lab.slam.flights): ``hover-descent-hold`` (1 m hover, descent to 0.48 m, hold with x-y
drift and +-0.1 m GE-fault-like excursions) and ``table-pass`` (1 m, over a 0.4 m table and
back), 30 s at 15 Hz, frames through a JPEG round trip (quality 70, as on the MAVLink link).
The SLAM is initialised once from the true altitude and attitude and never sees an altimeter
again, so "z err (faults)" is its plain altitude error in the fault windows.

Reported per flight and seed: ATE RMSE raw (metric world frame, no alignment) and after a rigid
SE(3) alignment, as % of path length, RPE over 1 s, max |z error| in the fault windows, fraction
of frames tracked, mean/p95 time per frame on one core (cv2.setNumThreads(1)) and fps; the
baseline row is ORB detection alone on the same frames (the floor any ORB SLAM pays).

The attitude given at initialisation and as the per-frame hint is, by default, an autopilot-like
estimate (lab.slam.flights.imu_attitude: 0.3 deg 1-sigma roll/pitch bias, 0.1 deg noise, yaw
drift); ``--truth-attitude`` uses the true attitude. With ``--no-hint`` the SLAM gets the
attitude only at initialisation (pure vision afterwards).

    python benchmarks/bench_slam.py [--seeds 3] [--truth-attitude] [--no-hint]
        [--no-refine] [--keyframe-translation-m 0.15] [--flights hover-descent-hold table-pass]
        [--n-features 600] [--n-levels 6] [--size 640x480] [--rate 30]
        [--track-width 320]

``--size`` / ``--rate``: the camera's resolution and frame rate (default: config.yaml's camera,
320x240 at 15 Hz); the flights keep their duration, so 30 Hz is twice the frames.
``--track-width``: track at the pyramid level no wider than this (``slam.track_width_px``;
"ms/fr" then includes the ``cv2.pyrDown``, "ORB ms" stays ORB on the full frames).
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from core.camera.model import CameraModel
from core.settings import SlamSettings
from core.vehicle_settings import CameraSettings
from gcs.slam.evaluation import ate_rmse, rpe_rmse
from gcs.slam.features import OrbExtractor
from gcs.slam.slam import MetricMonoSlam
from lab.slam.flights import Flight, hover_descent_hold, imu_attitude, render_flight, table_pass
from lab.slam.track_flight import track_flight

JPEG_QUALITY = 70
TARGET_ATE_PCT = 2.0
TARGET_Z_M = 0.01
TARGET_FPS = 60.0


def run_one(
    flight: Flight,
    seed: int,
    settings: SlamSettings,
    hint: bool,
    truth_attitude: bool,
    camera_settings: CameraSettings,
) -> dict[str, float]:
    frames = list(render_flight(flight, camera_settings, seed, JPEG_QUALITY))
    camera = CameraModel.from_settings(camera_settings)
    if truth_attitude:
        hints = flight.q_body_to_world
    else:
        hints = imu_attitude(flight, np.random.default_rng(seed + 1000))
    if not hint:
        hints = None
    run = track_flight(MetricMonoSlam(camera, settings), flight, frames, hints)
    ref = flight.pos_m - flight.pos_m[0] * [1.0, 1.0, 0.0]  # SLAM origin: floor below the start
    z_err = np.abs(run.pos_m[:, 2] - ref[:, 2])
    orb = OrbExtractor(
        settings.n_features, settings.n_levels, settings.scale_factor, settings.fast_threshold
    )
    start = time.perf_counter()
    for img in frames:
        orb.extract(img)
    orb_s = (time.perf_counter() - start) / len(frames)
    track_s = run.frame_s[1:]
    return {
        "ate_raw_m": ate_rmse(run.pos_m, ref, align=False),
        "ate_aligned_m": ate_rmse(run.pos_m, ref, align=True),
        "path_m": flight.path_length_m,
        "rpe_1s_m": rpe_rmse(
            flight.t_s, run.pos_m, run.q_body_to_world, ref, flight.q_body_to_world, 1.0
        ),
        "z_fault_max_m": float(z_err[flight.fault].max()) if flight.fault.any() else float("nan"),
        "z_rmse_m": float(np.sqrt(np.mean(z_err**2))),
        "tracked": float(run.ok.mean()),
        "relocalised": float(np.sum(run.state == "relocalised")),
        "frame_ms": 1e3 * float(track_s.mean()),
        "frame_p95_ms": 1e3 * float(np.percentile(track_s, 95)),
        "orb_ms": 1e3 * orb_s,
    }


def image_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` -> (width, height) [px]."""
    w, sep, h = text.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 16 or int(h) < 16:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, e.g. 640x480; got {text!r}")
    return int(w), int(h)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--no-hint", action="store_true", help="do not pass the IMU attitude")
    parser.add_argument(
        "--truth-attitude",
        action="store_true",
        help="initialise and hint with the true attitude instead of a biased, noisy IMU's",
    )
    parser.add_argument("--keyframe-translation-m", type=float, default=0.15)
    parser.add_argument("--tilt-prior-deg", type=float, default=None)
    parser.add_argument(
        "--refine",
        action=argparse.BooleanOptionalAction,
        default=SlamSettings().refine,
        help="local bundle adjustment after each keyframe (default: on, as config.yaml)",
    )
    parser.add_argument("--flights", nargs="+", default=["hover-descent-hold", "table-pass"])
    parser.add_argument("--n-features", type=int, default=None, help="ORB features per frame")
    parser.add_argument("--n-levels", type=int, default=None, help="ORB pyramid levels")
    parser.add_argument("--size", type=image_size, default=None, help="WIDTHxHEIGHT [px]")
    parser.add_argument("--rate", type=float, default=None, help="frame rate [Hz]")
    parser.add_argument(
        "--track-width",
        type=int,
        default=None,
        help="slam.track_width_px: track at the pyramid level no wider than this [px]",
    )
    args = parser.parse_args()
    camera = CameraSettings()
    if args.size is not None:
        camera = camera.model_copy(update={"width_px": args.size[0], "height_px": args.size[1]})
    if args.rate is not None:
        camera = camera.model_copy(update={"rate_hz": args.rate})
    cv2.setNumThreads(1)
    settings = SlamSettings(refine=args.refine, keyframe_translation_m=args.keyframe_translation_m)
    if args.n_features is not None:
        settings.n_features = args.n_features
    if args.track_width is not None:
        settings.track_width_px = args.track_width
    if args.n_levels is not None:
        settings.n_levels = args.n_levels
    if args.tilt_prior_deg is not None:
        settings.tilt_prior_deg = args.tilt_prior_deg
    makers = {"hover-descent-hold": hover_descent_hold, "table-pass": table_pass}
    header = (
        f"{'flight':<19}{'seed':>5}{'ATE raw':>9}{'ATE al.':>9}{'%path':>7}{'RPE 1s':>8}"
        f"{'z flt max':>10}{'z rmse':>8}{'tracked':>8}{'reloc':>6}{'ms/fr':>7}{'p95':>6}"
        f"{'fps':>6}{'ORB ms':>7}"
    )
    level = MetricMonoSlam(CameraModel.from_settings(camera), settings).level
    print(
        f"camera {camera.width_px}x{camera.height_px} at {camera.rate_hz:g} Hz, "
        f"tracked at pyramid level {level}"
    )
    print(header)
    print("-" * len(header))
    rows: list[dict[str, float]] = []
    for name in args.flights:
        make = makers[name]
        for seed in range(args.seeds):
            flight = make(np.random.default_rng(seed), rate_hz=camera.rate_hz)
            r = run_one(flight, seed, settings, not args.no_hint, args.truth_attitude, camera)
            rows.append(r)
            print(
                f"{name:<19}{seed:>5}{100 * r['ate_raw_m']:>7.2f}cm"
                f"{100 * r['ate_aligned_m']:>7.2f}cm"
                f"{100 * r['ate_raw_m'] / r['path_m']:>6.2f}%{100 * r['rpe_1s_m']:>6.2f}cm"
                f"{1000 * r['z_fault_max_m']:>8.1f}mm{1000 * r['z_rmse_m']:>6.1f}mm"
                f"{100 * r['tracked']:>7.1f}%{r['relocalised']:>6.0f}{r['frame_ms']:>7.2f}"
                f"{r['frame_p95_ms']:>6.1f}{1000 / r['frame_ms']:>6.0f}{r['orb_ms']:>7.2f}"
            )
    ate_pct = max(100 * r["ate_raw_m"] / r["path_m"] for r in rows)
    z_max = max(r["z_fault_max_m"] for r in rows)
    fps = min(1000 / r["frame_ms"] for r in rows)
    print("-" * len(header))
    print(
        f"worst ATE (raw) / path: {ate_pct:.2f} %   target <= {TARGET_ATE_PCT} %   "
        f"{'met' if ate_pct <= TARGET_ATE_PCT else 'NOT met'}"
    )
    print(
        f"worst |z error| in fault windows: {1000 * z_max:.1f} mm   "
        f"target < {1000 * TARGET_Z_M:.0f} mm   "
        f"{'met' if z_max < TARGET_Z_M else 'NOT met'}"
    )
    print(
        f"slowest mean rate: {fps:.0f} frames/s (ORB alone: "
        f"{1000 / max(r['orb_ms'] for r in rows):.0f})   target >= {TARGET_FPS:.0f}   "
        f"{'met' if fps >= TARGET_FPS else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
