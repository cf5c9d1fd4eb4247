"""The MAVLink command protocol: COMMAND_LONG, resent until COMMAND_ACK, with typed failures.

A failed ack raises :class:`CommandDenied` quoting the STATUSTEXT the vehicle sent with it (the
newest one since the command was first sent, waiting up to ``STATUSTEXT_GRACE_S`` after the ack
for a reason that arrives just after it). IN_PROGRESS acks stop the resends and keep waiting.
"""

from __future__ import annotations

import asyncio
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.api import CommandDenied, CommandTimeout
from gcs.link.bus import DropOldestQueue
from gcs.link.connection import MavlinkConnection
from gcs.link.messages import status_text

STATUSTEXT_GRACE_S = 0.2


def command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


def result_name(result: int) -> str:
    entry = mavlink.enums["MAV_RESULT"].get(result)
    return entry.name if entry is not None else f"MAV_RESULT {result}"


def _latest_text(q: DropOldestQueue) -> str | None:
    text = None
    while not q.empty():
        text = status_text(q.get_nowait()).text
    return text


async def send_command(
    conn: MavlinkConnection,
    command: int,
    params: tuple[float, ...] = (),
    *,
    timeout_s: float = 1.0,
    retries: int = 3,
    in_progress_timeout_s: float = 10.0,
) -> Any:
    """Send COMMAND_LONG ``command`` to the target and return its ACCEPTED COMMAND_ACK.

    ``params`` are param1..param7 (missing ones are 0). Each try waits ``timeout_s``; after
    ``retries`` resends a :class:`CommandTimeout` is raised.
    """
    p = [float(x) for x in params] + [0.0] * (7 - len(params))
    if len(p) != 7:
        raise ValueError(f"a command has at most 7 params, got {len(params)}")
    name = command_name(command)
    acks = conn.bus.subscribe("COMMAND_ACK", 8)
    texts = conn.bus.subscribe("STATUSTEXT", 8)
    try:
        ack = await _exchange(conn, command, p, acks, timeout_s, retries, in_progress_timeout_s)
        if ack is None:
            text = _latest_text(texts)
            raise CommandTimeout(
                f"{name}: no COMMAND_ACK from system {conn.target_system} after {retries + 1} "
                f"tries of {timeout_s:.1f} s" + (f" (vehicle said: {text!r})" if text else ""),
                command=name,
                result=None,
                status_text=text,
            )
        if ack.result == mavlink.MAV_RESULT_ACCEPTED:
            return ack
        text = _latest_text(texts)
        if text is None:
            try:
                text = status_text(await asyncio.wait_for(texts.get(), STATUSTEXT_GRACE_S)).text
            except TimeoutError:
                text = None
        raise CommandDenied.refused(name, result_name(ack.result), text)
    finally:
        conn.bus.unsubscribe("COMMAND_ACK", acks)
        conn.bus.unsubscribe("STATUSTEXT", texts)


def _for_us(conn: MavlinkConnection, ack: Any, command: int) -> bool:
    if ack.command != command:
        return False
    # MAVLink 1 acks have no target fields (they read 0): accept those as ours
    return ack.target_system in (0, conn.mav.srcSystem) and ack.target_component in (
        0,
        conn.mav.srcComponent,
    )


async def _exchange(
    conn: MavlinkConnection,
    command: int,
    p: list[float],
    acks: DropOldestQueue,
    timeout_s: float,
    retries: int,
    in_progress_timeout_s: float,
) -> Any | None:
    loop = asyncio.get_running_loop()
    for confirmation in range(retries + 1):
        conn.send(
            conn.mav.command_long_encode(
                conn.target_system, conn.target_component, command, confirmation, *p
            )
        )
        deadline = loop.time() + timeout_s
        while (left := deadline - loop.time()) > 0:
            try:
                ack = await asyncio.wait_for(acks.get(), left)
            except TimeoutError:
                break
            if not _for_us(conn, ack, command):
                continue
            if ack.result != mavlink.MAV_RESULT_IN_PROGRESS:
                return ack
            deadline = loop.time() + in_progress_timeout_s
    return None
