"""The GCS heartbeat: HEARTBEAT(MAV_TYPE_GCS) at 1 Hz, so the vehicle knows a GCS is there."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

HEARTBEAT_PERIOD_S = 1.0


def gcs_heartbeat(mav: mavlink.MAVLink) -> Any:
    """The HEARTBEAT a ground station sends (no autopilot, active)."""
    return mav.heartbeat_encode(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
    )


async def run_heartbeat(
    send: Callable[[Any], object], mav: mavlink.MAVLink, period_s: float = HEARTBEAT_PERIOD_S
) -> None:
    """Send the GCS heartbeat every ``period_s`` until cancelled (first one immediately)."""
    loop = asyncio.get_running_loop()
    next_s = loop.time()
    while True:
        send(gcs_heartbeat(mav))
        next_s += period_s
        await asyncio.sleep(max(0.0, next_s - loop.time()))
