"""MAVSDK's standard offboard example, as a new user runs it, flies the built-in PX4
personality: arm on the ground, one ``set_velocity_ned``, ``offboard.start()`` at once, climb,
hold, stop offboard, land (mavsdk-python ``examples/offboard_velocity_ned.py``, 4.x asyncio
API). Real PX4 accepts this because OFFBOARD only needs a setpoint younger than COM_OF_LOSS_T
(PX4-Autopilot src/modules/commander/HealthAndArmingChecks/checks/offboardCheck.cpp)."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import VelocityNedYaw
from mavsdk.plugins.telemetry import FlightMode

from tests.support.ports import free_port
from tests.support.sitl_process import first, start_sitl, stop_sitl

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

SPEED = 4.0
CLIMB_M_S = 0.5
CLIMB_S = 3.0


async def example(url: str, speed: float = SPEED, takeoff_ramp_s: float = 0.0) -> dict[str, Any]:
    """The example on the vehicle at ``url``, which runs at ``speed`` x real time. It climbs
    for CLIMB_S after the vehicle's take-off ramp of ``takeoff_ramp_s`` [s] (real PX4: its
    upward velocity limit rises from -g / MPC_Z_VEL_P_ACC over MPC_TKO_RAMP_T, so it crosses
    0 only 2.5 s into the default 3 s; the built-in personality has no ramp)."""

    async def sim_sleep(sim_s: float) -> None:
        await asyncio.sleep(sim_s / speed)

    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        await sdk.add_any_connection(url)
        system = await sdk.first_autopilot(15.0)
        assert system is not None, "mavsdk did not discover the SITL"
        action, offboard, tel = ActionAsync(system), OffboardAsync(system), TelemetryAsync(system)
        await action.arm()
        await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        await offboard.start()  # at once: no warm-up stream
        mode = await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5.0)
        await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, -CLIMB_M_S, 0.0))
        await sim_sleep(takeoff_ramp_s + CLIMB_S)
        climbed_m = -(await tel.position_velocity_ned()).position.down_m
        await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        await sim_sleep(1.0)
        await offboard.stop()
        await action.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 30.0)
        return {"mode": mode, "climbed_m": climbed_m}


@pytest.mark.slow
def test_mavsdk_offboard_example_flies_the_px4_personality() -> None:
    port = free_port()
    proc = start_sitl(["--url", f"udpout://127.0.0.1:{port}", "--speed", str(SPEED)])
    try:
        result = asyncio.run(asyncio.wait_for(example(f"udpin://0.0.0.0:{port}"), 90.0))
    finally:
        log = stop_sitl(proc)
    assert proc.returncode == 0, log
    assert result["mode"] == FlightMode.OFFBOARD
    # climbing at 0.5 m/s for 3 s (minus the spin-up): clearly off the ground
    assert 0.6 < result["climbed_m"] < CLIMB_M_S * CLIMB_S + 0.3, result
