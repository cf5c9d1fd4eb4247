"""Action service of the pymavlink backend: arm, disarm, take off, land, set mode.

Every call awaits the vehicle's COMMAND_ACK (see ``commands.py``). Autopilot semantics:
PX4 takes off to MIS_TAKEOFF_ALT (set first) in AUTO.TAKEOFF; ArduPilot Copter takes off
from GUIDED (switched to first) with the altitude in param7.
"""

from __future__ import annotations

import math
from collections.abc import Awaitable, Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.connection import MavlinkConnection
from gcs.link.modes import Autopilot, mode_command_params, mode_name
from gcs.link.pymavlink.commands import send_command
from gcs.link.pymavlink.params import set_param

PX4_TAKEOFF_ALT_PARAM = "MIS_TAKEOFF_ALT"


class PymavlinkAction:
    """The :class:`gcs.link.api.Action` service over a :class:`MavlinkConnection`."""

    def __init__(
        self, conn: MavlinkConnection, autopilot: Autopilot, timeout_s: float = 1.0
    ) -> None:
        self._conn = conn
        self._autopilot = autopilot
        self._timeout_s = timeout_s
        # set by the vehicle: ends offboard streaming once the vehicle accepted another mode
        self.on_left_offboard: Callable[[], Awaitable[None]] | None = None

    async def _left_offboard(self) -> None:
        if self.on_left_offboard is not None:
            await self.on_left_offboard()

    async def _command(self, command: int, *params: float) -> None:
        await send_command(self._conn, command, params, timeout_s=self._timeout_s)

    def _current_mode(self) -> str | None:
        """Neutral mode name from the newest HEARTBEAT, None before any."""
        hb = self._conn.bus.latest("HEARTBEAT")
        return None if hb is None else mode_name(self._autopilot, hb.custom_mode)

    async def arm(self) -> None:
        await self._command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)

    async def disarm(self) -> None:
        await self._command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
        await self._left_offboard()

    async def set_mode(self, name: str) -> None:
        await self._command(
            mavlink.MAV_CMD_DO_SET_MODE, *mode_command_params(self._autopilot, name)
        )
        if name != "offboard":
            await self._left_offboard()

    async def takeoff(self, altitude_m: float) -> None:
        """Climb to ``altitude_m`` [m] above the take-off point."""
        if not altitude_m > 0.0:
            raise ValueError(f"take-off altitude must be > 0 m, got {altitude_m}")
        nan = math.nan
        if self._autopilot is Autopilot.PX4:
            await set_param(
                self._conn, PX4_TAKEOFF_ALT_PARAM, altitude_m, timeout_s=self._timeout_s
            )
            await self._command(mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 0.0, nan, nan, nan, nan)
            await self._left_offboard()  # PX4 flies the take-off in AUTO.TAKEOFF
            return
        if self._current_mode() != "offboard":
            await self.set_mode("offboard")  # GUIDED
        await self._command(mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 0.0, nan, 0.0, 0.0, altitude_m)

    async def land(self) -> None:
        """Land where the vehicle is (PX4 AUTO.LAND, ArduPilot LAND)."""
        nan = math.nan
        await self._command(mavlink.MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0, nan, nan, nan, 0.0)
        await self._left_offboard()
