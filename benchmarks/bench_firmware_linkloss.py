"""Link loss between ``gcs fly`` and real ArduCopter SITL firmware, through the project's chaos
proxy: what the firmware's own failsafes (GUID_TIMEOUT, FS_GCS) and the GCS's safety guard do
during a 2 s and a 10 s loss in the hold of bebop-hover, and where the vehicle ends.

Per loss, inside a loopback-only network namespace (the script re-executes itself under
``unshare -n``): ``sitl --ardupilot-json`` (the project's physics, camera + truth on their own
link, which the loss does not touch), ``arducopter --model JSON:127.0.0.1`` with MAVLink on
``--serial0 udpclient`` to the proxy, the chaos proxy (in this process) forwarding to
``gcs fly --url udpin://... --camera-url ... --arm --controller pd``. The loss starts
``--after`` seconds after the first velocity setpoint reached the firmware (mid-hold) and
blacks out both directions (ChaosProxy.black_out).

Measured from the flight's .tlog (the camera link keeps the truth flowing during the loss):
the firmware's modes and STATUSTEXTs after the loss began, the guard's events, the true height
and horizontal drift during the loss; and from a second link to the firmware (SERIAL1,
tcp:5762, not through the proxy, as a system FS_GCS does not count) its modes, armed flag and
altitude until ``AFTER_GCS_S`` after ``gcs fly`` exited: the end state (landed / holding).

Usage (GEBRIDGE_ARDUCOPTER=path/to/arducopter):
    python benchmarks/bench_firmware_linkloss.py --losses 2,10 --json linkloss.json
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from lab.chaos.proxy import TO_VEHICLE, ChaosProxy  # noqa: E402
from lab.chaos.spec import ChaosSpec  # noqa: E402

ENV_FIRMWARE = "GEBRIDGE_ARDUCOPTER"
ENV_INSIDE = "GEBRIDGE_NETNS"
SETPOINT_ID = 84  # SET_POSITION_TARGET_LOCAL_NED
CAMERA_SEND = "udpout://127.0.0.1:14561"
CAMERA_LISTEN = "udpin://0.0.0.0:14561"
PROXY_PORT, GCS_PORT = 14570, 14571
AFTER_GCS_S = 20.0  # keep watching the firmware this long after gcs fly exited
LINKLOSS_PARAMS = (
    "MAV_GCS_SYSID 246\n"  # FS_GCS watches this GCS (gcs fly's default id)
    "FS_GCS_ENABLE 5\n"  # GCS failsafe: land
    "FS_GCS_TIMEOUT 5\n"
    "GUID_TIMEOUT 3\n"
)
COPTER_MODES = {0: "STABILIZE", 2: "ALT_HOLD", 4: "GUIDED", 5: "LOITER", 6: "RTL", 9: "LAND",
                17: "BRAKE"}  # fmt: skip


def msg_id(datagram: bytes) -> int | None:
    """Message id of a datagram's first MAVLink 2 frame (None for MAVLink 1 / garbage)."""
    if len(datagram) > 9 and datagram[0] == 0xFD:
        return int.from_bytes(datagram[7:10], "little")
    return None


class LossTrigger:
    """Starts the blackout ``after_s`` (wall) after the first setpoint went to the vehicle."""

    def __init__(self, proxy_box: list[ChaosProxy], after_s: float, loss_s: float) -> None:
        self.proxy_box, self.after_s, self.loss_s = proxy_box, after_s, loss_s
        self.first_setpoint_wall_s: float | None = None
        self.loss_unix_s: float | None = None

    def observe(self, direction: str, data: bytes, t_s: float) -> None:
        first = self.first_setpoint_wall_s is None
        if first and direction == TO_VEHICLE and msg_id(data) == SETPOINT_ID:
            self.first_setpoint_wall_s = time.monotonic()

    async def run(self) -> None:
        while self.first_setpoint_wall_s is None:
            await asyncio.sleep(0.1)
        await asyncio.sleep(max(0.0, self.first_setpoint_wall_s + self.after_s - time.monotonic()))
        self.proxy_box[0].black_out(self.loss_s)
        self.loss_unix_s = time.time()


class FirmwareObserver:
    """A second link to the firmware (its SERIAL1, tcp:5762, as system 250: not MAV_GCS_SYSID,
    so FS_GCS is not fed) recording mode, armed flag, relative altitude and STATUSTEXT, also
    after ``gcs fly`` has exited: what the firmware's own failsafes do in the end."""

    def __init__(self, url: str = "tcp:127.0.0.1:5762") -> None:
        self.url = url
        self.modes: list[tuple[float, str, bool]] = []  # (unix s, mode, armed) on change
        self.texts: list[tuple[float, str]] = []
        self.alt: list[tuple[float, float]] = []  # (unix s, relative altitude [m])
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)

    def _run(self) -> None:
        from pymavlink import mavutil

        conn = None
        while conn is None and not self._stop.is_set():
            try:
                conn = mavutil.mavlink_connection(self.url, source_system=250, autoreconnect=True)
            except OSError:
                time.sleep(0.5)
        asked = 0.0
        last = None
        while not self._stop.is_set():
            if time.monotonic() - asked > 5.0:
                conn.mav.request_data_stream_send(1, 1, 6, 4, 1)  # POSITION at 4 Hz, this link
                asked = time.monotonic()
            m = conn.recv_match(blocking=True, timeout=0.2)
            if m is None or m.get_srcSystem() != 1 or m.get_srcComponent() != 1:
                continue
            kind, now = m.get_type(), time.time()
            if kind == "HEARTBEAT":
                state = (COPTER_MODES.get(m.custom_mode, str(m.custom_mode)),
                         bool(m.base_mode & 128))  # fmt: skip
                if state != last:
                    last = state
                    self.modes.append((now, *state))
            elif kind == "STATUSTEXT":
                self.texts.append((now, m.text))
            elif kind == "GLOBAL_POSITION_INT":
                self.alt.append((now, m.relative_alt * 1e-3))
        conn.close()

    def summary(self, t0_unix_s: float) -> dict[str, Any]:
        end = self.modes[-1] if self.modes else None
        since = t0_unix_s - 1.0
        modes = [(round(t - t0_unix_s, 2), m, a) for t, m, a in self.modes if t >= since]
        texts = [(round(t - t0_unix_s, 2), x) for t, x in self.texts if t >= since]
        return {
            "firmware_modes": modes,
            "firmware_texts": texts,
            "end_mode": end[1] if end else None,
            "end_armed": end[2] if end else None,
            "end_relative_alt_m": round(self.alt[-1][1], 3) if self.alt else None,
        }


def analyse(tlog: Path, loss_unix_s: float, loss_s: float) -> dict[str, Any]:
    """Firmware modes, STATUSTEXTs and truth from the flight's .tlog, from the loss on."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    modes: list[tuple[float, str]] = []
    texts: list[tuple[float, str]] = []
    truth: list[tuple[float, float, float, float]] = []  # (t, lat, lon, alt)
    last_mode = None
    home_alt = None
    while (m := log.recv_match()) is not None:
        t = m._timestamp - loss_unix_s
        kind, src = m.get_type(), (m.get_srcSystem(), m.get_srcComponent())
        if kind == "HOME_POSITION":
            home_alt = m.altitude * 1e-3
        if src == (1, 1) and kind == "HEARTBEAT" and m.custom_mode != last_mode:
            last_mode = m.custom_mode
            modes.append((round(t, 2), COPTER_MODES.get(m.custom_mode, str(m.custom_mode))))
        elif src == (1, 1) and kind == "STATUSTEXT" and t > -1.0:
            texts.append((round(t, 2), m.text))
        elif kind == "SIM_STATE":
            truth.append((t, m.lat_int * 1e-7, m.lon_int * 1e-7, m.alt))
    during = [x for x in truth if 0.0 <= x[0] <= loss_s]
    base_alt = home_alt if home_alt is not None else (truth[0][3] if truth else math.nan)
    out: dict[str, Any] = {
        "modes_after_loss": [x for x in modes if x[0] > -1.0],
        "texts_after_loss": texts,
    }
    if during:
        lat0, lon0 = during[0][1], during[0][2]
        drift = [math.hypot((la - lat0) * 111_320.0,
                            (lo - lon0) * 111_320.0 * math.cos(math.radians(lat0)))
                 for _, la, lo, _ in during]  # fmt: skip
        out["height_during_loss_m"] = [round(min(a for *_, a in during) - base_alt, 3),
                                       round(max(a for *_, a in during) - base_alt, 3)]  # fmt: skip
        out["drift_during_loss_m"] = round(max(drift), 3)
    if truth:
        out["final_height_m"] = round(truth[-1][3] - base_alt, 3)
    return out


async def one_loss(firmware: Path, loss_s: float, after_s: float, out: Path, seed: int) -> dict:
    import bench_firmware as bf  # i13a's runner helpers (physics config, home)

    out.mkdir(parents=True, exist_ok=True)
    extra = out / "linkloss.parm"
    extra.write_text(LINKLOSS_PARAMS)
    logs = {n: (out / f"{n}.log").open("wb") for n in ("firmware", "physics", "gcs")}
    procs: list[subprocess.Popen[bytes]] = []
    box: list[ChaosProxy] = []
    trigger = LossTrigger(box, after_s, loss_s)
    observer = FirmwareObserver()
    proxy = await ChaosProxy.start(
        ChaosSpec(), seed, ("127.0.0.1", PROXY_PORT), ("127.0.0.1", GCS_PORT),
        observers=[trigger.observe],
    )  # fmt: skip
    box.append(proxy)
    run_json = out / "fly.json"
    try:
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "sitl", "--ardupilot-json", "--config",
             str(bf.physics_config(out, seed)), "--seed", str(seed), "--camera-url", CAMERA_SEND,
             "--home", bf.home_arg()],
            cwd=ROOT, stdout=logs["physics"], stderr=subprocess.STDOUT))  # fmt: skip
        scratch = out / "firmware"
        scratch.mkdir(exist_ok=True)
        procs.append(subprocess.Popen(
            [str(firmware), "--model", "JSON:127.0.0.1", "--defaults", f"{bf.PARAMS},{extra}",
             "-I0", "-w", "--home", bf.home_arg(),
             "--serial0", f"udpclient:127.0.0.1:{PROXY_PORT}"],
            cwd=scratch, stdout=logs["firmware"], stderr=subprocess.STDOUT))  # fmt: skip
        gcs = subprocess.Popen(
            [sys.executable, "-c", bf.GCS_MAIN, "fly", "--controller", "pd", "--seed", str(seed),
             "--rerun", "off", "--json", str(run_json), "--arm",
             "--url", f"udpin://127.0.0.1:{GCS_PORT}", "--camera-url", CAMERA_LISTEN,
             "--config", str(bf.GCS_CONFIG)],
            cwd=ROOT, stdout=logs["gcs"], stderr=subprocess.STDOUT)  # fmt: skip
        procs.append(gcs)
        observer.start()
        watcher = asyncio.create_task(trigger.run())
        deadline = time.monotonic() + 400.0
        while gcs.poll() is None and time.monotonic() < deadline:
            await asyncio.sleep(0.5)
        watcher.cancel()
        await asyncio.sleep(AFTER_GCS_S)  # the firmware's own failsafes, with no GCS left
    finally:
        observer.stop()
        for p in reversed(procs):
            bf.stop(p)
        await proxy.close()
        for f in logs.values():
            f.close()
    fly = bf.fly_json(run_json)
    result: dict[str, Any] = {
        "loss_s": loss_s,
        "loss_started": trigger.loss_unix_s is not None,
        "gcs_error": fly.get("error"),
        "gcs_landed": fly.get("landed"),
        "guard_events": [e for e in fly.get("events", []) if "guard" in e or "land" in e],
        "proxy": {d: s.as_dict() for d, s in proxy.stats.items()},
    }
    tlog = (fly.get("files") or {}).get("tlog")
    if tlog and trigger.loss_unix_s is not None:
        result.update(analyse(ROOT / tlog, trigger.loss_unix_s, loss_s))
        result.update(observer.summary(trigger.loss_unix_s))
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--losses", default="2,10", help="loss durations [s], comma separated")
    ap.add_argument("--after", type=float, default=14.0, help="s after the first setpoint")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_firmware_linkloss")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    firmware = os.environ.get(ENV_FIRMWARE)
    if not firmware:
        print(f"{ENV_FIRMWARE} is not set (the arducopter SITL binary): nothing flown")
        return 0
    if not os.environ.get(ENV_INSIDE):
        import bench_firmware as bf

        bf.reexec_in_namespace()
    results = []
    for loss in (float(x) for x in args.losses.split(",")):
        r = asyncio.run(one_loss(Path(firmware), loss, args.after, args.out / f"loss{loss:g}",
                                 args.seed))  # fmt: skip
        results.append(r)
        print(json.dumps(r, indent=1), flush=True)
    if args.json:
        args.json.write_text(json.dumps({"runs": results}, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
