"""Setup service of the mavsdk backend: stream rates, one-shot requests and the EKF origin as
MavlinkDirect messages."""

from __future__ import annotations

import asyncio
import json
import time

from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.plugins.mavlink_direct import MavlinkMessage
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.api import (
    CommandDenied,
    CommandTimeout,
)
from gcs.link.mavsdk.direct import json_fields
from gcs.link.pymavlink.commands import command_name, result_name
from gcs.link.pymavlink.setup import message_id


class MavsdkSetup:
    """The :class:`gcs.link.api.Setup` service over MavlinkDirect (PX4: no data-stream groups)."""

    def __init__(self, direct: MavlinkDirectAsync, target: tuple[int, int]) -> None:
        self._direct, self._target = direct, target

    async def _command(self, command: int, *params: float) -> None:
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        fields = {
            "target_system": self._target[0],
            "target_component": self._target[1],
            "command": command,
            "confirmation": 0,
            **{f"param{i + 1}": v for i, v in enumerate(p)},
        }
        ack = await self._direct.send_command(
            MavlinkMessage(
                "COMMAND_LONG", 0, 0, self._target[0], self._target[1], json.dumps(fields)
            )
        )
        name = command_name(command)
        result = json_fields(ack).get("result") if ack is not None else None
        if result is None:
            raise CommandTimeout(
                f"{name}: no COMMAND_ACK", command=name, result=None, status_text=None
            )
        if result != mavlink.MAV_RESULT_ACCEPTED:
            raise CommandDenied.refused(name, result_name(result), None)

    async def set_message_interval(self, name: str, rate_hz: float) -> None:
        interval_us = -1.0 if rate_hz <= 0.0 else 1e6 / rate_hz
        await self._command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, message_id(name), interval_us)

    async def request_message(self, name: str) -> None:
        await self._command(mavlink.MAV_CMD_REQUEST_MESSAGE, message_id(name))

    def request_data_stream(self, name: str, rate_hz: float) -> bool:
        return False  # ArduPilot's stream groups: the mavsdk backend flies PX4 only

    def set_gps_global_origin(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        fields = {
            "target_system": self._target[0],
            "latitude": round(lat_deg * 1e7),
            "longitude": round(lon_deg * 1e7),
            "altitude": round(alt_amsl_m * 1000.0),
            "time_usec": int(time.time() * 1e6),
        }
        msg = MavlinkMessage("SET_GPS_GLOBAL_ORIGIN", 0, 0, self._target[0], 0, json.dumps(fields))
        asyncio.get_running_loop().create_task(self._direct.send_message(msg))

    async def get_param(self, name: str) -> float:
        raise CommandDenied(
            f"parameter read of {name}: not available on the mavsdk backend",
            command=f"PARAM_REQUEST_READ {name}",
            result="UNSUPPORTED",
            status_text=None,
        )
