"""Lock-step rate of ``sitl --px4-sim`` against real time, without the firmware.

A PX4 stand-in (tests/support/px4_standin.py) answers every frame's sensors with actuator
controls over loopback TCP, as PX4 does; the figure is frames answered per wall second and its
ratio to the frame rate (250 Hz, 4 physics steps of 1 ms each), with the camera + truth companion
link on and off. It bounds the speed factor a PX4 flight can reach (PX4 itself needs CPU too).

Usage: python benchmarks/bench_px4_sim.py [--seconds 5]
"""

from __future__ import annotations

import socket
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bridge_rate import frames_per_wall_s, main, serving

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
    with serving(server):
        px4 = Px4StandIn(server.address)
        px4.frame()
        fps = frames_per_wall_s(lambda: px4.step([HOVERISH] * 4), int(seconds * FRAME_RATE_HZ))
    px4.close()
    sink.close()
    return fps


if __name__ == "__main__":
    main(__doc__ or "", frames_per_s, FRAME_RATE_HZ)
