"""Conformance probe: what an ArduCopter (real firmware or the built-in personality) does with
the GCS's requests, measured over MAVLink with the project's own link (gcs/link), plus one
mission: GUIDED, arm, take off to 1 m, climb on velocity setpoints, stop sending (GUID_TIMEOUT),
land. Prints one JSON object (the rows of docs/conformance.md come from it).

    python tests/e2e/autopilot_probe.py --vehicle builtin [--json out.json]
    GEBRIDGE_ARDUCOPTER=.../arducopter python tests/e2e/autopilot_probe.py --vehicle arducopter

``arducopter`` starts the firmware on its own physics (``--model quad``, the source tree's
copter.parm defaults, ``-I0``, MAVLink on tcp:5760) inside a loopback-only network namespace
(the script re-executes itself under ``unshare -n``), in a scratch folder. ``builtin`` starts
``sitl --personality ardupilot`` on a TCP server the same way. Times are wall seconds (both
run in real time here).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from core.settings import LinkSettings  # noqa: E402
from gcs.link.api import CommandError, VelocitySetpoint  # noqa: E402
from gcs.link.pymavlink.vehicle import PymavlinkVehicle  # noqa: E402
from gcs.link.transport import TransportError  # noqa: E402
from tests.support.ports import free_port  # noqa: E402

ENV_FIRMWARE = "GEBRIDGE_ARDUCOPTER"
ENV_INSIDE = "GEBRIDGE_NETNS"
HOME = "47.397742,8.545594,488.0,0"
FIRMWARE_PORT = 5760
TAKEOFF_M = 1.0
CLIMB_M_S = 0.3
CLIMB_S = 2.0
DRIFT_M_S = 0.5  # horizontal velocity before the setpoints stop (GUID_TIMEOUT)
OWN_SYSTEM = 246




def firmware_params(firmware: str) -> Path:
    """The source tree's copter.parm next to the build (build/sitl/bin/arducopter)."""
    src = Path(firmware).resolve().parents[3]
    return src / "Tools" / "autotest" / "default_params" / "copter.parm"


def start_vehicle(kind: str, scratch: Path, port: int) -> subprocess.Popen[bytes]:
    log = (scratch / f"{kind}.log").open("wb")
    if kind == "arducopter":
        firmware = os.environ[ENV_FIRMWARE]
        cmd = [firmware, "--model", "quad", "--defaults", str(firmware_params(firmware)),
               "-I0", "-w", "--home", HOME]  # fmt: skip
        return subprocess.Popen(cmd, cwd=scratch, stdout=log, stderr=subprocess.STDOUT)
    cmd = [sys.executable, "-m", "sitl", "--personality", "ardupilot", "--no-camera",
           "--url", f"tcpin://127.0.0.1:{port}", "--seed", "1"]  # fmt: skip
    return subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)


class Recorder:
    """Counts every message type from the vehicle and keeps every STATUSTEXT."""

    def __init__(self, v: PymavlinkVehicle) -> None:
        self.v = v
        self.counts: Counter[str] = Counter()
        self.texts: list[tuple[float, str]] = []
        v.connection.add_tap(self._tap)
        v.raw.add_listener("STATUSTEXT", self._text)

    def _tap(self, packet: bytes, unix_s: float) -> None:
        if len(packet) > 9 and packet[0] == 0xFD and packet[5] == 1:  # v2 from system 1
            msg_id = int.from_bytes(packet[7:10], "little")
            entry = mavlink.mavlink_map.get(msg_id)
            self.counts[entry.msgname if entry else str(msg_id)] += 1

    def _text(self, msg: Any) -> None:
        self.texts.append((time.monotonic(), msg.text))

    async def rates(self, window_s: float) -> dict[str, float]:
        before = Counter(self.counts)
        await asyncio.sleep(window_s)
        return {k: round((n - before[k]) / window_s, 1) for k, n in self.counts.items()
                if n - before[k] > 0}  # fmt: skip

    def texts_since(self, t0: float) -> list[str]:
        return [text for t, text in self.texts if t >= t0]


def local(v: PymavlinkVehicle) -> tuple[float, float, float] | None:
    """(altitude up [m], horizontal speed [m/s], vertical speed up [m/s]) from the newest
    LOCAL_POSITION_NED."""
    m = v.raw.latest("LOCAL_POSITION_NED")
    return None if m is None else (-m.z, math.hypot(m.vx, m.vy), -m.vz)


async def next_mode(v: PymavlinkVehicle, wait_s: float = 2.5) -> int | None:
    """custom_mode of the first HEARTBEAT that arrives after now."""
    q = v.raw.subscribe("HEARTBEAT", 4)
    try:
        return (await asyncio.wait_for(q.get(), wait_s)).custom_mode
    except TimeoutError:
        return None
    finally:
        v.raw.unsubscribe("HEARTBEAT", q)


async def result_of(coro: Any) -> str:
    try:
        await coro
    except CommandError as err:
        return f"{err.result}" + (f" ({err.status_text})" if err.status_text else "")
    return "ACCEPTED"


async def stream(v: PymavlinkVehicle, sp: VelocitySetpoint, seconds: float) -> None:
    """Send ``sp`` at 10 Hz for ``seconds`` (SET_POSITION_TARGET_LOCAL_NED)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        await v.offboard.set_velocity(sp)
        await asyncio.sleep(0.1)


async def connect_retrying(url: str, link: LinkSettings, within_s: float = 60.0) -> Any:
    """Connect once the vehicle's TCP server is up (a SITL process takes seconds to start)."""
    deadline = time.monotonic() + within_s
    while True:
        try:
            return await PymavlinkVehicle.connect(url, link, command_timeout_s=1.5)
        except TransportError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.5)


async def probe(url: str) -> dict[str, Any]:
    link = LinkSettings(url=url, heartbeat_timeout_s=60.0, own_system=OWN_SYSTEM)
    v = await connect_retrying(url, link)
    rec = Recorder(v)
    out: dict[str, Any] = {}
    try:
        out["default_streams_hz"] = await rec.rates(3.0)
        setup = v.setup
        out["set_interval_attitude_20hz"] = await result_of(
            setup.set_message_interval("ATTITUDE", 20.0)
        )
        t0 = time.monotonic()
        out["set_interval_altitude"] = await result_of(setup.set_message_interval("ALTITUDE", 10))
        out["set_interval_altitude_texts"] = rec.texts_since(t0)
        out["request_data_stream_position"] = setup.request_data_stream("LOCAL_POSITION_NED", 10)
        for name, hz in (("EXTENDED_SYS_STATE", 2.0), ("SYS_STATUS", 2.0)):
            await result_of(setup.set_message_interval(name, hz))
        out["streams_after_request_hz"] = await rec.rates(3.0)
        out["guided_at_boot"] = await result_of(v.action.set_mode("offboard"))
        t0, arm, guided = time.monotonic(), "not tried", "not tried"
        while time.monotonic() - t0 < 150.0:  # the firmware arms once its EKF and GPS are ready
            guided = await result_of(v.action.set_mode("offboard"))  # GUIDED
            arm = await result_of(v.action.arm()) if guided == "ACCEPTED" else "no GUIDED"
            if arm == "ACCEPTED":
                break
            await asyncio.sleep(2.0)
        out["arm"], out["arm_wait_s"] = arm, round(time.monotonic() - t0, 1)
        out["guided_custom_mode"] = await next_mode(v)
        out["arm_refusals"] = sorted({t for t in rec.texts_since(t0) if "rm" in t})[:5]
        await v.action.disarm()
        out["takeoff_disarmed"] = await result_of(v.action.takeoff(TAKEOFF_M))
        out["rearm"] = await result_of(v.action.arm())
        a0 = local(v)[0]  # type: ignore[index]
        await v.offboard.start()
        await stream(v, VelocitySetpoint(vz_m_s=CLIMB_M_S), 2.0)
        await v.offboard.halt()
        out["setpoint_on_ground_climb_m"] = round(local(v)[0] - a0, 3)  # type: ignore[index]
        t0 = time.monotonic()
        out["takeoff"] = await result_of(v.action.takeoff(TAKEOFF_M))
        while time.monotonic() - t0 < 20.0 and local(v)[0] < 0.95 * TAKEOFF_M:  # type: ignore[index]
            await asyncio.sleep(0.1)
        out["takeoff_s"] = round(time.monotonic() - t0, 1)
        await asyncio.sleep(3.0)
        out["takeoff_alt_m"] = round(local(v)[0], 3)  # type: ignore[index]
        out["takeoff_texts"] = rec.texts_since(t0)
        await v.offboard.start()
        a0 = local(v)[0]  # type: ignore[index]
        await stream(v, VelocitySetpoint(vz_m_s=CLIMB_M_S), CLIMB_S)
        await stream(v, VelocitySetpoint(), 1.5)
        out["climb_m"] = round(local(v)[0] - a0, 3)  # type: ignore[index]
        await stream(v, VelocitySetpoint(vx_m_s=DRIFT_M_S), 3.0)
        await v.offboard.halt()  # the setpoints stop; the vehicle keeps the last one
        t0 = time.monotonic()
        while time.monotonic() - t0 < 15.0 and local(v)[1] > 0.5 * DRIFT_M_S:  # type: ignore[index]
            await asyncio.sleep(0.05)
        out["guided_timeout_stop_s"] = round(time.monotonic() - t0, 2)
        out["guided_timeout_texts"] = rec.texts_since(t0)
        t0 = time.monotonic()
        out["land"] = await result_of(v.action.land())
        while time.monotonic() - t0 < 60.0:
            hb = v.raw.latest("HEARTBEAT")
            if not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
                break
            await asyncio.sleep(0.2)
        out["land_to_disarm_s"] = round(time.monotonic() - t0, 1)
        hb = v.raw.latest("HEARTBEAT")
        out["landed_disarmed"] = not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        out["land_custom_mode"] = hb.custom_mode
        out["final_alt_m"] = round(local(v)[0], 3)  # type: ignore[index]
        out["land_texts"] = rec.texts_since(t0)
    finally:
        await v.close()
    return out


def run(kind: str) -> dict[str, Any]:
    scratch = Path(tempfile.mkdtemp(prefix=f"probe-{kind}-"))
    port = FIRMWARE_PORT if kind == "arducopter" else free_port(socket.SOCK_STREAM)
    proc = start_vehicle(kind, scratch, port)
    try:
        time.sleep(1.0)
        result = asyncio.run(asyncio.wait_for(probe(f"tcpout://127.0.0.1:{port}"), 400.0))
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
    return {"vehicle": kind, "scratch": str(scratch), **result}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", choices=("builtin", "arducopter"), required=True)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    if args.vehicle == "arducopter":
        if not os.environ.get(ENV_FIRMWARE):
            print(f"set {ENV_FIRMWARE} to the arducopter binary", file=sys.stderr)
            return 2
        if not os.environ.get(ENV_INSIDE):  # every process talking to the firmware inside
            cmd = [sys.executable, *sys.argv]
            os.execvpe("unshare", ["unshare", "-n", "bash", "-c",
                                   'ip link set lo up && exec "$@"', "bash", *cmd],
                       {**os.environ, ENV_INSIDE: "1"})  # fmt: skip
    result = run(args.vehicle)
    text = json.dumps(result, indent=1)
    if args.json:
        args.json.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
