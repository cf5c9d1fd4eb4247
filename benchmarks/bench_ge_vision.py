"""Per-frame cost of the vision GE detection (thesis 5.3.3 left the computational load open):
dense Farneback flow at 100x100, the numpy 2-conv-32 CNN, and the sparse-flow FoE fit, against
the SITL renderer's own frame time measured in the same run (baseline) and the 50 ms period
of the 20 Hz camera. One thread, frames of a real table pass.
Usage: python benchmarks/bench_ge_vision.py [frames]
"""

from __future__ import annotations

import sys
import time

import cv2

from gcs.ge_vision.model import GeNet
from lab.ge_vision.dataset import ge_flight
from lab.ge_vision.evaluate import time_per_frame
from lab.ge_vision.flight import flight_settings, fly
from sitl.camera.renderer import Renderer


def main(n: int) -> None:
    cv2.setNumThreads(1)
    spec = ge_flight(0.3, 0.2, seed=1, split="test")
    settings = flight_settings(spec.table)
    frames = list(fly(settings, spec.start_m, spec.plan, spec.seed))[:n]
    renderer = Renderer(settings.camera, settings.world, 0)
    t0 = time.perf_counter()
    for f in frames:
        renderer.render((f.x_m, 0.0, f.z_m), (1.0, 0.0, 0.0, 0.0))
    render_ms = 1e3 * (time.perf_counter() - t0) / len(frames)
    timing = time_per_frame([f.image for f in frames], [f.camera_image for f in frames],
                            GeNet.load())  # fmt: skip
    total = timing.flow_ms + timing.cnn_ms
    print(f"frames: {len(frames)} (160x120 rendered, 100x100 for the CNN)")
    print(f"baseline render 160x120:   {render_ms:7.2f} ms/frame")
    print(
        f"Farneback flow 100x100:    {timing.flow_ms:7.2f} ms/frame "
        f"({timing.flow_ms / render_ms:.2f} x render)"
    )
    print(
        f"CNN 2-conv-32 (numpy):     {timing.cnn_ms:7.2f} ms/frame "
        f"({timing.cnn_ms / render_ms:.2f} x render)"
    )
    print(
        f"flow + CNN:                {total:7.2f} ms/frame "
        f"({100 * total / 50.0:.0f} % of the 50 ms camera period)"
    )
    print(f"FoE (GFTT + LK + RANSAC):  {timing.foe_ms:7.2f} ms/frame "
          f"({timing.foe_ms / render_ms:.2f} x render)")  # fmt: skip


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
