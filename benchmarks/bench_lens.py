"""SLAM altitude error of ``gcs fly`` when the built-in SITL's camera has a distorted lens.

Three bebop-hover PD flights on one seed: the ideal pinhole (reference); the distorted lens
(barrel k1 = -0.28, fx != fy, principal point off centre) with the SLAM given its calibration;
the same lens with the SLAM assuming the nominal pinhole (``slam.camera_file: pinhole``, an
uncalibrated real camera). Printed: SLAM altitude RMSE against the truth (``slam_z_rmse``),
ATE, altitude-hold RMSE, and the differences to the reference.

Usage: python benchmarks/bench_lens.py [--seed 1] [--hold 15] [--speed 1] [--out runs/bench_lens]
"""

from __future__ import annotations

import argparse
import asyncio
import json
from pathlib import Path

from core.camera.calibration import EXAMPLE_LENS_FILE
from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once

CASES = {  # name -> (lens the SITL renders through, the SLAM's camera_file)
    "pinhole": (False, None),
    "lens, calibrated": (True, None),
    "lens, uncalibrated": (True, "pinhole"),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--hold", type=float, default=15.0)
    ap.add_argument("--speed", type=float, default=1.0, help="SITL speed factor")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_lens"))
    ap.add_argument("--json", type=Path, default=Path("bench_lens.json"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    results = {}
    for name, (distorted, slam_camera) in CASES.items():
        settings = load_settings(
            overrides={
                "scenario.duration_s": args.hold,
                "clock.speed_factor": args.speed,
                "rerun.mode": "off",
                "link.heartbeat_timeout_s": 30.0,
                "camera.calibration_file": str(EXAMPLE_LENS_FILE) if distorted else None,
                "slam.camera_file": slam_camera,
            }
        )
        run_dir = args.out / name.replace(", ", "-")
        results[name] = asyncio.run(fly_once(settings, FlyRequest("pd", args.seed), run_dir))
    ref = results["pinhole"]["slam_z_rmse"]
    print(f"{'case':20s} {'SLAM z RMSE':>12s} {'vs pinhole':>11s} {'ATE':>8s} {'hold RMSE':>10s}")
    for name, r in results.items():
        z = r.get("slam_z_rmse") or float("nan")
        print(
            f"{name:20s} {1e3 * z:9.1f} mm {1e3 * (z - ref):+8.1f} mm "
            f"{1e3 * (r.get('slam_ate') or float('nan')):5.1f} mm "
            f"{1e3 * (r.get('rmse') or float('nan')):7.1f} mm  error {r.get('error')}"
        )
    args.json.write_text(json.dumps(results, indent=2, default=str), encoding="utf-8")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
