"""``sitl``: run the simulated quadrotor as a MAVLink vehicle.

Examples::

    sitl                                   # PX4 personality, UDP to 14540 and 14550
    sitl --personality ardupilot --url tcpin://0.0.0.0:5760
    sitl --speed 5 --seed 3 --url udpout://127.0.0.1:14600
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from typing import Any

from core.mavlink.urls import LinkUrlError
from core.settings import ConfigError, load_settings


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sitl", description="Simulated quadrotor speaking MAVLink like PX4 or ArduPilot."
    )
    p.add_argument("--config", metavar="FILE", help="configuration file (default: embedded)")
    p.add_argument("--personality", choices=["px4", "ardupilot"])
    p.add_argument(
        "--url",
        action="append",
        metavar="URL",
        help="link (repeatable; replaces autopilot.urls): udpout://HOST:PORT, udpin://HOST:PORT, "
        "tcpin://HOST:PORT, tcpout://HOST:PORT, serial:///dev/ttyX:BAUD",
    )
    p.add_argument("--speed", type=float, metavar="X", help="real-time speed factor")
    p.add_argument("--lockstep", action="store_true", help="no pacing: run as fast as possible")
    p.add_argument("--seed", type=int, metavar="N")
    p.add_argument("--sysid", type=int, metavar="N", help="MAVLink system id (1..254)")
    p.add_argument("--compid", type=int, metavar="N", help="MAVLink component id (1..254)")
    p.add_argument("--no-camera", action="store_true", help="do not render or stream images")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S simulated seconds")
    p.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    return p


def overrides_from(args: argparse.Namespace) -> dict[str, Any]:
    """Dotted settings overrides for the given command-line flags."""
    out: dict[str, Any] = {}
    pairs = {
        "autopilot.personality": args.personality,
        "autopilot.urls": args.url,
        "clock.speed_factor": args.speed,
        "seed": args.seed,
        "autopilot.system_id": args.sysid,
        "autopilot.component_id": args.compid,
    }
    out.update({k: v for k, v in pairs.items() if v is not None})
    if args.lockstep:
        out["clock.mode"] = "lockstep"
    if args.no_camera:
        out["camera.enabled"] = False
    return out


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=args.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
    log = logging.getLogger("sitl")
    try:
        settings = load_settings(args.config, overrides_from(args))
    except ConfigError as err:
        print(f"sitl: {err}", file=sys.stderr)
        return 2
    from sitl.app import SitlApp  # after validation: importing the simulator takes a while

    try:
        app = SitlApp(settings)
    except (LinkUrlError, OSError) as err:
        print(f"sitl: cannot open link: {err}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, lambda *_: app.stop())
    signal.signal(signal.SIGINT, lambda *_: app.stop())
    ap = settings.autopilot
    log.info(
        "SITL ready: %s sysid %d compid %d, clock %s x%g, links: %s",
        ap.personality,
        ap.system_id,
        ap.component_id,
        settings.clock.mode,
        settings.clock.speed_factor,
        "; ".join(app.endpoint.describe()),
    )
    try:
        app.run(args.duration)
    finally:
        log.info(
            "SITL stopped at t=%.1f s: physics %.0f Hz, cpu %.0f%%, %s",
            app.now_s(),
            app.stats.physics_rate_hz(),
            100.0 * app.stats.cpu_fraction(),
            app.endpoint.counters.summary(),
        )
        app.close()
    return 0
