"""mavsdk-python 4.x (unmodified, from PyPI) flies the ``sitl`` process like a PX4 vehicle:
connect, arm, take off, offboard velocity for 10 s, land. Real UDP on loopback; the SITL runs
as a subprocess at a speed factor, and the test measures time in simulation time (the IMU
timestamps the vehicle sends), so the check does not depend on how loaded this machine is."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.autopilot import Autopilot
from mavsdk.plugins.offboard import VelocityNedYaw
from mavsdk.plugins.telemetry import FlightMode, LandedState

from tests.support.ports import free_port
from tests.support.sitl_process import first, start_sitl, stop_sitl

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

SPEED = 5.0
"""Speed factor: mavsdk's own timeouts (command retries, 20 Hz setpoints) are wall time and
cope with 5x; 10 s of offboard flight then takes 2 s."""
VELOCITY_NED = (0.3, -0.2, 0.0)
FLIGHT_S = 10.0
SETTLE_S = 5.0
"""Before measuring: the vehicle's horizontal velocity PI overshoots by ~5% after a step and
takes several seconds to settle (its integrator), which is the vehicle's, not the link's."""


async def sim_sleep(sim_s: float) -> None:
    await asyncio.sleep(sim_s / SPEED)


async def sample(tel: TelemetryAsync) -> tuple[float, Any]:
    """(simulation time [s] from HIGHRES_IMU, position) read back to back."""
    imu = await tel.imu()
    pv = await tel.position_velocity_ned()
    return imu.timestamp_us * 1e-6, pv.position


async def fly(port: int) -> dict[str, Any]:
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://0.0.0.0:{port}")
        system = await sdk.first_autopilot(15.0)
        assert system is not None, "mavsdk did not discover the SITL"
        assert await system.is_connected()
        assert await system.autopilot_type() == Autopilot.PX4
        action, offboard = ActionAsync(system), OffboardAsync(system)
        tel = TelemetryAsync(system)
        await action.arm()
        await action.takeoff()
        await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 20.0)
        assert await tel.in_air()
        await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        await sim_sleep(1.5)  # PX4 wants the stream > 1 s before OFFBOARD
        await offboard.start()
        await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 10.0)
        await offboard.set_velocity_ned(VelocityNedYaw(*VELOCITY_NED, 0.0))
        await sim_sleep(SETTLE_S)
        t0, p0 = await sample(tel)
        await sim_sleep(FLIGHT_S)
        t1, p1 = await sample(tel)
        await offboard.stop()
        await action.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 30.0)
        landed = await tel.landed_state()
        return {"t0": t0, "p0": p0, "t1": t1, "p1": p1, "landed": landed}


@pytest.mark.slow
def test_mavsdk_flies_the_sitl_with_offboard_velocity() -> None:
    port = free_port()
    proc = start_sitl(["--url", f"udpout://127.0.0.1:{port}", "--speed", str(SPEED)])
    try:
        result = asyncio.run(asyncio.wait_for(fly(port), 90.0))
    finally:
        log = stop_sitl(proc)
    assert proc.returncode == 0, log
    dt = result["t1"] - result["t0"]
    assert dt == pytest.approx(FLIGHT_S, rel=0.5)  # the flight itself is measured, not assumed
    p0, p1 = result["p0"], result["p1"]
    moved = (p1.north_m - p0.north_m, p1.east_m - p0.east_m, p1.down_m - p0.down_m)
    expected = tuple(v * dt for v in VELOCITY_NED)
    for got, want in zip(moved, expected, strict=True):
        assert got == pytest.approx(want, abs=0.05 + 0.02 * abs(want)), (moved, expected, dt)
    assert result["landed"] == LandedState.ON_GROUND
