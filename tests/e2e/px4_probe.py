"""Run inside a loopback-only namespace (the test starts it with ``unshare -n``): real PX4 SITL
firmware on ``sitl --px4-sim --start-firmware``, then with plain pymavlink on PX4's offboard
link (UDP 14540): arm, OFFBOARD velocity climb to ~0.6 m, hover, LAND, disarm. Prints one JSON
line with what was measured: PX4's heartbeat, the hover height (LOCAL_POSITION_NED and the
simulator's truth on the companion link), the thrust the physics received in hover as a
fraction of the maximum, the lock-step counters and the real-time factor.

``PROBE_SPEED`` (default 1) paces the simulation at that multiple of real time; the probe's
own waits are in simulation seconds (the vehicle's ``time_boot_ms``). ``PROBE_VEHICLE=builtin``
flies the same script against the built-in PX4 personality instead (no firmware needed: a
check of the probe itself)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink import mavutil

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from tests.support.sitl_process import end_process  # noqa: E402

OFFBOARD = 6  # PX4 custom main mode
VELOCITY_ONLY = 0x0DC7  # SET_POSITION_TARGET_LOCAL_NED type_mask: vx, vy, vz only
STOP_LINE = re.compile(r"stopped at t=([0-9.]+) s: (.*), ([0-9]+) frames/s \(([0-9.]+)x real")
HOVER_LINE = re.compile(r"hover thrust: command ([0-9.na]+) of max, x GE ([0-9.na]+)")


class Probe:
    """pymavlink on PX4's offboard link with the setpoint stream kept alive."""

    def __init__(self, url: str, truth_url: str) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=246, source_component=190)
        self.truth = mavutil.mavlink_connection(truth_url)
        self.sim_state: Any = None
        self.boot_ms = 0
        self.vz_ned = 0.0
        self.last: dict[str, Any] = {}
        self._next_setpoint_ms = 0

    def pump(self, timeout_s: float = 0.05) -> None:
        """Read what arrived; send the velocity setpoint every 50 ms of vehicle time."""
        m = self.conn.recv_match(blocking=True, timeout=timeout_s)
        while m is not None:
            self.last[m.get_type()] = m
            if hasattr(m, "time_boot_ms"):
                self.boot_ms = max(self.boot_ms, int(m.time_boot_ms))
            m = self.conn.recv_match(blocking=False)
        t = self.truth.recv_match(blocking=False)
        while t is not None:  # drained every time: the latest truth, not a buffered one
            if t.get_type() == "SIM_STATE":
                self.sim_state = t
            t = self.truth.recv_match(blocking=False)
        if self.boot_ms >= self._next_setpoint_ms:
            self._next_setpoint_ms = self.boot_ms + 50
            self.conn.mav.set_position_target_local_ned_send(
                self.boot_ms, 1, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED, VELOCITY_ONLY,
                0, 0, 0, 0, 0, self.vz_ned, 0, 0, 0, 0, 0,
            )  # fmt: skip

    def until(self, cond: Callable[[], bool], sim_s: float, wall_s: float = 120.0) -> bool:
        """Pump until ``cond()``: False after ``sim_s`` vehicle seconds or ``wall_s``."""
        start_ms, deadline = self.boot_ms, time.monotonic() + wall_s
        while time.monotonic() < deadline and self.boot_ms - start_ms < sim_s * 1000:
            self.pump()
            if cond():
                return True
        return False

    def command(self, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)


def main() -> int:
    speed = float(os.environ.get("PROBE_SPEED", "1"))
    scratch = Path(tempfile.mkdtemp(prefix="px4-probe-"))
    log_path = scratch / "physics.log"
    builtin = os.environ.get("PROBE_VEHICLE") == "builtin"
    cmd = [sys.executable, "-m", "sitl", "--seed", "1", "--no-camera", "--speed", f"{speed:g}"]
    if os.environ.get("PROBE_CONFIG"):  # e.g. no altimeter fault
        cmd += ["--config", os.environ["PROBE_CONFIG"]]
    if builtin:
        cmd += ["--personality", "px4", "--url", "udpout://127.0.0.1:14540"]
    else:
        cmd += ["--px4-sim", "--start-firmware", "--camera-url", "udpout://127.0.0.1:14561",
                "--run-dir", str(scratch)]  # fmt: skip
    physics = subprocess.Popen(cmd, cwd=ROOT, stdout=log_path.open("wb"), stderr=subprocess.STDOUT)
    result: dict[str, Any] = {"scratch": str(scratch)}
    wall0 = time.monotonic()
    try:
        deadline = time.monotonic() + 120
        while not builtin and "FIRMWARE READY" not in log_path.read_text(errors="replace"):
            if physics.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("firmware did not start: " + log_path.read_text()[-800:])
            time.sleep(0.2)
        result["boot_wall_s"] = round(time.monotonic() - wall0, 1)
        p = Probe("udpin:0.0.0.0:14540", "udpin:0.0.0.0:14561")
        hb = p.conn.wait_heartbeat(timeout=30)
        if hb is None:
            raise RuntimeError("no heartbeat from PX4 on 14540")
        result["autopilot"] = hb.autopilot
        ok = p.until(lambda: "GLOBAL_POSITION_INT" in p.last and "HOME_POSITION" in p.last, 60)
        result["global_position"] = ok
        p.until(lambda: False, 2.0)  # setpoints streaming before OFFBOARD
        p.command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        result["armed"] = p.until(
            lambda: bool(p.last["HEARTBEAT"].base_mode & 128) if "HEARTBEAT" in p.last else False,
            10,
        )
        p.command(mavutil.mavlink.MAV_CMD_DO_SET_MODE, 1, OFFBOARD)
        result["offboard"] = p.until(
            lambda: (p.last["HEARTBEAT"].custom_mode >> 16) & 0xFF == OFFBOARD, 10
        )
        p.vz_ned = -0.5  # until 0.6 m true: PX4 first ramps its take-off (MPC_TKO_RAMP_T 3 s)
        result["climb_s"] = p.until(
            lambda: p.sim_state is not None and p.sim_state.alt - 488.0 > 0.6, 10.0
        )
        p.vz_ned = 0.0
        p.until(lambda: False, 8.0)
        lp = p.last.get("LOCAL_POSITION_NED")
        result["hover_z_ned_m"] = None if lp is None else round(lp.z, 3)
        sim = p.sim_state or p.last.get("SIM_STATE")  # the built-in sends it on its link
        result["truth_alt_m"] = None if sim is None else round(sim.alt - 488.0, 3)
        p.command(mavutil.mavlink.MAV_CMD_NAV_LAND)
        result["landed"] = p.until(lambda: not (p.last["HEARTBEAT"].base_mode & 128), 30)
        result["flight_wall_s"] = round(time.monotonic() - wall0, 1)
    except Exception as err:  # reported as JSON: the test shows it
        result["error"] = f"{type(err).__name__}: {err}"
    finally:
        end_process(physics)
    text = log_path.read_text(errors="replace")
    stop = STOP_LINE.search(text)
    hover = HOVER_LINE.search(text)
    if stop:
        result["lockstep"] = stop.group(2)
        result["realtime_factor"] = float(stop.group(4))
    if hover:
        result["physics_hover_thrust"] = float(hover.group(1))
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
