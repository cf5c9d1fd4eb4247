"""Conformance probe: what PX4 (real firmware on the project's physics, or the built-in PX4
personality) does with a ground station's requests, measured with plain pymavlink on the
offboard/API link (UDP 14540), plus one mission: OFFBOARD refused without setpoints, arm,
OFFBOARD velocity climb, setpoints stop (COM_OF_LOSS_T failsafe: what PX4 does next, when),
landed and disarmed. Prints one JSON object; docs/px4-firmware.md's conformance table comes
from a run of each:

    python tests/e2e/px4_conformance_probe.py --vehicle builtin --json builtin.json
    GEBRIDGE_PX4=.../px4 python tests/e2e/px4_conformance_probe.py --vehicle px4 --json px4.json

Both run inside a loopback-only network namespace (the script re-executes itself under
``unshare -n``) at real time; times are vehicle seconds (``time_boot_ms``)."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink import mavutil

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from tests.support.sitl_process import end_process  # noqa: E402

ENV_INSIDE = "GEBRIDGE_NETNS"
OFFBOARD_MAIN = 6
VELOCITY_ONLY = 0x0DC7
mav = mavutil.mavlink


def start_vehicle(kind: str, scratch: Path) -> subprocess.Popen[bytes]:
    log = (scratch / "vehicle.log").open("wb")
    if kind == "px4":
        cmd = [sys.executable, "-m", "sitl", "--px4-sim", "--start-firmware", "--seed", "1",
               "--camera-url", "none", "--run-dir", str(scratch)]  # fmt: skip
    else:
        cmd = [sys.executable, "-m", "sitl", "--personality", "px4", "--no-camera", "--seed",
               "1", "--url", "udpout://127.0.0.1:14540"]  # fmt: skip
    return subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)


def mode_of(hb: Any) -> str:
    main, sub = (hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF
    return f"{main}/{sub}"


class Link:
    """pymavlink on 14540: records every message, keeps the latest of each type, and streams
    a velocity setpoint every 50 ms of vehicle time while ``vz`` is not None."""

    def __init__(self) -> None:
        self.conn = mavutil.mavlink_connection(
            "udpin:0.0.0.0:14540", source_system=246, source_component=190
        )
        self.last: dict[str, Any] = {}
        self.counts: Counter[str] = Counter()
        self.texts: list[tuple[float, str]] = []
        self.acks: list[Any] = []
        self.modes: list[tuple[float, str]] = []
        self.boot_s = 0.0
        self.vz: float | None = None
        self._next_sp = 0.0

    def pump(self, timeout_s: float = 0.05) -> None:
        m = self.conn.recv_match(blocking=True, timeout=timeout_s)
        while m is not None:
            kind = m.get_type()
            self.counts[kind] += 1
            self.last[kind] = m
            if hasattr(m, "time_boot_ms"):
                self.boot_s = max(self.boot_s, m.time_boot_ms / 1000.0)
            if kind == "STATUSTEXT":
                self.texts.append((round(self.boot_s, 2), m.text))
            elif kind == "COMMAND_ACK":
                self.acks.append(m)
            elif kind == "HEARTBEAT" and m.get_srcComponent() == 1:
                mode = mode_of(m)
                if not self.modes or self.modes[-1][1] != mode:
                    self.modes.append((round(self.boot_s, 2), mode))
            m = self.conn.recv_match(blocking=False)
        if self.vz is not None and self.boot_s >= self._next_sp:
            self._next_sp = self.boot_s + 0.05
            self.conn.mav.set_position_target_local_ned_send(
                int(self.boot_s * 1000), 1, 1, mav.MAV_FRAME_LOCAL_NED, VELOCITY_ONLY,
                0, 0, 0, 0, 0, self.vz, 0, 0, 0, 0, 0,
            )  # fmt: skip

    def wait(self, cond: Callable[[], bool], sim_s: float, wall_s: float = 180.0) -> float | None:
        """Vehicle seconds until ``cond()`` (None if not within ``sim_s``)."""
        t0, deadline = self.boot_s, time.monotonic() + wall_s
        while time.monotonic() < deadline and self.boot_s - t0 <= sim_s:
            self.pump()
            if cond():
                return round(self.boot_s - t0, 2)
        return None

    def command(self, cmd: int, *params: float, wait_s: float = 5.0) -> str:
        """Send COMMAND_LONG; the ACK's result name (or 'no ACK')."""
        p = list(params) + [0.0] * (7 - len(params))
        before = len(self.acks)
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)
        got = self.wait(lambda: any(a.command == cmd for a in self.acks[before:]), wait_s)
        if got is None:
            return "no ACK"
        ack = next(a for a in self.acks[before:] if a.command == cmd)
        return str(mav.enums["MAV_RESULT"][ack.result].name)

    def heartbeat(self) -> Any:
        return self.last.get("HEARTBEAT")

    def armed(self) -> bool:
        hb = self.heartbeat()
        return hb is not None and bool(hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)


def fields_of(msg: Any, names: tuple[str, ...]) -> dict[str, Any] | None:
    """Some fields of a message (floats to 3 decimals), None without the message."""
    if msg is None:
        return None
    values = {n: getattr(msg, n) for n in names}
    return {n: round(v, 3) if isinstance(v, float) else v for n, v in values.items()}


def probe(kind: str) -> dict[str, Any]:
    out: dict[str, Any] = {"vehicle": kind}
    link = Link()
    hb = link.conn.wait_heartbeat(timeout=90)
    if hb is None:
        return {**out, "error": "no heartbeat on 14540"}
    link.last["HEARTBEAT"] = hb
    out["heartbeat"] = {"autopilot": hb.autopilot, "type": hb.type, "base_mode": hb.base_mode,
                        "mode": mode_of(hb), "mavlink_version": hb.mavlink_version}  # fmt: skip
    link.wait(lambda: False, 3.0)
    start = link.boot_s
    link.counts.clear()
    link.wait(lambda: False, 3.0)
    span = max(link.boot_s - start, 1e-3)
    out["streams_hz"] = {k: round(n / span, 1) for k, n in sorted(link.counts.items())}
    out["interval_altitude_10hz"] = link.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 141, 100_000)
    link.counts.clear()
    t0 = link.boot_s
    link.wait(lambda: False, 2.0)
    out["altitude_hz_after"] = round(link.counts["ALTITUDE"] / max(link.boot_s - t0, 1e-3), 1)
    out["interval_unknown_id"] = link.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100_000)
    out["global_position_after_s"] = link.wait(lambda: "GLOBAL_POSITION_INT" in link.last, 60)
    out["home_position"] = link.wait(lambda: "HOME_POSITION" in link.last, 30) is not None
    out["distance_sensor"] = fields_of(
        link.last.get("DISTANCE_SENSOR"),
        ("current_distance", "min_distance", "max_distance", "orientation", "type",
         "signal_quality"),
    )  # fmt: skip
    out["altitude_on_ground"] = fields_of(
        link.last.get("ALTITUDE"),
        ("altitude_local", "altitude_relative", "altitude_terrain", "bottom_clearance"),
    )
    out["offboard_without_setpoints"] = link.command(mav.MAV_CMD_DO_SET_MODE, 1, OFFBOARD_MAIN)
    link.wait(lambda: False, 1.0)
    out["arm"] = link.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    out["armed_after_s"] = link.wait(link.armed, 5)
    link.vz = 0.0
    link.wait(lambda: False, 1.0)
    out["offboard_with_setpoints"] = link.command(mav.MAV_CMD_DO_SET_MODE, 1, OFFBOARD_MAIN)
    out["offboard_mode_after_s"] = link.wait(lambda: link.modes[-1][1] == "6/0", 3)
    z0 = link.last["LOCAL_POSITION_NED"].z if "LOCAL_POSITION_NED" in link.last else None
    link.vz = -0.5
    link.wait(lambda: False, 2.0)
    link.vz = 0.0
    link.wait(lambda: False, 2.0)
    z1 = link.last["LOCAL_POSITION_NED"].z if "LOCAL_POSITION_NED" in link.last else None
    out["climbed_m"] = None if z0 is None or z1 is None else round(z0 - z1, 3)
    hb = link.heartbeat()
    out["in_air_mode"] = mode_of(hb) if hb else None
    ext = link.last.get("EXTENDED_SYS_STATE")
    out["landed_state_in_air"] = None if ext is None else ext.landed_state
    link.vz = None  # setpoints stop: COM_OF_LOSS_T
    stopped = link.boot_s
    out["offboard_left_after_s"] = link.wait(lambda: link.modes[-1][1] != "6/0", 15)
    out["disarmed_after_s"] = link.wait(lambda: not link.armed(), 60)
    if out["disarmed_after_s"] is not None:
        out["disarmed_after_s"] = round(link.boot_s - stopped, 2)
    out["modes"] = link.modes
    out["statustexts"] = link.texts[-25:]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", choices=["builtin", "px4"], required=True)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    if args.vehicle == "px4" and not os.environ.get("GEBRIDGE_PX4"):
        print("px4_conformance_probe: set GEBRIDGE_PX4 to a built px4 SITL binary")
        return 2
    if os.environ.get(ENV_INSIDE) != "1":
        script = 'ip link set lo up && exec "$@"'
        env = {**os.environ, ENV_INSIDE: "1"}
        cmd = ["unshare", "-n", "bash", "-c", script, "bash", sys.executable, *sys.argv]
        os.execvpe("unshare", cmd, env)
    scratch = Path(tempfile.mkdtemp(prefix=f"px4-conformance-{args.vehicle}-"))
    # SIGTERM unwinds through the finally below, which stops the vehicle (and its firmware)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    proc = start_vehicle(args.vehicle, scratch)
    try:
        result = probe(args.vehicle)
    finally:
        end_process(proc)
    result["log"] = str(scratch / "vehicle.log")
    text = json.dumps(result, indent=1)
    if args.json:
        args.json.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
