"""Lock-step rate of ``sitl --ardupilot-json`` against real time, without the firmware.

A firmware stand-in (tests/support/firmware_standin.py) sends servo packets over loopback UDP and
waits for each reply, as ArduCopter does; the figure is frames answered per wall second and
its ratio to the frame rate (1200 Hz: SIM_RATE_HZ's default), with the camera + truth
companion link on and off. Above 1.0 the physics keeps up with real-time firmware.

Usage: python benchmarks/bench_json_physics.py [--seconds 5]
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
from sitl.ardupilot_json.app import build_server
from sitl.firmware.home import home_of
from tests.support.firmware_standin import FirmwareStandIn

RATE_HZ = 1200
HOVERISH_PWM = 1600


def frames_per_s(seconds: float, camera: bool) -> float:
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    settings = load_settings(overrides={"camera.enabled": camera})
    url = f"udpout://127.0.0.1:{sink.getsockname()[1]}"
    server = build_server(settings, 1, ("127.0.0.1", 0), url, home_of(settings))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    fw = FirmwareStandIn(server.address, RATE_HZ)
    n = int(seconds * RATE_HZ)
    t0 = time.perf_counter()
    for _ in range(n):
        fw.frame([HOVERISH_PWM] * 4)
    wall = time.perf_counter() - t0
    server.stop()
    thread.join()
    server.close()
    fw.close()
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
            f"{fps / RATE_HZ:.2f}x real time at {RATE_HZ} Hz"
        )


if __name__ == "__main__":
    main()
