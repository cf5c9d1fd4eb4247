"""Offboard service of the mavsdk backend on mavsdk's Offboard plugin (which resends the newest
setpoint at 20 Hz by itself)."""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Callable

from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.plugins.offboard import OffboardError as MavsdkOffboardError
from mavsdk.plugins.offboard import OffboardResult, VelocityBodyYawspeed, VelocityNedYaw

from core.mavlink.frames import flip, yaw_world_to_ned
from gcs.link.api import HOLD, OffboardError, VelocitySetpoint
from gcs.link.offboard_rules import OffboardService

RESEND_S = 0.1
"""Period of setting the first setpoint again during the warm-up [s, wall]."""
START_ATTEMPTS = 2
"""Starts tried when mavsdk had stopped resending just before (NO_SETPOINT_SET)."""


class MavsdkOffboard(OffboardService):
    """The :class:`gcs.link.api.Offboard` service on mavsdk's Offboard plugin."""

    def __init__(
        self,
        offboard: OffboardAsync,
        yaw_rad: Callable[[], float],
        mode: Callable[[], str],
        clock: Callable[[], float],
        *,
        last_text: Callable[[], str | None],
        stale_after_s: float = 0.5,
        warmup_s: float = 1.2,
    ) -> None:
        super().__init__(clock, stale_after_s)
        self._o, self._yaw_rad, self._mode = offboard, yaw_rad, mode
        self._last_text = last_text
        self._warmup_s = warmup_s
        self._hold_yaw_rad = 0.0

    async def _send(self, sp: VelocitySetpoint) -> None:
        """World z-up setpoint -> mavsdk NED (absolute yaw) or body (yaw rate) velocity."""
        vn, ve, vd = flip(sp.vx_m_s, sp.vy_m_s, sp.vz_m_s)
        if sp.yaw_rate_rad_s is None:
            yaw_world = self._hold_yaw_rad if sp.yaw_rad is None else sp.yaw_rad
            await self._o.set_velocity_ned(
                VelocityNedYaw(vn, ve, vd, math.degrees(yaw_world_to_ned(yaw_world)))
            )
            return
        psi = yaw_world_to_ned(self._yaw_rad())  # NED heading: rotate north/east into forward/right
        fwd = math.cos(psi) * vn + math.sin(psi) * ve
        right = -math.sin(psi) * vn + math.cos(psi) * ve
        await self._o.set_velocity_body(
            VelocityBodyYawspeed(fwd, right, vd, math.degrees(yaw_world_to_ned(sp.yaw_rate_rad_s)))
        )

    async def start(self, initial: VelocitySetpoint = HOLD) -> None:
        if self.is_active:
            return
        self._hold_yaw_rad, self.left_mode = self._yaw_rad(), None
        # PX4 wants setpoints flowing before OFFBOARD, and mavsdk resends the newest one at
        # 20 Hz - until a heartbeat shows another mode more than 3 s after its last start
        # (mavsdk offboard_impl.cpp, process_heartbeat): then it stops, and start() says
        # NO_SETPOINT_SET. So the setpoint is set again all through the warm-up, and once
        # more for a start that met such a heartbeat.
        loop = asyncio.get_running_loop()
        warm_until = loop.time() + self._warmup_s
        while loop.time() < warm_until:
            await self._send(initial)
            await asyncio.sleep(RESEND_S)
        for attempt in range(START_ATTEMPTS):
            await self._send(initial)
            try:
                await self._o.start()
                break
            except MavsdkOffboardError as err:
                no_setpoint = err.result == OffboardResult.NO_SETPOINT_SET
                if no_setpoint and attempt + 1 < START_ATTEMPTS:
                    continue
                text = self._last_text()
                said = f" (vehicle said: {text!r})" if text else ""
                raise OffboardError(f"offboard start refused: {err.result.name}{said}") from None
        self._renew()
        self._task = asyncio.get_running_loop().create_task(self._watch(), name="offboard-watch")

    async def set_velocity(self, setpoint: VelocitySetpoint) -> None:
        self._require_active()
        self._renew()
        await self._send(setpoint)

    async def stop(self) -> None:
        was_active = self.is_active
        await self.halt()
        if was_active:
            with contextlib.suppress(MavsdkOffboardError):
                await self._o.stop()  # mavsdk switches PX4 to hold

    async def _watch(self) -> None:
        entered, stale_sent = False, False
        while True:
            await asyncio.sleep(0.05)
            mode = self._mode()
            if mode == "offboard":
                entered = True
            elif entered:
                self.left_mode = mode
                return
            stale = self._stale(self._clock())
            if stale and not stale_sent:
                await self._send(HOLD)
            stale_sent = stale
