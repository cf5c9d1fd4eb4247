"""The MAVLink parameter protocol, write side: PARAM_SET resent until the PARAM_VALUE echo."""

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


async def set_param(
    conn: MavlinkConnection, name: str, value: float, *, timeout_s: float = 1.0, retries: int = 2
) -> float:
    """Set REAL32 parameter ``name`` on the target; return the value the vehicle echoes.

    Raise :class:`CommandTimeout` when the vehicle never echoes it (e.g. no such parameter) and
    :class:`CommandDenied` when it echoes a different value (it refused or clamped it).
    """
    if len(name) > 16:
        raise ValueError(f"parameter names have at most 16 characters: {name!r}")
    q = conn.bus.subscribe("PARAM_VALUE", 32)
    loop = asyncio.get_running_loop()
    try:
        for _ in range(retries + 1):
            conn.send(
                conn.mav.param_set_encode(
                    conn.target_system,
                    conn.target_component,
                    name.encode("ascii"),
                    float(value),
                    mavlink.MAV_PARAM_TYPE_REAL32,
                )
            )
            deadline = loop.time() + timeout_s
            while (left := deadline - loop.time()) > 0:
                try:
                    msg = await asyncio.wait_for(q.get(), left)
                except TimeoutError:
                    break
                if _name(msg) != name:
                    continue
                if not math.isclose(msg.param_value, value, rel_tol=1e-6, abs_tol=1e-6):
                    raise CommandDenied(
                        f"PARAM_SET {name}={value}: vehicle kept {msg.param_value}",
                        command=f"PARAM_SET {name}",
                        result="REFUSED",
                        status_text=None,
                    )
                return float(msg.param_value)
        raise CommandTimeout(
            f"PARAM_SET {name}: no PARAM_VALUE echo from system "
            f"{conn.target_system} (does the vehicle have this parameter?)",
            command=f"PARAM_SET {name}",
            result=None,
            status_text=None,
        )
    finally:
        conn.bus.unsubscribe("PARAM_VALUE", q)


async def get_param(
    conn: MavlinkConnection, name: str, *, timeout_s: float = 1.0, retries: int = 2
) -> float:
    """Read parameter ``name`` (PARAM_REQUEST_READ until its PARAM_VALUE); the value as the
    vehicle sends it (c_cast: integers as floats). CommandTimeout when it has no such parameter."""
    if len(name) > 16:
        raise ValueError(f"parameter names have at most 16 characters: {name!r}")
    q = conn.bus.subscribe("PARAM_VALUE", 32)
    loop = asyncio.get_running_loop()
    try:
        for _ in range(retries + 1):
            conn.send(
                conn.mav.param_request_read_encode(
                    conn.target_system, conn.target_component, name.encode("ascii"), -1
                )
            )
            deadline = loop.time() + timeout_s
            while (left := deadline - loop.time()) > 0:
                try:
                    msg = await asyncio.wait_for(q.get(), left)
                except TimeoutError:
                    break
                if _name(msg) == name:
                    return float(msg.param_value)
        raise CommandTimeout(
            f"PARAM_REQUEST_READ {name}: no PARAM_VALUE from system {conn.target_system}",
            command=f"PARAM_REQUEST_READ {name}",
            result=None,
            status_text=None,
        )
    finally:
        conn.bus.unsubscribe("PARAM_VALUE", q)
