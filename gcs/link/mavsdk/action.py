"""Action service of the mavsdk backend: arm, disarm, take off, land (mavsdk's Action plugin)
and set mode (DO_SET_MODE over MavlinkDirect with the numbers of ``modes.py``)."""

from __future__ import annotations

import asyncio
import json
from collections import deque
from collections.abc import Callable
from typing import Any

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.plugins.action import ActionError, ActionResult
from mavsdk.plugins.mavlink_direct import MavlinkMessage
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.api import (
    CommandDenied,
    CommandTimeout,
)
from gcs.link.mavsdk.direct import json_fields
from gcs.link.modes import Autopilot, mode_command_params
from gcs.link.pymavlink.commands import STATUSTEXT_GRACE_S, command_name, result_name


class MavsdkAction:
    """The :class:`gcs.link.api.Action` service on mavsdk's Action plugin (+ MavlinkDirect for
    DO_SET_MODE with the numbers of ``modes.py``)."""

    def __init__(
        self,
        action: ActionAsync,
        direct: MavlinkDirectAsync,
        target: tuple[int, int],
        texts: deque[tuple[float, str]],
        clock: Callable[[], float],
    ) -> None:
        self._action, self._direct, self._target = action, direct, target
        self._texts, self._clock = texts, clock

    async def _quote(self, since_s: float) -> str | None:
        deadline = self._clock() + STATUSTEXT_GRACE_S
        while True:
            recent = [text for t, text in self._texts if t >= since_s]
            if recent or self._clock() >= deadline:
                return recent[-1] if recent else None
            await asyncio.sleep(0.02)

    async def _run(self, name: str, call: Callable[[], Any]) -> None:
        t0 = self._clock()
        try:
            await call()
        except ActionError as err:
            text = await self._quote(t0)
            cls = CommandTimeout if err.result == ActionResult.TIMEOUT else CommandDenied
            raise cls.refused(name, err.result.name, text) from None

    async def arm(self) -> None:
        await self._run("arm", self._action.arm)

    async def disarm(self) -> None:
        await self._run("disarm", self._action.disarm)

    async def takeoff(self, altitude_m: float) -> None:
        if not altitude_m > 0.0:
            raise ValueError(f"take-off altitude must be > 0 m, got {altitude_m}")
        await self._run(
            "set_takeoff_altitude", lambda: self._action.set_takeoff_altitude(altitude_m)
        )
        await self._run("takeoff", self._action.takeoff)

    async def land(self) -> None:
        await self._run("land", self._action.land)

    async def set_mode(self, name: str) -> None:
        p1, p2, p3 = mode_command_params(Autopilot.PX4, name)
        fields = {
            "target_system": self._target[0],
            "target_component": self._target[1],
            "command": mavlink.MAV_CMD_DO_SET_MODE,
            "confirmation": 0,
            "param1": p1,
            "param2": p2,
            "param3": p3,
            "param4": 0,
            "param5": 0,
            "param6": 0,
            "param7": 0,
        }
        t0 = self._clock()
        ack = await self._direct.send_command(
            MavlinkMessage(
                "COMMAND_LONG", 0, 0, self._target[0], self._target[1], json.dumps(fields)
            )
        )
        cmd = command_name(mavlink.MAV_CMD_DO_SET_MODE)
        result = json_fields(ack).get("result") if ack is not None else None
        if result is None:
            raise CommandTimeout(
                f"{cmd}: no COMMAND_ACK from system {self._target[0]}",
                command=cmd,
                result=None,
                status_text=await self._quote(t0),
            )
        if result != mavlink.MAV_RESULT_ACCEPTED:
            raise CommandDenied.refused(cmd, result_name(result), await self._quote(t0))
