"""Run inside a loopback-only namespace (the test starts it with ``unshare -n``): MAVLink 2
signing with real ArduCopter SITL firmware on the project's physics. Prints one JSON line.

- ``flight``: ``gcs fly --firmware arducopter`` with ``link.signing_key_file`` and
  ``link.signing_setup: true`` (the bridge gives the firmware the key with SETUP_SIGNING on
  SERIAL0, tcp:5760), a short hold, land. Meanwhile a plain pymavlink client without the key
  on SERIAL1 (tcp:5762, the firmware's MAVLink channel 1) sends a harmless REQUEST_MESSAGE
  every second while the vehicle does not sign (the control: the firmware acknowledges it),
  then, once the vehicle's HEARTBEATs come signed, ARM and a mode change (ALT_HOLD) and the
  REQUEST_MESSAGE again, and records what the firmware answered and what its HEARTBEATs said.
- ``wrong_key``: a fresh firmware given key A over tcp:5760 by pymavlink; the bridge's link on
  tcp:5762 with key B (given with SETUP_SIGNING, and expected to be there), then with key A;
  and ``gcs fly --url tcp:127.0.0.1:5762`` with key B, whose summary names the refusal.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import yaml
from pymavlink import mavutil

from core.mavlink.signing import now_ticks
from core.settings import LinkSettings
from gcs.app.firmware_sitl import LINKS, FirmwareSitl
from gcs.link import connect
from gcs.link.pymavlink.signing_setup import SigningRefused

ROOT = Path(__file__).resolve().parents[2]
MAVLINK_IFLAG_SIGNED = 0x01
ALT_HOLD, GUIDED = 2, 4
CMD = mavutil.mavlink
FLY = "from lab.cli import app; app()"


def signed(msg: Any) -> bool:
    return bool(msg.get_header().incompat_flags & MAVLINK_IFLAG_SIGNED)


def armed(hb: Any) -> bool:
    return bool(hb.base_mode & CMD.MAV_MODE_FLAG_SAFETY_ARMED)


def open_tcp(port: int, timeout_s: float) -> Any:
    """A pymavlink client (system 250, no key) on the firmware's tcp ``port`` once it listens."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            conn = mavutil.mavlink_connection(
                f"tcp:127.0.0.1:{port}", source_system=250, autoreconnect=False, retries=0
            )
            conn.wait_heartbeat(timeout=5)
            return conn
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)


class UnsignedClient(threading.Thread):
    """A client without the key on SERIAL1: what the firmware answers it, before and after
    the bridge set up signing."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.port = port
        self.stop = threading.Event()
        self.out: dict[str, Any] = {"control_acks": [], "acks_after_signing": []}

    def _command(self, conn: Any, command: int, *params: float) -> None:
        p = [*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0][:7]
        conn.mav.command_long_send(1, 1, command, 0, *p)

    def run(self) -> None:
        o = self.out
        try:
            conn = open_tcp(self.port, 180)
            next_s, attempt_at = 0.0, None
            while not self.stop.is_set():
                msg = conn.recv_match(blocking=True, timeout=0.2)
                now = time.monotonic()
                if msg is not None and msg.get_srcSystem() == 1 and msg.get_srcComponent() == 1:
                    kind = msg.get_type()
                    if kind == "HEARTBEAT" and signed(msg) and attempt_at is None:
                        o["first_signed_hb_unix_s"] = time.time()
                        o["armed_before"], o["mode_before"] = armed(msg), msg.custom_mode
                        attempt_at = now
                        o["attempt_unix_s"] = time.time()
                        self._command(conn, CMD.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
                        self._command(conn, CMD.MAV_CMD_DO_SET_MODE, 1.0, ALT_HOLD)
                        self._command(conn, CMD.MAV_CMD_REQUEST_MESSAGE, 148.0)
                    elif kind == "HEARTBEAT" and attempt_at is not None and now - attempt_at < 4:
                        o.setdefault("hb_after", []).append([armed(msg), msg.custom_mode])
                    elif kind == "COMMAND_ACK":
                        key = "control_acks" if attempt_at is None else "acks_after_signing"
                        o[key].append([msg.command, msg.result])
                if attempt_at is None and now > next_s:  # the control: acknowledged unsigned
                    self._command(conn, CMD.MAV_CMD_REQUEST_MESSAGE, 148.0)
                    next_s = now + 1.0
            conn.close()  # a SITL tcp port serves one client at a time
        except Exception as err:
            o["error"] = f"{type(err).__name__}: {err}"


def _until(condition: Any, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.1)


def gcs_config(tmp: Path, key_file: Path, setup: bool, extra: dict[str, Any]) -> Path:
    """The firmware's GCS settings plus the signing key file, rerun off, a 10 s hold."""
    cfg = yaml.safe_load(LINKS["arducopter"].gcs_config.read_text(encoding="utf-8"))
    cfg["link"] = {"signing_key_file": str(key_file), "signing_setup": setup, **extra}
    cfg["rerun"] = {"mode": "off"}
    cfg["scenario"] = {"duration_s": 10.0}
    cfg["record"] = {"directory": str(tmp / "runs")}
    path = tmp / f"gcs-{key_file.stem}-{setup}.yaml"
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    return path


def key_file(tmp: Path, name: str) -> tuple[Path, bytes]:
    key = os.urandom(32)
    path = tmp / f"{name}.key"
    path.write_text(key.hex() + "\n", encoding="ascii")
    return path, key


def summary_of(tmp: Path) -> dict[str, Any]:
    (summary,) = sorted((tmp / "runs").glob("*/summary.json"))
    return json.loads(summary.read_text(encoding="utf-8"))


def flight(tmp: Path) -> dict[str, Any]:
    path, key = key_file(tmp, "a")
    config = gcs_config(tmp, path, True, {})
    client = UnsignedClient(5762)
    client.start()
    cmd = [sys.executable, "-c", FLY, "fly", "--firmware", "arducopter", "--config", str(config),
           "--controller", "pd", "--seed", "1"]  # fmt: skip
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    client.stop.set()
    client.join(5)
    out: dict[str, Any] = {"rc": done.returncode, "stdout_tail": done.stdout[-1500:]}
    out["unsigned_client"] = client.out
    summary = summary_of(tmp)
    out["summary"] = {k: summary.get(k) for k in ("error", "landed", "landed_by", "rmse", "steps")}
    files = summary["files"]
    out["files"] = files
    out["key_hex_in_files"] = [n for n, p in files.items() if key.hex() in _text(Path(p))]
    out["key_bytes_in_tlog"] = key in Path(files["tlog"]).read_bytes()
    out["tlog"] = tlog_facts(Path(files["tlog"]), key, client.out.get("attempt_unix_s"))
    return out


def _text(path: Path) -> str:
    return path.read_bytes().decode("latin-1") if path.is_file() else ""


def tlog_facts(path: Path, key: bytes, attempt_unix_s: float | None) -> dict[str, Any]:
    """What the bridge's .tlog says: SETUP_SIGNING absent; the autopilot's packets (component
    1) and the bridge's commands and setpoints after the first signed one: how many, how many
    signed, how many with a valid signature of ``key``; the autopilot's HEARTBEATs in the 4 s
    after the unsigned attempt (before the bridge's own ARM), and when the bridge armed."""
    log = mavutil.mavlink_connection(str(path))
    facts: dict[str, Any] = {"setup_signing": 0, "autopilot": [0, 0, 0], "bridge": [0, 0, 0]}
    hbs: list[tuple[float, bool, int]] = []
    bridge_arm_s = None
    while (m := log.recv_match()) is not None:
        kind, sender = m.get_type(), (m.get_srcSystem(), m.get_srcComponent())
        if kind == "SETUP_SIGNING":
            facts["setup_signing"] += 1
        who = {(1, 1): "autopilot", (246, 190): "bridge"}.get(sender)
        if who == "bridge" and kind not in ("COMMAND_LONG", "SET_POSITION_TARGET_LOCAL_NED"):
            who = None  # the bridge's heartbeats also go to the (unsigned) camera link
        n = facts.get(who) if who else None
        if n is not None and (n[1] or signed(m)):  # from the first signed packet on
            buf = bytes(m.get_msgbuf())
            n[0] += 1
            n[1] += signed(m)
            n[2] += signed(m) and hashlib.sha256(key + buf[:-6]).digest()[:6] == buf[-6:]
        if kind == "HEARTBEAT" and sender == (1, 1):
            hbs.append((m._timestamp, armed(m), m.custom_mode))
        if kind == "COMMAND_LONG" and sender[0] == 246 and m.command == 400 and m.param1 == 1.0:
            bridge_arm_s = bridge_arm_s or m._timestamp
    facts["bridge_arm_unix_s"] = bridge_arm_s
    if attempt_unix_s is not None:
        end = min(bridge_arm_s or math.inf, attempt_unix_s + 4)
        facts["hb_after_attempt"] = [[a, mode] for t, a, mode in hbs if attempt_unix_s <= t < end]
    return facts


async def _connect_outcome(settings: LinkSettings) -> dict[str, Any]:
    try:
        v = await connect(settings)
    except SigningRefused as err:
        return {"refused": str(err)}
    try:
        await v.setup.request_message("AUTOPILOT_VERSION")  # acknowledged: signed both ways
        return {"connected": True, "bad_signature": v.stats.bad_signature}
    finally:
        await v.close()


def wrong_key(tmp: Path) -> dict[str, Any]:
    a_path, a = key_file(tmp, "vehicle")
    b_path, _ = key_file(tmp, "other")
    sitl = FirmwareSitl("arducopter", 1, tmp / "fw")
    out: dict[str, Any] = {}
    try:
        sitl.wait_ready()
        usb = open_tcp(5760, 60)  # SERIAL0: the firmware's channel 0, its "USB"
        client = UnsignedClient(5762)
        client.start()
        _until(lambda: bool(client.out["control_acks"]) or "error" in client.out, 30)
        usb.mav.setup_signing_send(1, 1, list(a), now_ticks())
        usb.setup_signing(a, sign_outgoing=True)
        hb = usb.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        out["vehicle_signs"] = hb is not None and signed(hb)
        _until(lambda: time.time() > client.out.get("attempt_unix_s", math.inf) + 4.5, 20)
        client.stop.set()
        client.join(5)
        out["unsigned_client"] = client.out

        def link(path: Path, setup: bool) -> LinkSettings:
            return LinkSettings(
                url="tcp:127.0.0.1:5762", signing_key_file=str(path), signing_setup=setup,
                heartbeat_timeout_s=8.0,
            )  # fmt: skip

        out["b_setup"] = asyncio.run(_connect_outcome(link(b_path, True)))
        out["b_expected"] = asyncio.run(_connect_outcome(link(b_path, False)))
        out["a_expected"] = asyncio.run(_connect_outcome(link(a_path, False)))
        config = gcs_config(tmp, b_path, True, {"heartbeat_timeout_s": 8.0})
        cmd = [sys.executable, "-c", FLY, "fly", "--url", "tcp:127.0.0.1:5762", "--config",
               str(config), "--controller", "pd"]  # fmt: skip
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
        summary = summary_of(tmp)
        out["gcs_fly"] = {k: summary.get(k) for k in ("error", "armed", "landed")}
        out["gcs_fly"]["rc"] = done.returncode
        usb.close()
    finally:
        sitl.stop()
    return out


def main() -> int:
    tmp = Path(tempfile.mkdtemp(prefix="signing-"))
    which = sys.argv[1:] or ["flight", "wrong_key"]
    result: dict[str, Any] = {"scratch": str(tmp)}
    for name in which:
        part = tmp / name
        part.mkdir()
        try:
            result[name] = {"flight": flight, "wrong_key": wrong_key}[name](part)
        except Exception as err:
            result[name] = {"error": f"{type(err).__name__}: {err}"}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
