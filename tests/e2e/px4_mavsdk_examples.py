"""Run inside a loopback-only namespace (the test starts it with ``unshare -n``): MAVSDK's three
standard examples, as a new user runs them, against real PX4 SITL firmware on
``sitl --px4-sim --start-firmware`` (PX4's API link, UDP 14540), one after the other, each with
its own Mavsdk instance as the examples have:

- telemetry (mavsdk-python ``examples/telemetry.py``): the first position, in-air state, flight
  mode, battery and health from the Telemetry plugin;
- takeoff and land (``examples/takeoff_and_land.py``): wait for health, arm, ``takeoff()``
  (PX4's Takeoff mode to MIS_TAKEOFF_ALT), 10 s, ``land()``, until disarmed;
- offboard velocity (``examples/offboard_velocity_ned.py``): the routine of
  ``tests/e2e/test_mavsdk_offboard_example.py``, its climb timed from the end of PX4's
  take-off ramp (MPC_TKO_RAMP_T).

The altimeter fault is off (``altimeter.fault.name: none``): the examples check the API, not the
ground effect (with the fault on the barometer PX4's take-off can fail on the floor, see
docs/px4-firmware.md). Prints one JSON line with what each example saw, or its error."""

from __future__ import annotations

import asyncio
import contextlib
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from tests.e2e.test_mavsdk_offboard_example import example as offboard_example  # noqa: E402
from tests.support.sitl_process import end_process, first  # noqa: E402

URL = "udpin://0.0.0.0:14540"
NO_FAULT = "altimeter:\n  fault:\n    name: none\n"
PX4_TAKEOFF_RAMP_S = 3.0
"""MPC_TKO_RAMP_T [s], PX4's default (src/modules/mc_pos_control/multicopter_takeoff_land_params
.yaml; sitl/data/px4-bebop.params keeps it): the offboard climb starts after it
(src/modules/mc_pos_control/Takeoff/Takeoff.cpp)."""


@contextlib.asynccontextmanager
async def autopilot() -> AsyncIterator[Any]:
    """A fresh Mavsdk instance on PX4's API link and the autopilot it discovers."""
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        await sdk.add_any_connection(URL)
        system = await sdk.first_autopilot(30.0)
        if system is None:
            raise RuntimeError("mavsdk did not discover PX4 on 14540")
        yield system


async def telemetry_example() -> dict[str, Any]:
    async with autopilot() as system:
        tel = TelemetryAsync(system)
        pos = await first(tel.subscribe_position(), lambda p: True, 30.0)
        in_air = await first(tel.subscribe_in_air(), lambda a: True, 10.0)
        mode = await first(tel.subscribe_flight_mode(), lambda m: True, 10.0)
        battery = await first(tel.subscribe_battery(), lambda b: True, 10.0)
        healthy = await first(tel.subscribe_health_all_ok(), lambda ok: ok, 60.0)
        return {
            "lat_deg": pos.latitude_deg, "lon_deg": pos.longitude_deg,
            "relative_alt_m": pos.relative_altitude_m, "in_air": in_air, "mode": mode.name,
            "battery_remaining": battery.remaining_percent, "health_all_ok": healthy,
        }  # fmt: skip


async def takeoff_and_land_example() -> dict[str, Any]:
    async with autopilot() as system:
        action, tel = ActionAsync(system), TelemetryAsync(system)
        await first(tel.subscribe_health_all_ok(), lambda ok: ok, 60.0)
        await action.arm()
        await action.takeoff()
        await asyncio.sleep(10.0)
        alt = (await first(tel.subscribe_position(), lambda p: True, 5.0)).relative_altitude_m
        await action.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 40.0)
        return {"altitude_after_10_s_m": alt, "disarmed": True}


async def run_all() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, routine, timeout_s in (
        ("telemetry", telemetry_example, 120.0),
        ("takeoff_and_land", takeoff_and_land_example, 120.0),
        ("offboard_velocity", lambda: offboard_example(URL, 1.0, PX4_TAKEOFF_RAMP_S), 120.0),
    ):
        try:
            out[name] = await asyncio.wait_for(routine(), timeout_s)
        except Exception as err:  # reported in the JSON: the test shows it
            out[name] = {"error": f"{type(err).__name__}: {err}"}
    if "mode" in out["offboard_velocity"]:
        out["offboard_velocity"]["mode"] = out["offboard_velocity"]["mode"].name
    return out


def main() -> int:
    scratch = Path(tempfile.mkdtemp(prefix="px4-mavsdk-examples-"))
    config = scratch / "no-fault.yaml"
    config.write_text(NO_FAULT)
    log_path = scratch / "physics.log"
    physics = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--px4-sim", "--start-firmware", "--seed", "1",
         "--config", str(config), "--camera-url", "udpout://127.0.0.1:14561",
         "--run-dir", str(scratch)],
        cwd=ROOT, stdout=log_path.open("wb"), stderr=subprocess.STDOUT,
    )  # fmt: skip
    result: dict[str, Any] = {"scratch": str(scratch)}
    try:
        deadline = time.monotonic() + 120
        while "FIRMWARE READY" not in log_path.read_text(errors="replace"):
            if physics.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("firmware did not start: " + log_path.read_text()[-800:])
            time.sleep(0.2)
        result.update(asyncio.run(run_all()))
    except Exception as err:
        result["error"] = f"{type(err).__name__}: {err}"
    finally:
        end_process(physics)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
