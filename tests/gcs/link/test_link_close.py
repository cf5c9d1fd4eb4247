"""``await MavlinkConnection.close()`` returns only once the socket is really closed: the same
port can be bound again at once (real loopback sockets)."""

import asyncio
import socket

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.connection import MavlinkConnection
from tests.support.link_peer import TestPeer
from tests.support.ports import free_port

IDS = {"target_system": 1, "target_component": 1, "own_system": 255, "own_component": 190}
ROUNDS = 20


def test_udpin_port_can_be_bound_right_after_close() -> None:
    port = free_port()

    async def main() -> int:
        rebound = 0
        for _ in range(ROUNDS):
            conn = await MavlinkConnection.open(f"udpin://127.0.0.1:{port}", **IDS)
            await conn.close()
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.bind(("127.0.0.1", port))  # EADDRINUSE if the old socket were still open
            rebound += 1
        return rebound

    assert asyncio.run(main()) == ROUNDS


def test_reopening_the_same_udpin_url_while_the_vehicle_sends() -> None:
    """Close and reopen the GCS endpoint under traffic; each new one hears the vehicle."""
    port = free_port()

    async def main() -> list[bool]:
        heard = []
        with TestPeer(f"udpout:127.0.0.1:{port}"):
            for _ in range(ROUNDS):
                conn = await MavlinkConnection.open(f"udpin://127.0.0.1:{port}", **IDS)
                try:
                    await conn.wait_heartbeat(3.0)
                    heard.append(True)
                finally:
                    await conn.close()
        return heard

    assert asyncio.run(main()) == [True] * ROUNDS


def test_close_is_idempotent_and_stops_sending() -> None:
    port = free_port()

    async def main() -> tuple[bool, bool]:
        conn = await MavlinkConnection.open(f"udpout://127.0.0.1:{port}", **IDS)
        sent_before = conn.send(conn.mav.heartbeat_encode(6, 8, 0, 0, 4))
        await conn.close()
        await conn.close()
        return sent_before, conn.send(conn.mav.heartbeat_encode(6, 8, 0, 0, 4))

    assert asyncio.run(main()) == (True, False)


def test_tcpin_close_ends_the_vehicle_connection_before_returning() -> None:
    """The accepted TCP connection is closed when close() returns (the vehicle reads EOF
    without waiting) and the port takes a new GCS endpoint at once."""
    port = free_port(socket.SOCK_STREAM)

    async def main() -> list[bool]:
        ended = []
        for _ in range(5):
            conn = await MavlinkConnection.open(f"tcpin://127.0.0.1:{port}", **IDS)
            with socket.create_connection(("127.0.0.1", port)) as vehicle:
                vehicle.sendall(_vehicle_heartbeat())
                await conn.wait_heartbeat(3.0)
                await conn.close()
                vehicle.setblocking(False)
                ended.append(_stream_ended(vehicle))
        return ended

    assert asyncio.run(main()) == [True] * 5


def _vehicle_heartbeat() -> bytes:
    m = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    return bytes(m.heartbeat_encode(2, 12, 0, 0, 4).pack(m))


def _stream_ended(sock: socket.socket) -> bool:
    """Read what is queued (the GCS's heartbeats) without waiting: True at EOF, False if the
    GCS side is still open."""
    try:
        while sock.recv(65536):
            pass
    except BlockingIOError:
        return False
    return True
