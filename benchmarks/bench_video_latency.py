"""Latency of the two camera paths of the built-in SITL: RTP H.264 on UDP vs the MAVLink image
protocol (JPEG in ENCAPSULATED_DATA), measured in the same run.

1. Transport (both paths at once, the same frames): the SITL renders each frame once and
   sends it both ways; the GCS records when each path delivers the decoded frame. The
   render time comes from the RTP stream's RTCP sender report (same host: one wall clock),
   frames are matched by exposure time (CAMERA_TRIGGER.time_usec = RTP timestamp / 90 kHz).
   Printed: render -> decoded frame, median and 95th percentile, per path.
2. Closed loop: ``gcs fly`` (bebop-hover, PD) once from each path: the MAVLink flight with
   the RTP stream on too (for the render times), the RTP flight without MAVLink images (as
   ``gcs fly --video udp://...`` runs it). Printed: render -> setpoint sent, per frame: on
   the RTP flight from each frame's measured latency, on the MAVLink flight from a passive
   RTP receiver's render times (matched by exposure time); and frame ready -> setpoint.

Needs the ``video`` extra (PyAV): pip install -e '.[video]'.

Usage: python benchmarks/bench_video_latency.py [--seconds 20] [--hold 10] [--speed 1]
       [--out runs/bench_video] [--json bench_video.json]
"""

from __future__ import annotations

import argparse
import asyncio
import importlib.util
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from core.settings import Settings, load_settings
from gcs.app.builtin_sitl import BuiltinSitl, free_udp_port
from gcs.app.fly import FlyRequest, fly_once, with_sitl_video
from gcs.frames.reassembler import FrameReassembler
from gcs.frames.rtp_source import RtpH264Source
from gcs.link import connect
from gcs.link.connection import IMAGE_MESSAGES


def _stats_ms(values_s: list[float]) -> dict[str, float]:
    v = np.asarray(values_s) * 1e3
    if not len(v):
        return {"n": 0, "median_ms": float("nan"), "p95_ms": float("nan")}
    return {"n": len(v), "median_ms": float(np.median(v)), "p95_ms": float(np.percentile(v, 95))}


class RenderTimes:
    """A passive receiver of the SITL's RTP stream: exposure time [us] -> render time
    [s, monotonic] from the sender reports, and when the decoded frame was ready."""

    def __init__(self, port: int) -> None:
        self.source = RtpH264Source(f"udp://127.0.0.1:{port}", grayscale=True)
        self.rendered: dict[int, float] = {}
        self.ready: dict[int, float] = {}
        self._timestamp = 0
        depacketize = self.source.depacketizer.feed

        def feed(data: bytes) -> Any:  # keep the RTP timestamp (= exposure, 90 kHz)
            au = depacketize(data)
            if au is not None:
                self._timestamp = au.rtp_timestamp
            return au

        self.source.depacketizer.feed = feed  # type: ignore[method-assign]

    async def run(self) -> None:
        async for frame in self.source.frames():
            now = time.monotonic()
            key = round(self._timestamp / 90_000 * 1e6)
            self.ready[key] = now
            if frame.latency_s is not None:
                self.rendered[key] = now - frame.latency_s


async def transport(settings: Settings, seconds: float, run_dir: Path) -> dict[str, Any]:
    """Part 1: render -> decoded frame on both paths, matched frames, vehicle on the ground."""
    port = free_udp_port()
    settings = with_sitl_video(settings, f"udp://:{port}", mavlink_images=True)
    sitl = await BuiltinSitl.start(settings, settings.seed, run_dir)
    link = settings.link.model_copy(update={"heartbeat_timeout_s": 30.0})
    vehicle = await connect(link, sitl.gcs_url)
    rtp = RenderTimes(port)
    mav_ready: dict[int, float] = {}
    reassembler = FrameReassembler()

    def on_image(msg: Any) -> None:
        frame = reassembler.feed(msg, time.monotonic())
        if frame is not None:
            mav_ready[round(frame.t_s * 1e6)] = time.monotonic()

    for name in IMAGE_MESSAGES:
        vehicle.raw.add_listener(name, on_image)
    task = asyncio.create_task(rtp.run())
    try:
        await asyncio.sleep(seconds)
    finally:
        task.cancel()
        await vehicle.close()
        await sitl.stop()
    both = sorted(set(rtp.rendered) & set(mav_ready))
    return {
        "frames_rtp": len(rtp.ready),
        "frames_mavlink": len(mav_ready),
        "matched": len(both),
        "rtp": _stats_ms([rtp.ready[k] - rtp.rendered[k] for k in both]),
        "mavlink": _stats_ms([mav_ready[k] - rtp.rendered[k] for k in both]),
        "mavlink_minus_rtp": _stats_ms([mav_ready[k] - rtp.ready[k] for k in both]),
        "rtp_counters": rtp.source.depacketizer.counters.as_dict(),
        "mavlink_counters": reassembler.counters.as_dict(),
    }


async def flight(settings: Settings, video: str, run_dir: Path) -> dict[str, Any]:
    """Part 2: one bebop-hover PD flight from ``video`` ("mavlink" or "rtp"); the SITL
    streams RTP either way, MAVLink images only on the MAVLink flight. Render -> setpoint per
    frame: on the RTP flight from the frame's own measured latency, on the MAVLink flight from
    a passive RTP receiver's render times (frames matched by exposure time, which MAVLink
    frames carry exactly)."""
    port = free_udp_port()
    settings = with_sitl_video(settings, f"udp://:{port}", mavlink_images=video == "mavlink")
    spec = f"udp://:{port}" if video == "rtp" else "mavlink"
    logs: list[Any] = []
    passive = None
    task = None
    if video == "mavlink":
        passive = RenderTimes(port)
        task = asyncio.create_task(passive.run())
    try:
        result = await fly_once(
            settings, FlyRequest("pd", settings.seed, video=spec), run_dir, logs.append
        )
    finally:
        if task is not None:
            task.cancel()
    if passive is not None and logs:
        log = logs[0]
        frame_t_s = log.timing.column("frame_t_s")
        sent_wall_s = log.timing.column("setpoint_wall_s")
        keyed = [(round(t * 1e6), w) for t, w in zip(frame_t_s, sent_wall_s, strict=True)]
        lat = [w - passive.rendered[k] for k, w in keyed if k in passive.rendered]
    elif logs:
        capture_ms = logs[0].timing.column("capture_latency_ms")
        lat = [ms / 1e3 for ms in capture_ms[np.isfinite(capture_ms)]]
    else:
        lat = []
    result["render_to_setpoint"] = _stats_ms(lat)
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="part 1 duration [s]")
    ap.add_argument("--hold", type=float, default=10.0, help="part 2 hold at 0.48 m [s]")
    ap.add_argument("--speed", type=float, default=1.0, help="SITL speed factor")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_video"))
    ap.add_argument("--json", type=Path, default=Path("bench_video.json"))
    args = ap.parse_args()
    if importlib.util.find_spec("av") is None:
        sys.exit("bench_video_latency needs the 'video' extra: pip install -e '.[video]'")
    settings = load_settings(
        overrides={
            "clock.speed_factor": args.speed,
            "scenario.duration_s": args.hold,
            "rerun.mode": "off",
            "link.heartbeat_timeout_s": 30.0,
        }
    )
    part1 = asyncio.run(transport(settings, args.seconds, args.out / "transport"))
    print(
        f"transport, {part1['matched']} frames on both paths "
        f"(RTP {part1['frames_rtp']}, MAVLink {part1['frames_mavlink']} decoded):"
    )
    for path in ("rtp", "mavlink", "mavlink_minus_rtp"):
        s = part1[path]
        print(
            f"  {path:18s} render -> frame  median {s['median_ms']:7.1f} ms, p95 {s['p95_ms']:7.1f}"
        )
    flights = {v: asyncio.run(flight(settings, v, args.out / v)) for v in ("mavlink", "rtp")}
    print("closed loop (bebop-hover, PD, one flight per path):")
    for v, f in flights.items():
        r = f["render_to_setpoint"]
        print(
            f"  {v:8s} render -> setpoint median {r['median_ms']:7.1f} ms, p95 "
            f"{r['p95_ms']:7.1f} ({r['n']} frames); frame -> setpoint median "
            f"{f.get('median_latency_ms', float('nan')):6.1f} ms; RMSE {f.get('rmse')}, "
            f"landed {f.get('landed')}, error {f.get('error')}"
        )
    ratio = (
        flights["mavlink"]["render_to_setpoint"]["median_ms"]
        / flights["rtp"]["render_to_setpoint"]["median_ms"]
    )
    print(f"  render -> setpoint median, MAVLink / RTP: {ratio:.2f}")
    result = {"transport": part1, "flights": flights}
    args.json.write_text(json.dumps(result, indent=2, default=str), encoding="utf-8")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
