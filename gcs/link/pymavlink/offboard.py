"""Offboard service of the pymavlink backend: velocity setpoints streamed to the vehicle.

``start`` streams the initial setpoint and then switches to the offboard mode (PX4 OFFBOARD
after ``warmup_s`` of setpoints, since PX4 only accepts it once setpoints flow; ArduPilot
GUIDED at once). While active the newest setpoint is resent so that the vehicle sees at least
``rate_hz``; a setpoint older than ``stale_after_s`` is replaced by zero velocity (the link's own
watchdog). Streaming ends by itself when the vehicle leaves the offboard mode (failsafe, land).
"""

from __future__ import annotations

import asyncio
from typing import Any

from core.mavlink.encodings import (
    TYPE_MASK_VELOCITY,
    TYPE_MASK_VELOCITY_YAW,
    TYPE_MASK_VELOCITY_YAW_RATE,
)
from core.mavlink.frames import flip, yaw_world_to_ned
from gcs.link.api import HOLD, VelocitySetpoint
from gcs.link.connection import MavlinkConnection
from gcs.link.modes import FRAME_LOCAL_NED, Autopilot, mode_name
from gcs.link.offboard_rules import OffboardService, check_setpoint_rate
from gcs.link.pymavlink.action import PymavlinkAction

ENTER_GRACE_S = 1.5  # the vehicle must show the offboard mode this soon after acking it


def velocity_target(conn: MavlinkConnection, sp: VelocitySetpoint, time_boot_ms: int) -> Any:
    """SET_POSITION_TARGET_LOCAL_NED, LOCAL_NED frame, velocity only (+ yaw or yaw rate)."""
    vn, ve, vd = flip(sp.vx_m_s, sp.vy_m_s, sp.vz_m_s)
    mask, yaw, yaw_rate = TYPE_MASK_VELOCITY, 0.0, 0.0
    if sp.yaw_rad is not None:
        mask, yaw = TYPE_MASK_VELOCITY_YAW, yaw_world_to_ned(sp.yaw_rad)
    elif sp.yaw_rate_rad_s is not None:
        mask, yaw_rate = TYPE_MASK_VELOCITY_YAW_RATE, yaw_world_to_ned(sp.yaw_rate_rad_s)
    return conn.mav.set_position_target_local_ned_encode(
        time_boot_ms & 0xFFFFFFFF,
        conn.target_system,
        conn.target_component,
        FRAME_LOCAL_NED,
        mask,
        0.0,
        0.0,
        0.0,
        vn,
        ve,
        vd,
        0.0,
        0.0,
        0.0,
        yaw,
        yaw_rate,
    )


class PymavlinkOffboard(OffboardService):
    """The :class:`gcs.link.api.Offboard` service over a :class:`MavlinkConnection`."""

    def __init__(
        self,
        conn: MavlinkConnection,
        autopilot: Autopilot,
        action: PymavlinkAction,
        *,
        rate_hz: float = 20.0,
        stale_after_s: float = 0.5,
        warmup_s: float = 1.2,
    ) -> None:
        check_setpoint_rate(rate_hz)
        super().__init__(conn.clock, stale_after_s)
        self._conn = conn
        self._autopilot = autopilot
        self._action = action
        self._period_s = 1.0 / rate_hz
        self._warmup_s = warmup_s
        self._t0_s = conn.clock()
        self._setpoint = HOLD
        self._sent_s = -float("inf")
        self._accepted_s: float | None = None  # when the vehicle acked the offboard mode
        self.sent = 0

    def _send(self, sp: VelocitySetpoint) -> None:
        now = self._conn.clock()
        self._conn.send(velocity_target(self._conn, sp, int((now - self._t0_s) * 1000)))
        self._sent_s = now
        self.sent += 1

    async def start(self, initial: VelocitySetpoint = HOLD) -> None:
        """Begin streaming ``initial`` and enter the offboard mode (awaits the mode's ack)."""
        if self.is_active:
            return
        warmup_s = self._warmup_s if self._autopilot is Autopilot.PX4 else 0.0
        # ``initial`` is not stale before the mode switch: date it at the end of the warm-up
        self._setpoint = initial
        self._renew(self._conn.clock() + warmup_s)
        self.left_mode = None
        self._task = asyncio.get_running_loop().create_task(self._stream(), name="offboard")
        self._accepted_s = None
        try:
            await asyncio.sleep(warmup_s)
            await self._action.set_mode("offboard")
        except BaseException:
            await self.halt()
            raise
        self._accepted_s = self._conn.clock()
        self._renew(self._accepted_s)

    async def set_velocity(self, setpoint: VelocitySetpoint) -> None:
        """Send ``setpoint`` now and keep it as the one the stream repeats."""
        self._require_active()
        self._setpoint = setpoint
        self._renew()
        self._send(setpoint)

    async def stop(self) -> None:
        """Stop streaming; PX4 switches to hold, ArduPilot stays in GUIDED at zero velocity."""
        was_active = self.is_active
        await self.halt()
        if not was_active:
            return
        if self._autopilot is Autopilot.PX4:
            await self._action.set_mode("hold")
        else:
            self._send(HOLD)

    async def _stream(self) -> None:
        heartbeats = self._conn.bus.subscribe("HEARTBEAT", 32)
        entered = False
        try:
            while True:
                now = self._conn.clock()
                if now - self._sent_s >= self._period_s * 0.98:
                    self._send(HOLD if self._stale(now) else self._setpoint)
                while not heartbeats.empty():
                    mode = mode_name(self._autopilot, heartbeats.get_nowait().custom_mode)
                    if mode == "offboard":
                        entered = True
                    elif entered or (
                        self._accepted_s is not None and now - self._accepted_s > ENTER_GRACE_S
                    ):
                        self.left_mode = mode  # left it, or never showed it after the ack
                        return
                await asyncio.sleep(max(0.0, self._sent_s + self._period_s - self._conn.clock()))
        finally:
            self._conn.bus.unsubscribe("HEARTBEAT", heartbeats)
