"""Camera renderer and image-stream cost: ms per frame, JPEG size and packets per frame.

Also the ORB keypoints (cv2.ORB_create(600), default FAST threshold) found in the decoded
JPEG at each height, a quick check that the texture serves the SLAM from low to high.

Run: python benchmarks/bench_render.py [--threads 1] [--px-per-m 200]

Figures are on one OpenCV thread by default (the SITL's share of a core). The baseline is
a bare cv2.warpPerspective of the floor texture measured in the same run; each case prints
its ratio to it. Settings are the defaults of core/vehicle_settings.py (= config.yaml) unless
overridden on the command line.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import cv2
import numpy as np

from core.camera.image_protocol import PAYLOAD_BYTES, frame_messages, jpeg_encode
from core.vehicle_settings import BoxSettings, CameraSettings, WorldSettings
from sitl.camera.renderer import Renderer

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
TABLE = BoxSettings(x_min_m=0.2, x_max_m=1.0, y_min_m=-0.5, y_max_m=0.5, height_m=0.7)


def timed(fn: Callable[[int], object], n: int) -> np.ndarray:
    """Seconds per call of fn(i) for i in range(n), after 10 warm-up calls."""
    for i in range(10):
        fn(i)
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        out[i] = time.perf_counter() - t0
    return out


def pose(i: int, z_m: float) -> np.ndarray:
    """A slow forward/lateral wander at height z_m so each frame differs."""
    return np.array([0.002 * (i % 200), 0.1 * math.sin(0.05 * i), z_m])


def line(name: str, s: np.ndarray, base_ms: float) -> None:
    med, p95 = 1e3 * np.median(s), 1e3 * np.percentile(s, 95)
    print(f"{name:<34} {med:7.3f} {p95:7.3f} {1.0 / np.median(s):9.0f} {med / base_ms:7.1f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1, help="OpenCV threads (default 1)")
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--px-per-m", type=float, default=None, help="floor texture resolution")
    ap.add_argument("--quality", type=int, default=None, help="JPEG quality")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    cv2.setNumThreads(args.threads)

    cam = CameraSettings()
    if args.quality is not None:
        cam.jpeg_quality = args.quality
    world = WorldSettings()
    if args.px_per_m is not None:
        world.texture_px_per_m = args.px_per_m
    n = args.frames
    print(
        f"camera {cam.width_px}x{cam.height_px}, hfov {cam.hfov_deg} deg, "
        f"pitch {cam.pitch_deg} deg, "
        f"noise_std {cam.noise_std}, JPEG q{cam.jpeg_quality}; floor {world.texture_size_m} m "
        f"at {world.texture_px_per_m} px/m; OpenCV threads {args.threads}; {n} frames"
    )

    t0 = time.perf_counter()
    floor_only = Renderer(cam, world, args.seed)
    t_init = time.perf_counter() - t0
    with_table = Renderer(cam, world.model_copy(update={"boxes": [TABLE]}), args.seed)
    blur_cam = cam.model_copy(update={"motion_blur": True})
    blurred = Renderer(blur_cam, world.model_copy(update={"boxes": [TABLE]}), args.seed)
    bgr = Renderer(cam.model_copy(update={"color": "bgr"}), world, args.seed)
    print(f"texture generation (renderer construction): {t_init:.2f} s")

    floor = floor_only.floor
    extr = floor_only.cam.world_to_camera(pose(0, 1.0), LEVEL)
    h_floor = floor_only.cam.k @ np.column_stack([extr.r_cw[:, 0], extr.r_cw[:, 1], extr.t_cw])
    h_base = h_floor @ floor.texel_to_plane(0)
    size = (cam.width_px, cam.height_px)
    base = timed(lambda i: cv2.warpPerspective(floor.levels[0], h_base, size), n)
    base_ms = 1e3 * np.median(base)

    vel = np.array([0.5, 0.2, 0.0])
    print(f"\n{'render case':<34} {'med ms':>7} {'p95 ms':>7} {'frames/s':>9} {'vs base':>8}")
    line("baseline: bare warpPerspective", base, base_ms)
    line("floor, 1.0 m", timed(lambda i: floor_only.render(pose(i, 1.0), LEVEL), n), base_ms)
    line(
        "floor + table in view, 1.2 m",
        timed(lambda i: with_table.render(pose(i, 1.2), LEVEL), n),
        base_ms,
    )
    line(
        "floor + table + motion blur, 1.2 m",
        timed(lambda i: blurred.render(pose(i, 1.2), LEVEL, vel), n),
        base_ms,
    )
    line("floor, BGR, 1.0 m", timed(lambda i: bgr.render(pose(i, 1.0), LEVEL), n), base_ms)

    print(
        f"\n{'JPEG q' + str(cam.jpeg_quality):<22} {'enc ms':>7} {'KB med':>7} {'KB max':>7} "
        f"{'packets':>8} {'msgs ms':>8} {'ORB kp':>7}"
    )
    orb = cv2.ORB_create(nfeatures=600)
    for z in (0.3, 0.48, 1.0, 2.0, 3.0):
        frames = [floor_only.render(pose(i * 10, z), LEVEL) for i in range(30)]
        enc = timed(lambda i, fr=frames: jpeg_encode(fr[i % len(fr)], cam.jpeg_quality), 100)
        sizes = np.array([len(jpeg_encode(f, cam.jpeg_quality)) for f in frames])
        jpeg = jpeg_encode(frames[0], cam.jpeg_quality)
        msgs = timed(lambda i, j=jpeg: frame_messages(j, 320, 240, 70, 0.1 * i, i), 100)
        packets = math.ceil(np.max(sizes) / PAYLOAD_BYTES)
        decoded = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_UNCHANGED)
        keypoints = len(orb.detect(decoded, None))
        print(
            f"{'floor at ' + format(z, '.2f') + ' m':<22} {1e3 * np.median(enc):7.3f} "
            f"{np.median(sizes) / 1024:7.1f} {np.max(sizes) / 1024:7.1f} {packets:8d} "
            f"{1e3 * np.median(msgs):8.3f} {keypoints:7d}"
        )
    # MAVLink 2: 10 header + 2 CRC bytes per message; trigger and handshake ~50 bytes
    wire_s = (packets * (PAYLOAD_BYTES + 12) + 50) * cam.rate_hz
    print(
        f"\nlink budget at {cam.rate_hz:g} Hz, worst case above: {wire_s / 1024:.0f} KB/s "
        f"({wire_s * 8 / 1e6:.2f} Mbit/s), {(packets + 2) * cam.rate_hz:.0f} messages/s"
    )


if __name__ == "__main__":
    main()
