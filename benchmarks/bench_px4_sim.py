"""Lock-step rate of ``sitl --px4-sim`` against real time, without the firmware.

A PX4 stand-in (tests/support/px4_standin.py) answers every frame's sensors with actuator
controls over loopback TCP, as PX4 does; the figure is frames answered per wall second and its
ratio to the frame rate (250 Hz, 4 physics steps of 1 ms each), with the camera + truth companion
link on and off. It bounds the speed factor a PX4 flight can reach (PX4 itself needs CPU too).

Usage: python benchmarks/bench_px4_sim.py [--seconds 5]
"""

from __future__ import annotations

import argparse
import socket
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.settings import load_settings
from sitl.firmware.home import home_of
from sitl.px4_sim.app import build_server
from sitl.px4_sim.lockstep import FRAME_RATE_HZ
from tests.support.px4_standin import Px4StandIn

HOVERISH = 0.45


def frames_per_s(seconds: float, camera: bool) -> float:
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    settings = load_settings(overrides={"camera.enabled": camera})
    url = f"udpout://127.0.0.1:{sink.getsockname()[1]}"
    server = build_server(settings, 1, ("127.0.0.1", 0), url, home_of(settings), speed=0.0)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    px4 = Px4StandIn(server.address)
    px4.frame()
    n = int(seconds * FRAME_RATE_HZ)
    t0 = time.perf_counter()
    for _ in range(n):
        px4.step([HOVERISH] * 4)
    wall = time.perf_counter() - t0
    server.stop()
    thread.join()
    server.close()
    px4.close()
    sink.close()
    return n / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per case")
    args = ap.parse_args()
    for camera in (False, True):
        fps = frames_per_s(args.seconds, camera)
        print(
            f"companion camera {'on ' if camera else 'off'}: {fps:7.0f} frames/s = "
            f"{fps / FRAME_RATE_HZ:.2f}x real time at {FRAME_RATE_HZ} Hz"
        )


if __name__ == "__main__":
    main()
