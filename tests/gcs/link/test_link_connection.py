"""The connection over real loopback sockets: target filter, robustness, heartbeat errors."""

import asyncio
import os
import random
import socket

import pytest

from core.mavlink.urls import LinkUrlError
from gcs.link.connection import MavlinkConnection, NoHeartbeatError
from gcs.link.transport import TransportError
from tests.support.link_peer import TestPeer, mav
from tests.support.ports import free_port

IDS = {"target_system": 1, "target_component": 1, "own_system": 255, "own_component": 190}


def test_heartbeat_received_and_gcs_heartbeat_sent() -> None:
    port = free_port()

    async def main() -> tuple[int, object]:
        conn = await MavlinkConnection.open(f"udpin://127.0.0.1:{port}", **IDS)
        with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
            hb = await conn.wait_heartbeat(3.0)
            await asyncio.sleep(1.3)  # the GCS heartbeat is 1 Hz: expect 2 by now
            n = peer.received["HEARTBEAT"]
        await conn.close()
        return n, hb

    n, hb = asyncio.run(main())
    assert hb.autopilot == mav.MAV_AUTOPILOT_PX4
    assert 2 <= n <= 3


def test_no_heartbeat_error_says_nothing_seen() -> None:
    port = free_port()

    async def main() -> None:
        conn = await MavlinkConnection.open(f"udpin://127.0.0.1:{port}", **IDS)
        try:
            await conn.wait_heartbeat(0.3)
        finally:
            await conn.close()

    with pytest.raises(NoHeartbeatError) as err:
        asyncio.run(main())
    assert str(err.value) == (
        f"no HEARTBEAT from system 1 component 1 on udpin://127.0.0.1:{port}"
        " within 0.3 s; saw 0 packets"
    )


def test_no_heartbeat_error_names_the_other_systems() -> None:
    port = free_port()

    async def main() -> None:
        conn = await MavlinkConnection.open(f"udpin://127.0.0.1:{port}", **IDS)
        try:
            with TestPeer(f"udpout:127.0.0.1:{port}", system=42):
                await conn.wait_heartbeat(0.5)
        finally:
            await conn.close()

    with pytest.raises(NoHeartbeatError, match="heartbeats from system 42 component 1 only"):
        asyncio.run(main())


def test_only_target_obeyed_spoof_and_garbage_counted() -> None:
    """Other systems and components (even from the vehicle's own address), a spoofed system 1
    from another port, garbage, bad-CRC and truncated datagrams: all counted, none reaches the
    bus, and the link keeps working."""
    port = free_port()
    dest = ("127.0.0.1", port)

    async def main() -> tuple[MavlinkConnection, list[int]]:
        conn = await MavlinkConnection.open(f"udpin://127.0.0.1:{port}", **IDS)
        q = conn.bus.subscribe("ATTITUDE", 64)
        with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
            await conn.wait_heartbeat(3.0)
            peer.send(peer.conn.mav.attitude_encode(1, 0.1, 0, 0, 0, 0, 0))
            sock = peer.conn.port  # the vehicle's own socket: passes the address check
            for sysid, compid in ((7, 1), (1, 2)):
                other = mav.MAVLink(None, sysid, compid)
                sock.sendto(other.attitude_encode(2, 0.9, 0, 0, 0, 0, 0).pack(other), dest)
            good = peer.conn.mav.attitude_encode(3, 0.3, 0, 0, 0, 0, 0).pack(peer.conn.mav)
            bad_crc = bytearray(good)
            bad_crc[-1] ^= 0xFF
            for junk in (random.Random(0).randbytes(40), bytes(bad_crc), good[:10]):
                sock.sendto(junk, dest)
            with TestPeer(f"udpout:127.0.0.1:{port}") as spoof:  # system 1, another port
                spoof.send(spoof.conn.mav.attitude_encode(5, 0.9, 0, 0, 0, 0, 0))
                await asyncio.sleep(0.3)
            peer.send(peer.conn.mav.attitude_encode(4, 0.4, 0, 0, 0, 0, 0))
            await asyncio.sleep(0.2)
        seen = []
        while not q.empty():
            seen.append(q.get_nowait().time_boot_ms)
        await conn.close()
        return conn, seen

    conn, seen = asyncio.run(main())
    st = conn.stats
    assert seen == [1, 4]
    assert st.ignored[(7, 1)] == 1 and st.ignored[(1, 2)] == 1
    assert st.foreign_address >= 2  # the spoofer's heartbeat(s) and attitude
    assert st.malformed >= 3  # random bytes, bad CRC, truncated packet


def test_udpout_and_tcp_transports() -> None:
    """udpout (GCS sends first, vehicle answers) and tcpout/tcpin carry heartbeats both ways."""

    async def over(gcs_url: str, peer_url: str) -> int:
        conn = await MavlinkConnection.open(gcs_url, **IDS)
        try:
            with TestPeer(peer_url) as peer:
                await conn.wait_heartbeat(3.0)
                await asyncio.sleep(1.1)
                return peer.received["HEARTBEAT"]
        finally:
            await conn.close()

    async def tcp_client_side() -> int:
        port = free_port(socket.SOCK_STREAM)
        with TestPeer(f"tcpin:127.0.0.1:{port}") as peer:
            conn = await MavlinkConnection.open(f"tcpout://127.0.0.1:{port}", **IDS)
            try:
                await conn.wait_heartbeat(3.0)
                await asyncio.sleep(1.1)
                return peer.received["HEARTBEAT"]
            finally:
                await conn.close()

    udp_port = free_port()
    tcp_port = free_port(socket.SOCK_STREAM)
    assert asyncio.run(over(f"udpout://127.0.0.1:{udp_port}", f"udpin:127.0.0.1:{udp_port}")) >= 1
    assert asyncio.run(over(f"tcpin://127.0.0.1:{tcp_port}", f"tcp:127.0.0.1:{tcp_port}")) >= 1
    assert asyncio.run(tcp_client_side()) >= 1


def test_serial_over_a_pty() -> None:
    """A pty pair stands in for a serial cable: the peer writes raw MAVLink on the master side."""
    master, slave = os.openpty()
    slave_path = os.ttyname(slave)
    peer_mav = mav.MAVLink(None, 1, 1)

    async def main() -> tuple[object, bytes]:
        conn = await MavlinkConnection.open(f"serial://{slave_path}:115200", **IDS)
        try:
            os.write(master, peer_mav.heartbeat_encode(2, 12, 0, 0, 4).pack(peer_mav))
            hb = await conn.wait_heartbeat(2.0)
            await asyncio.sleep(0.05)
            got = os.read(master, 4096)  # the GCS heartbeat sent at open
            return hb, got
        finally:
            await conn.close()

    try:
        hb, got = asyncio.run(main())
    finally:
        os.close(master)
        os.close(slave)
    assert hb.get_srcSystem() == 1
    parsed = mav.MAVLink(None).parse_buffer(got)
    assert parsed and parsed[0].get_type() == "HEARTBEAT" and parsed[0].type == mav.MAV_TYPE_GCS


def test_open_errors_name_the_url() -> None:
    async def main(url: str) -> None:
        await MavlinkConnection.open(url, **IDS)

    with pytest.raises(TransportError, match="cannot open serial:///dev/nonexistent-tty:57600"):
        asyncio.run(main("serial:///dev/nonexistent-tty:57600"))
    with pytest.raises(LinkUrlError, match="baud 12345 not supported"):  # when parsing the URL
        asyncio.run(main("serial:///dev/null:12345"))
    port = free_port(socket.SOCK_STREAM)
    with pytest.raises(TransportError, match=f"cannot open tcpout://127.0.0.1:{port}"):
        asyncio.run(main(f"tcpout://127.0.0.1:{port}"))
