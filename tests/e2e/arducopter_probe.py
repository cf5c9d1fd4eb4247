"""Run inside a loopback-only namespace (the test starts it with ``unshare -n``): real
ArduCopter SITL firmware on ``sitl --ardupilot-json``, a GUIDED take-off to 0.5 m with plain
pymavlink, 10 s of hover, LAND; prints one JSON line with what was measured: the hover
height, the firmware's own throttle (VFR_HUD, its thrust-linearised command) and the thrust
the physics received in hover as a fraction of the maximum."""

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
PARAMS = ROOT / "sitl" / "data" / "arducopter-bebop.parm"
HOME = "47.397742,8.545594,488.0,0"
GUIDED = 4
LAND = 9




SLOWEST_RATE = 0.1
"""Every wait is in the firmware's time, which runs with the physics (slower than the wall
clock on a loaded machine); it gives up in wall time only below this fraction of real time."""


def boot_s(conn: Any) -> float:
    """The firmware's time since boot [s], from its newest ATTITUDE (0 before one)."""
    m = conn.messages.get("ATTITUDE")
    return m.time_boot_ms / 1e3 if m is not None else 0.0


def _until(conn: Any, duration_s: float) -> Callable[[], bool]:
    """True while less than ``duration_s`` of the firmware's time has passed (and the wall
    clock allows it at ``SLOWEST_RATE``)."""
    end_s, wall_end = boot_s(conn) + duration_s, time.monotonic() + duration_s / SLOWEST_RATE
    return lambda: boot_s(conn) < end_s and time.monotonic() < wall_end


def run_for(conn: Any, duration_s: float) -> None:
    """Read everything for ``duration_s`` of the firmware's time (later reads are fresh)."""
    going = _until(conn, duration_s)
    while going():
        conn.recv_match(blocking=True, timeout=0.1)


def wait(
    conn: Any, kind: str, timeout_s: float, cond: Callable[[Any], bool] = lambda m: True
) -> Any:
    """The first ``kind`` message meeting ``cond`` within ``timeout_s`` of the firmware's time,
    else TimeoutError."""
    going = _until(conn, timeout_s)
    while going():
        m = conn.recv_match(blocking=True, timeout=0.5)
        if m is not None and m.get_type() == kind and cond(m):
            return m
    raise TimeoutError(f"no {kind} within {timeout_s} s of firmware time")


def main() -> int:
    firmware = os.environ["GEBRIDGE_ARDUCOPTER"]
    scratch = Path(tempfile.mkdtemp(prefix="arducopter-"))
    physics = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--ardupilot-json", "--seed", "1", "--no-camera",
         "--camera-url", "none", "--home", HOME],
        cwd=ROOT, stdout=(scratch / "physics.log").open("wb"), stderr=subprocess.STDOUT,
    )  # fmt: skip
    fw = subprocess.Popen(
        [firmware, "--model", "JSON:127.0.0.1", "--defaults", str(PARAMS), "-I0", "-w",
         "--home", HOME],
        cwd=scratch, stdout=(scratch / "firmware.log").open("wb"), stderr=subprocess.STDOUT,
    )  # fmt: skip
    out: dict[str, object] = {"scratch": str(scratch)}
    try:
        time.sleep(2.0)
        conn = mavutil.mavlink_connection("tcp:127.0.0.1:5760", source_system=255)
        conn.wait_heartbeat(timeout=30)
        conn.mav.request_data_stream_send(1, 1, mavutil.mavlink.MAV_DATA_STREAM_ALL, 10, 1)
        wait(conn, "ATTITUDE", 30)  # the firmware's clock
        t0, going = boot_s(conn), _until(conn, 90.0)
        while going():  # EKF + GPS ready: arming succeeds
            conn.set_mode(GUIDED)
            conn.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
            try:  # the arm command's own answer (set_mode's comes first)
                if wait(conn, "COMMAND_ACK", 3.0, lambda m: m.command == 400).result == 0:
                    break
            except TimeoutError:
                continue
            run_for(conn, 1.0)
        else:
            raise TimeoutError("firmware never armed")
        out["arm_after_s"] = round(boot_s(conn) - t0, 1)  # firmware time
        conn.mav.command_long_send(1, 1, 22, 0, 0, 0, 0, 0, 0, 0, 0.5)
        ack = wait(conn, "COMMAND_ACK", 5, lambda m: m.command == 22)
        out["takeoff_result"] = ack.result
        run_for(conn, 10.0)  # climb and settle
        z = [wait(conn, "LOCAL_POSITION_NED", 5).z for _ in range(20)]
        out["hover_z_ned_m"] = sum(z) / len(z)
        throttle = [wait(conn, "VFR_HUD", 5).throttle for _ in range(20)]
        out["firmware_throttle"] = sum(throttle) / len(throttle) / 100.0  # motors->get_throttle
        conn.mav.param_request_read_send(1, 1, b"MOT_THST_HOVER", -1)
        out["mot_thst_hover"] = wait(
            conn, "PARAM_VALUE", 5, lambda m: m.param_id == "MOT_THST_HOVER"
        ).param_value
        conn.set_mode(LAND)
        wait(conn, "HEARTBEAT", 40, lambda m: not m.base_mode & 128 and m.get_srcComponent() == 1)
        out["landed"] = True
    except TimeoutError as err:
        out["error"] = str(err)
    finally:
        for p in (fw, physics):
            p.terminate()
            p.wait(10)
    text = (scratch / "physics.log").read_text(errors="replace")
    out["physics_stop_line"] = [line for line in text.splitlines() if "stopped" in line][-1:]
    hover = re.search(r"hover thrust: command ([0-9.]+) of max", text)
    out["physics_hover_thrust"] = float(hover.group(1)) if hover else None
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
