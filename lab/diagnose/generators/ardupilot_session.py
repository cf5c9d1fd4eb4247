"""One ArduCopter SITL session on the firmware's OWN multicopter physics (``--model quad``,
libraries/SITL/SIM_Multicopter.cpp + SIM_Frame.cpp), run inside a loopback-only network
namespace: boot, then per flight GUIDED, arm, take off, hold each height, LAND, disarm. The
firmware writes one DataFlash log per flight (LOG_FILE_DSRMROT); the session prints one JSON
line: the log paths in flight order, or an error.

Run: ``unshare -n bash -c 'ip link set lo up && exec "$@"' bash python -m
lab.diagnose.generators.ardupilot_session SPEC.json`` (``ardupilot_sitl_cases`` does it).
SPEC: firmware, workdir, frame (SIM_Frame model overrides), params (firmware parameters),
flights [[heights_m...], ...], hold_s, speedup, seed, baro (script-driven SIM_BARO_GLITCH:
{"mode": "ge_bias"|"episodes", ...}, optional), rotor_radius_m; json_config (optional): fly on
the PROJECT's physics instead (``sitl --ardupilot-json --config FILE``, the firmware with
``--model JSON:127.0.0.1``), the frame then unused.
"""

from __future__ import annotations

import json
import math
import random
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink import mavutil

HOME_ALT_M = 488.0
HOME = f"47.397742,8.545594,{HOME_ALT_M},0"
GUIDED = 4
LAND = 9
POSITION_ONLY = 0b110111111000
"""SET_POSITION_TARGET_LOCAL_NED type mask: position x, y, z only."""
LOG_PARAMS = {
    "LOG_BACKEND_TYPE": 1,  # file
    "LOG_DISARMED": 0,
    "LOG_FILE_DSRMROT": 1,  # a new log per arming
    "LOG_BITMASK": 176126 | 1 << 0,  # Copter default + ATTITUDE_FAST (ATT, RATE per loop)
}
SIM_STATE_INTERVAL_US = 20_000
"""SIM_STATE at 50 Hz of firmware time."""
SETTLE_S = 12.0
"""Firmware time at rest, disarmed and without a glitch, between two flights."""
BOOT_TIMEOUT_S = 120.0
"""Wall-clock limits (the firmware runs faster than real time but a busy machine slows it)."""


class Session:
    """MAVLink to the firmware (tcp:5760); time is the firmware's boot time."""

    def __init__(self, conn: Any) -> None:
        self.conn = conn
        self.boot_s = 0.0
        self.true_z_m = 0.0
        """The simulator's true height above home (SIM_STATE)."""

    def pump(self, timeout_s: float = 0.05) -> Any:
        m = self.conn.recv_match(blocking=True, timeout=timeout_s)
        if m is not None and hasattr(m, "time_boot_ms"):
            self.boot_s = max(self.boot_s, m.time_boot_ms * 1e-3)
        if m is not None and m.get_type() == "SIM_STATE":
            self.true_z_m = float(m.alt) - HOME_ALT_M
        return m

    def wait(self, cond: Callable[[Any], bool], wall_s: float, what: str) -> Any:
        deadline = time.monotonic() + wall_s
        while time.monotonic() < deadline:
            m = self.pump()
            if m is not None and cond(m):
                return m
        raise TimeoutError(f"no {what} within {wall_s:.0f} s")

    def sleep_sim(self, seconds: float, every: Callable[[], None] | None = None) -> None:
        """Wait ``seconds`` of firmware time, calling ``every`` at ~5 Hz of firmware time."""
        end = self.boot_s + seconds
        last = -1.0
        deadline = time.monotonic() + 20.0 + 10.0 * seconds
        while self.boot_s < end:
            self.pump()
            if every is not None and self.boot_s - last >= 0.2:
                last = self.boot_s
                every()
            if time.monotonic() > deadline:
                raise TimeoutError("firmware time stopped advancing")

    def set_param(self, name: str, value: float) -> None:
        self.conn.mav.param_set_send(1, 1, name.encode(), float(value), 9)

    def target(self, z_up_m: float) -> None:
        self.conn.mav.set_position_target_local_ned_send(
            0, 1, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED, POSITION_ONLY,
            0.0, 0.0, -z_up_m, 0, 0, 0, 0, 0, 0, 0, 0,
        )  # fmt: skip


class BaroScript:
    """Height-dependent SIM_BARO_GLITCH set by the script (ArduPilot's SITL has no ground
    effect on its barometer): ``ge_bias`` A exp(-(z/r)/d); ``episodes`` Poisson onsets at
    rate_hz exp(-(z/r)/2), each +-magnitude for 0.3-1.0 s."""

    def __init__(self, spec: dict[str, Any], rotor_radius_m: float, seed: int) -> None:
        self.spec, self.r, self.rng = spec, rotor_radius_m, random.Random(seed)
        self.episode_end = -1.0
        self.episode_m = 0.0
        self.last = math.nan

    def value(self, t: float, z_m: float) -> float:
        zr = max(z_m, 0.0) / self.r
        if self.spec["mode"] == "ge_bias":
            return self.spec["amplitude_m"] * math.exp(-zr / self.spec["decay_z_over_r"])
        if (
            t >= self.episode_end
            and self.rng.random() < self.spec["rate_hz"] * math.exp(-zr / 2) * 0.2
        ):
            self.episode_end = t + self.rng.uniform(0.3, 1.0)
            self.episode_m = self.spec["magnitude_m"] * self.rng.uniform(0.5, 1.0)
            self.episode_m *= self.rng.choice((-1.0, 1.0))
        return self.episode_m if t < self.episode_end else 0.0


def ticked_disarm(m: Any, tick: Callable[[], None]) -> bool:
    """Run ``tick`` on every message; True on the autopilot's disarmed HEARTBEAT."""
    tick()
    return bool(
        m.get_type() == "HEARTBEAT"
        and m.get_srcComponent() == 1
        and not m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    )


def fly_session(spec: dict[str, Any]) -> list[str]:
    work = Path(spec["workdir"])
    work.mkdir(parents=True, exist_ok=True)
    frame = work / "frame.json"
    frame.write_text(json.dumps(spec["frame"]), encoding="utf-8")
    params = work / "session.parm"
    merged = {**LOG_PARAMS, **spec["params"]}
    params.write_text("".join(f"{k} {v}\n" for k, v in merged.items()), encoding="utf-8")
    defaults = [str(p) for p in spec.get("defaults", [])] + [str(params)]
    physics = None
    # SIM_Frame loads a frame file by a path relative to the working directory (an absolute
    # one fails to load); no overrides: the built-in default model
    model = f"quad:{frame.name}" if spec["frame"] else "quad"
    if spec.get("json_config"):
        physics = subprocess.Popen(
            [sys.executable, "-m", "sitl", "--ardupilot-json", "--config", spec["json_config"],
             "--seed", str(spec["seed"]), "--no-camera", "--camera-url", "none", "--home", HOME],
            cwd=Path(__file__).resolve().parents[3], stdout=(work / "physics.log").open("wb"),
            stderr=subprocess.STDOUT,
        )  # fmt: skip
        model = "JSON:127.0.0.1"
    fw = subprocess.Popen(
        [spec["firmware"], "--model", model, "--defaults", ",".join(defaults),
         "-I0", "-w", "--home", HOME, "--speedup", str(spec["speedup"])],
        cwd=work, stdout=(work / "firmware.log").open("wb"), stderr=subprocess.STDOUT,
    )  # fmt: skip
    try:
        time.sleep(1.0)
        conn = mavutil.mavlink_connection("tcp:127.0.0.1:5760", source_system=255, retries=60)
        s = Session(conn)
        s.wait(lambda m: m.get_type() == "HEARTBEAT", 60, "heartbeat")
        conn.mav.request_data_stream_send(1, 1, mavutil.mavlink.MAV_DATA_STREAM_ALL, 20, 1)
        # ArduCopter streams no SIM_STATE (no stream list of ArduCopter/GCS_MAVLink_Copter.cpp
        # holds it): ask for it, the true height the barometer glitch follows
        conn.mav.command_long_send(
            1, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
            mavutil.mavlink.MAVLINK_MSG_ID_SIM_STATE, SIM_STATE_INTERVAL_US, 0, 0, 0, 0, 0,
        )  # fmt: skip
        s.wait(lambda m: m.get_type() == "SIM_STATE", 60, "SIM_STATE (true height)")
        baro = (
            BaroScript(spec["baro"], spec["rotor_radius_m"], spec["seed"])
            if spec.get("baro")
            else None
        )

        def tick() -> None:
            if baro is None:
                return
            v = round(baro.value(s.boot_s, s.true_z_m), 3)
            if v != baro.last:
                s.set_param("SIM_BARO_GLITCH", v)
                baro.last = v

        for heights in spec["flights"]:
            deadline = time.monotonic() + BOOT_TIMEOUT_S
            while True:  # EKF and GPS ready: arming succeeds
                conn.set_mode(GUIDED)
                conn.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                ack = s.wait(
                    lambda m: m.get_type() == "COMMAND_ACK" and m.command == 400, 10, "arm ack"
                )
                if ack.result == 0:
                    break
                if time.monotonic() > deadline:
                    raise TimeoutError("firmware never armed")
                s.sleep_sim(1.0)
            conn.mav.command_long_send(1, 1, 22, 0, 0, 0, 0, 0, 0, 0, heights[0])
            s.sleep_sim(4.0 + heights[0] * 2.0, tick)
            for h in heights:

                def hold(h: float = h) -> None:
                    s.target(h)
                    tick()

                s.sleep_sim(spec["hold_s"], hold)
            conn.set_mode(LAND)
            s.wait(lambda m: ticked_disarm(m, tick), 240, "disarm after landing")
            if baro is not None:
                s.set_param("SIM_BARO_GLITCH", 0.0)
                baro.last = 0.0
            # the EKF's height settles back from the glitch before the next flight's log
            # starts (its first second at rest is the heights' datum)
            s.sleep_sim(SETTLE_S)
        conn.close()
    finally:
        for proc in (fw, physics):
            if proc is not None:
                proc.terminate()
                proc.wait(10)
    logs = sorted((work / "logs").glob("0*.BIN"))
    return [str(p) for p in logs[-len(spec["flights"]) :]]


def main() -> int:
    spec = json.loads(Path(sys.argv[1]).read_text(encoding="utf-8"))
    try:
        print(json.dumps({"logs": fly_session(spec)}))
    except (TimeoutError, OSError) as err:
        print(json.dumps({"error": str(err)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
