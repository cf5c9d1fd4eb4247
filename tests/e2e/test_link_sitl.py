"""End to end: the link's Vehicle facade flies the real SITL subprocess over loopback UDP.

Arm, take off, offboard velocity setpoints at 20 Hz (climb 0.3 m/s), land - with the pymavlink
backend on the PX4 and ArduPilot personalities and the mavsdk backend on PX4. The SITL runs at
2x real time to keep the test short (its failsafes count simulated time).
"""

import asyncio
import contextlib
import subprocess
import sys
import time
from pathlib import Path

import pytest

from core.settings import LinkSettings
from gcs.link import connect
from gcs.link.api import LandedState, Vehicle, VelocitySetpoint
from tests.support.paths import PROJECT_ROOT
from tests.support.ports import free_port

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

SPEED = 2.0
CLIMB_M_S = 0.3
CLIMB_REAL_S = 1.0  # = 2 s simulated -> 0.6 m
SITL = [sys.executable, "-m", "sitl"]


async def _wait(pred, timeout_s: float, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.02)


async def _fly(v: Vehicle, personality: str) -> dict[str, float]:
    state: dict[str, object] = {"z": None, "landed": None}

    async def watch_alt() -> None:
        async for a in v.telemetry.altitude("local_position"):
            state["z"] = a.altitude_m

    async def watch_landed() -> None:
        async for s in v.telemetry.landed_state():
            state["landed"] = s

    tasks = [asyncio.create_task(watch_alt()), asyncio.create_task(watch_landed())]
    try:
        if personality == "ardupilot":
            await v.action.set_mode("offboard")  # GUIDED before arming, as ArduCopter wants
        await v.action.arm()
        await v.action.takeoff(1.0)
        await _wait(lambda: state["z"] is not None and state["z"] > 0.9, 10.0, "take-off")
        await v.offboard.start()
        z0, t0 = float(state["z"]), time.monotonic()  # type: ignore[arg-type]
        n, next_s = 0, t0
        while time.monotonic() - t0 < CLIMB_REAL_S:  # the app's 20 Hz setpoint loop
            await v.offboard.set_velocity(VelocitySetpoint(vz_m_s=CLIMB_M_S))
            n += 1
            next_s += 0.05
            await asyncio.sleep(max(0.0, next_s - time.monotonic()))
        rate_hz = n / (time.monotonic() - t0)
        climbed = float(state["z"]) - z0  # type: ignore[arg-type]
        await v.action.land()
        await _wait(lambda: state["landed"] is LandedState.ON_GROUND, 10.0, "landing")
        return {"climbed_m": climbed, "rate_hz": rate_hz, "z_landed_m": float(state["z"])}
    finally:
        for t in tasks:
            t.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await t


@pytest.mark.slow
@pytest.mark.parametrize(
    ("backend", "personality"),
    [("pymavlink", "px4"), ("pymavlink", "ardupilot"), ("mavsdk", "px4")],
)
def test_fly_sitl(backend: str, personality: str, tmp_path: Path) -> None:
    port = free_port()
    log = (tmp_path / "sitl.log").open("w")
    proc = subprocess.Popen(
        [
            *SITL,
            "--url",
            f"udpout://127.0.0.1:{port}",
            "--personality",
            personality,
            "--speed",
            str(SPEED),
            "--no-camera",
            "--seed",
            "1",
            "--log-level",
            "WARNING",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        cwd=PROJECT_ROOT,
    )

    async def main() -> dict[str, float]:
        s = LinkSettings(url=f"udpin://127.0.0.1:{port}", backend=backend, heartbeat_timeout_s=15)
        async with await connect(s) as v:
            assert v.autopilot.name == {"px4": "PX4", "ardupilot": "ARDUPILOT"}[personality]
            result = await _fly(v, personality)
            assert v.stats.malformed == 0
            return result

    try:
        r = asyncio.run(main())
    finally:
        proc.terminate()
        proc.wait(10)
        log.close()
    expected = CLIMB_M_S * CLIMB_REAL_S * SPEED
    print(f"{backend}/{personality}: {r}")
    assert r["climbed_m"] == pytest.approx(expected, abs=0.25), r
    assert r["rate_hz"] >= 19.5, r
    assert r["z_landed_m"] < 0.3, r
