"""Frame-to-setpoint latency of ``gcs fly``, with and without another process keeping a core busy.

Flies the bebop-hover mission (built-in SITL over loopback UDP, one controller, short hold)
``--repeats`` times quiet, then as many times while a spinning child process (pure Python
busy loop, same priority) holds one core; prints per condition the median and the 95th
percentile of the frame complete -> setpoint sent latency (pooled over the flights' per-frame
samples as their median of medians and largest p95), the median SLAM track call and whether
every flight landed. The machine's load average is printed with it: on a shared machine the
"quiet" row is not quiet, re-run there when it is.

Usage: python benchmarks/bench_latency.py [--repeats 2] [--controller inner_model] [--hold 10]
       [--speed 1] [--out runs/bench_latency] [--size 640x480 --rate 30 --track-width 320]

``--size`` / ``--rate``: the downward camera's resolution and frame rate (config.yaml: 320x240
at 15 Hz); ``--track-width``: ``slam.track_width_px`` (track at a pyramid level).
"""

from __future__ import annotations

import argparse
import asyncio
import math
import multiprocessing as mp
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from bench_slam import image_size

from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once


def _spin(stop_at_s: float) -> None:
    """Keep one core busy until the monotonic clock reaches ``stop_at_s``."""
    x = 0
    while time.monotonic() < stop_at_s:
        x += 1


def fly(settings: Any, controller: str, seed: int, out: Path) -> dict[str, Any]:
    return asyncio.run(fly_once(settings, FlyRequest(controller, seed), out))


def row(results: list[dict[str, Any]]) -> dict[str, float]:
    med = [r.get("median_latency_ms") for r in results]
    p95 = [r.get("p95_latency_ms") for r in results]
    track = [r.get("slam_track_median_ms") for r in results]

    def finite(v: list[Any]) -> np.ndarray:
        a = np.array([math.nan if x is None else float(x) for x in v])
        return a[np.isfinite(a)]

    m, p, tr = finite(med), finite(p95), finite(track)
    return {
        "latency_median_ms": float(np.median(m)) if m.size else math.nan,
        "latency_p95_ms": float(np.max(p)) if p.size else math.nan,
        "slam_track_ms": float(np.median(tr)) if tr.size else math.nan,
        "landed": sum(bool(r.get("landed")) for r in results),
        "flights": len(results),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--controller", default="inner_model")
    ap.add_argument("--hold", type=float, default=10.0, help="hold at 0.48 m [s]")
    ap.add_argument("--speed", type=float, default=1.0, help="SITL speed factor")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_latency"))
    ap.add_argument("--size", type=image_size, default=None, help="WIDTHxHEIGHT [px]")
    ap.add_argument("--rate", type=float, default=None, help="camera frame rate [Hz]")
    ap.add_argument("--track-width", type=int, default=None, help="slam.track_width_px")
    a = ap.parse_args()
    camera: dict[str, Any] = {}
    if a.size is not None:
        camera = {"camera.width_px": a.size[0], "camera.height_px": a.size[1]}
    if a.rate is not None:
        camera["camera.rate_hz"] = a.rate
    if a.track_width is not None:
        camera["slam.track_width_px"] = a.track_width
    settings = load_settings(
        overrides={
            "clock.speed_factor": a.speed,
            "scenario.duration_s": a.hold,
            "rerun.mode": "off",
            "link.heartbeat_timeout_s": 30.0,
            **camera,
        }
    )
    rows: dict[str, dict[str, float]] = {}
    for condition in ("quiet", "busy core"):
        load = os.getloadavg()[0]
        spinner = None
        if condition == "busy core":
            spinner = mp.get_context("spawn").Process(
                target=_spin, args=(time.monotonic() + 3600.0,), daemon=True
            )
            spinner.start()
        try:
            results = [
                fly(settings, a.controller, k, a.out / f"{condition.replace(' ', '_')}-{k}")
                for k in range(a.repeats)
            ]
        finally:
            if spinner is not None:
                spinner.terminate()
                spinner.join()
        rows[condition] = {**row(results), "load_1min": load}
    print(f"{'condition':10s} {'lat med ms':>10s} {'lat p95 ms':>10s} {'track ms':>8s} "
          f"{'landed':>6s} {'load':>5s}")  # fmt: skip
    for name, r in rows.items():
        print(
            f"{name:10s} {r['latency_median_ms']:10.1f} {r['latency_p95_ms']:10.1f} "
            f"{r['slam_track_ms']:8.1f} {r['landed']:>3d}/{r['flights']:<2d} {r['load_1min']:5.1f}"
        )
    print(
        "latency: frame complete -> setpoint sent (median of the flights' medians, largest "
        "p95); load: 1-min load average when the condition started; target median < 10 ms"
    )


if __name__ == "__main__":
    main()
