"""The MAVLink parameter protocol: PARAM_SET / PARAM_REQUEST_READ resent until PARAM_VALUE."""

from __future__ import annotations

import asyncio
import math
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.api import CommandDenied, CommandTimeout
from gcs.link.connection import MavlinkConnection


def _name(msg: Any) -> str:
    pid = msg.param_id
    return (pid if isinstance(pid, str) else pid.decode("ascii", "replace")).rstrip("\x00")


def _check_name(name: str) -> None:
    if len(name) > 16:
        raise ValueError(f"parameter names have at most 16 characters: {name!r}")


async def _exchange(
    conn: MavlinkConnection,
    name: str,
    request: Any,
    command: str,
    *,
    timeout_s: float,
    retries: int,
) -> float:
    """Send ``request`` (up to ``retries`` + 1 times, ``timeout_s`` apart) until a PARAM_VALUE
    for ``name`` arrives; return its value. CommandTimeout when none comes."""
    q = conn.bus.subscribe("PARAM_VALUE", 32)
    loop = asyncio.get_running_loop()
    try:
        for _ in range(retries + 1):
            conn.send(request)
            deadline = loop.time() + timeout_s
            while (left := deadline - loop.time()) > 0:
                try:
                    msg = await asyncio.wait_for(q.get(), left)
                except TimeoutError:
                    break
                if _name(msg) == name:
                    return float(msg.param_value)
        raise CommandTimeout(
            f"{command}: no PARAM_VALUE from system {conn.target_system} "
            "(does the vehicle have this parameter?)",
            command=command,
            result=None,
            status_text=None,
        )
    finally:
        conn.bus.unsubscribe("PARAM_VALUE", q)


async def set_param(
    conn: MavlinkConnection, name: str, value: float, *, timeout_s: float = 1.0, retries: int = 2
) -> float:
    """Set REAL32 parameter ``name`` on the target; return the value the vehicle echoes.

    Raise :class:`CommandTimeout` when the vehicle never echoes it (e.g. no such parameter) and
    :class:`CommandDenied` when it echoes a different value (it refused or clamped it).
    """
    _check_name(name)
    command = f"PARAM_SET {name}"
    request = conn.mav.param_set_encode(
        conn.target_system,
        conn.target_component,
        name.encode("ascii"),
        float(value),
        mavlink.MAV_PARAM_TYPE_REAL32,
    )
    echoed = await _exchange(conn, name, request, command, timeout_s=timeout_s, retries=retries)
    if not math.isclose(echoed, value, rel_tol=1e-6, abs_tol=1e-6):
        raise CommandDenied(
            f"PARAM_SET {name}={value}: vehicle kept {echoed}",
            command=command,
            result="REFUSED",
            status_text=None,
        )
    return echoed


async def get_param(
    conn: MavlinkConnection, name: str, *, timeout_s: float = 1.0, retries: int = 2
) -> float:
    """Read parameter ``name`` (PARAM_REQUEST_READ until its PARAM_VALUE); the value as the
    vehicle sends it (c_cast: integers as floats). CommandTimeout when it has no such parameter."""
    _check_name(name)
    request = conn.mav.param_request_read_encode(
        conn.target_system, conn.target_component, name.encode("ascii"), -1
    )
    return await _exchange(
        conn, name, request, f"PARAM_REQUEST_READ {name}", timeout_s=timeout_s, retries=retries
    )
