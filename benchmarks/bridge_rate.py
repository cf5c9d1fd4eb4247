"""What the firmware-bridge rate benchmarks share (``bench_json_physics``, ``bench_px4_sim``):
the physics server on a thread, the stand-in's frames timed, the camera on/off table."""

from __future__ import annotations

import argparse
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def serving(server: Any) -> Iterator[None]:
    """``server.run`` on a thread for the block; stopped, joined and closed after it."""
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        yield
    finally:
        server.stop()
        thread.join()
        server.close()


def frames_per_wall_s(step: Callable[[], None], n: int) -> float:
    """``n`` calls of ``step`` (one frame answered each) per wall second."""
    t0 = time.perf_counter()
    for _ in range(n):
        step()
    return n / (time.perf_counter() - t0)


def main(doc: str, frames_per_s: Callable[[float, bool], float], rate_hz: float) -> None:
    """The benchmark's command line: frames/s and the real-time factor, companion camera off
    and on."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per case")
    args = ap.parse_args()
    for camera in (False, True):
        fps = frames_per_s(args.seconds, camera)
        print(
            f"companion camera {'on ' if camera else 'off'}: {fps:7.0f} frames/s = "
            f"{fps / rate_hz:.2f}x real time at {rate_hz} Hz"
        )
