"""``sitl``: run the simulated quadrotor as a MAVLink vehicle.

Examples::

    sitl                                   # PX4 personality, UDP to 14540 and 14550
    sitl --personality ardupilot --url tcpin://0.0.0.0:5760
    sitl --speed 5 --seed 3 --url udpout://127.0.0.1:14600
    sitl --ardupilot-json --seed 1 --camera-url udpout://127.0.0.1:14561   # physics of real
                                           # ArduCopter SITL (arducopter --model JSON:127.0.0.1)
    sitl --px4-sim --seed 1 --speed 3      # physics of real PX4 SITL (simulator_mavlink, TCP 4560)
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from core.mavlink.frames import GeoPoint
from core.mavlink.urls import LinkUrlError
from core.settings import ConfigError, load_settings

if TYPE_CHECKING:
    from sitl.firmware.launch import Firmware, FirmwareProcess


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
        "udpbcast://HOST:PORT, tcpin://HOST:PORT, tcpout://HOST:PORT, serial:///dev/ttyX:BAUD "
        "(or /dev/ttyX,BAUD)",
    )
    p.add_argument("--speed", type=float, metavar="X", help="real-time speed factor")
    p.add_argument("--lockstep", action="store_true", help="no pacing: run as fast as possible")
    p.add_argument("--seed", type=int, metavar="N")
    p.add_argument("--sysid", type=int, metavar="N", help="MAVLink system id (1..254)")
    p.add_argument("--compid", type=int, metavar="N", help="MAVLink component id (1..254)")
    p.add_argument("--no-camera", action="store_true", help="do not render or stream images")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S simulated seconds")
    j = p.add_argument_group(
        "ArduPilot JSON physics (the firmware is the autopilot: arducopter --model JSON)"
    )
    j.add_argument(
        "--ardupilot-json", action="store_true", help="serve ArduPilot's JSON physics interface"
    )
    j.add_argument(
        "--json-port", type=int, default=9002, metavar="PORT", help="servo packets in (UDP)"
    )
    j.add_argument(
        "--camera-url",
        default="udpout://127.0.0.1:14561",
        metavar="URL",
        help="camera component 100 link: images, SIM_STATE, ALT_DELTA (as --url; none = off)",
    )
    j.add_argument("--home", metavar="LAT,LON,ALT[,HDG]", help="the firmware's --home")
    j.add_argument(
        "--fault-target",
        choices=["rangefinder", "baro"],
        help="where the altimeter fault goes: the rangefinder, or the barometer (ArduPilot: "
        "SIM_BARO_GLITCH via --baro-url; PX4: HIL_SENSOR pressure). Default: ArduPilot "
        "rangefinder, PX4 baro",
    )
    j.add_argument("--baro-url", default="tcpout://127.0.0.1:5762", metavar="URL")
    x = p.add_argument_group(
        "PX4 simulator (the firmware is the autopilot: px4 with simulator_mavlink; also takes "
        "--camera-url, --home, --fault-target and --speed: 0 = as fast as PX4 answers)"
    )
    x.add_argument("--px4-sim", action="store_true", help="serve PX4's simulator interface")
    x.add_argument(
        "--px4-port", type=int, default=4560, metavar="PORT", help="TCP port (4560 + instance)"
    )
    x.add_argument(
        "--mag",
        metavar="DECL,INCL,GAUSS",
        help="earth field at --home (default: PX4's WMM table at the embedded home)",
    )
    x.add_argument(
        "--thr-mdl-fac", type=float, default=0.0, metavar="F", help="PX4 THR_MDL_FAC of the motors"
    )
    f = p.add_argument_group(
        "firmware child (with --ardupilot-json or --px4-sim: start the real firmware too, and "
        "stop it on exit)"
    )
    f.add_argument(
        "--start-firmware",
        action="store_true",
        help="start the firmware (binary from GEBRIDGE_ARDUCOPTER / GEBRIDGE_PX4)",
    )
    f.add_argument("--firmware-binary", metavar="PATH", help="instead of the environment")
    f.add_argument(
        "--firmware-param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="parameter over sitl/data's file (repeatable)",
    )
    f.add_argument(
        "--run-dir", default="runs/firmware", metavar="DIR", help="firmware scratch and log"
    )
    p.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    return p


def overrides_from(args: argparse.Namespace) -> dict[str, Any]:
    """Dotted settings overrides for the given command-line flags."""
    out: dict[str, Any] = {}
    pairs = {
        "autopilot.personality": args.personality,
        "autopilot.urls": args.url,
        "clock.speed_factor": None if args.px4_sim else args.speed,  # PX4: the server paces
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
    if args.ardupilot_json and args.px4_sim:
        print("sitl: --ardupilot-json and --px4-sim exclude each other", file=sys.stderr)
        return 2
    if args.ardupilot_json:
        return run_ardupilot_json(settings, args)
    if args.px4_sim:
        return run_px4_sim(settings, args)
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
            "SITL stopped at t=%.1f s: physics %.0f Hz, cpu %.0f%%, %s, %s",
            app.now_s(),
            app.stats.physics_rate_hz(),
            100.0 * app.stats.cpu_fraction(),
            app.pacing_summary(),
            app.endpoint.counters.summary(),
        )
        app.close()
    return 0


def run_ardupilot_json(settings: Any, args: argparse.Namespace) -> int:
    """``sitl --ardupilot-json``: the physics of a real ArduPilot SITL firmware."""
    from sitl.ardupilot_json.app import build_server
    from sitl.firmware.home import home_of, parse_home

    try:
        home = parse_home(args.home) if args.home else home_of(settings)
        server = build_server(
            settings,
            settings.seed,
            ("127.0.0.1", args.json_port),
            None if args.camera_url == "none" else args.camera_url,
            home,
            args.fault_target or "rangefinder",
            args.baro_url,
        )
    except (ValueError, OSError) as err:
        print(f"sitl: {err}", file=sys.stderr)
        return 2
    host, port = server.address
    ready = (
        f"JSON physics ready on udp {host}:{port}, seed {settings.seed}, fault on "
        f"{args.fault_target or 'rangefinder'}, companion: {_companion(server)}"
    )
    return _serve_firmware_physics(
        server, "JSON physics", server.sequencer, ready, "arducopter", args, home, args.speed or 1.0
    )


def run_px4_sim(settings: Any, args: argparse.Namespace) -> int:
    """``sitl --px4-sim``: the physics of a real PX4 SITL firmware (simulator_mavlink)."""
    from sitl.firmware.home import home_of, parse_home
    from sitl.firmware.physics import FaultTarget
    from sitl.px4_sim.app import build_server
    from sitl.px4_sim.magnetic import DEFAULT_HOME_FIELD, parse_field

    target: FaultTarget = args.fault_target or "baro"
    try:
        home = parse_home(args.home) if args.home else home_of(settings)
        server = build_server(
            settings,
            settings.seed,
            ("127.0.0.1", args.px4_port),
            None if args.camera_url == "none" else args.camera_url,
            home,
            target,
            1.0 if args.speed is None else args.speed,
            parse_field(args.mag) if args.mag else DEFAULT_HOME_FIELD,
            args.thr_mdl_fac,
        )
    except (ValueError, OSError) as err:
        print(f"sitl: {err}", file=sys.stderr)
        return 2
    host, port = server.address
    ready = (
        f"PX4 simulator ready on tcp {host}:{port}, seed {settings.seed}, speed {server.speed:g}, "
        f"fault on {target}, companion: {_companion(server)}"
    )
    return _serve_firmware_physics(
        server, "PX4 simulator", server.stepper, ready, "px4", args, home
    )


def _companion(server: Any) -> str:
    return server.companion.describe() if server.companion is not None else "none"


def _serve_firmware_physics(
    server: Any,
    label: str,
    stepping: Any,
    ready: str,
    firmware_kind: Firmware,
    args: argparse.Namespace,
    home: GeoPoint,
    speedup: float = 1.0,
) -> int:
    """Run a firmware's physics ``server`` (its frames stepped by ``stepping``, which holds the
    ``stats`` and the ``physics``) until the firmware, a signal or ``--duration`` ends it, with
    the firmware child of ``--start-firmware``; log how it ran and the hover thrust."""
    log = logging.getLogger("sitl")
    signal.signal(signal.SIGTERM, lambda *_: server.stop())
    signal.signal(signal.SIGINT, lambda *_: server.stop())
    firmware = _start_firmware(firmware_kind, args, home, server.stop, speedup)
    if firmware is False:
        server.close()
        return 2
    log.info(ready)
    try:
        server.run(args.duration)
    finally:
        r = server.overall_rate()
        log.info(
            "%s stopped at t=%.1f s: %s, %.0f frames/s (%.3fx real time)",
            label,
            server.now_s(),
            stepping.stats.summary(),
            r.frames_per_s,
            r.realtime_factor,
        )
        physics = stepping.physics
        if physics.vehicle is not None:
            cmd, effective, n = physics.hover_thrust
            log.info(
                "hover thrust: command %.4f of max, x GE %.4f (weight %.4f), %d frames",
                cmd,
                effective,
                physics.hover_throttle,
                n,
            )
        server.close()
        if firmware is not None:
            firmware.stop()
    return 0


def _start_firmware(
    firmware: Firmware,
    args: argparse.Namespace,
    home: GeoPoint,
    stop_server: Callable[[], None],
    speedup: float = 1.0,
) -> FirmwareProcess | Literal[False] | None:
    """The firmware child with ``--start-firmware`` (None without it; False after printing why
    it cannot start). Its exit stops the server."""
    from sitl.firmware.launch import (
        FirmwareNotFound,
        FirmwareProcess,
        firmware_binary,
        parse_overrides,
        watch,
    )

    if not args.start_firmware:
        return None
    try:
        binary = firmware_binary(firmware, args.firmware_binary)
        overrides = parse_overrides(args.firmware_param)
        process = FirmwareProcess(firmware, binary, Path(args.run_dir), home, overrides, speedup)
    except (FirmwareNotFound, ValueError, OSError) as err:
        print(f"sitl: {err}", file=sys.stderr)
        return False
    watch(process, stop_server, logging.getLogger("sitl"))
    return process
