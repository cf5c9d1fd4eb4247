"""Lock-step rate of ``sitl --ardupilot-json`` against real time, without the firmware.

A firmware stand-in (tests/support/firmware_standin.py) sends servo packets over loopback UDP and
waits for each reply, as ArduCopter does; the figure is frames answered per wall second and
its ratio to the frame rate (1200 Hz: SIM_RATE_HZ's default), with the camera + truth
companion link on and off. Above 1.0 the physics keeps up with real-time firmware.

Usage: python benchmarks/bench_json_physics.py [--seconds 5]
"""

from __future__ import annotations

import socket
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bridge_rate import frames_per_wall_s, main, serving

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
    with serving(server):
        fw = FirmwareStandIn(server.address, RATE_HZ)
        fps = frames_per_wall_s(lambda: fw.frame([HOVERISH_PWM] * 4), int(seconds * RATE_HZ))
    fw.close()
    sink.close()
    return fps


if __name__ == "__main__":
    main(__doc__ or "", frames_per_s, RATE_HZ)
