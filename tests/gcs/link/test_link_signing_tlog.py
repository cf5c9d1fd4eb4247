"""MAVLink 2 signing on the link, and the .tlog tee of everything received and sent."""

import asyncio

import pytest
from pymavlink import mavutil

from core.settings import LinkSettings
from gcs.link import connect
from gcs.link.connection import NoHeartbeatError
from gcs.link.signing import SigningKeyError, parse_key
from gcs.link.tlog import TlogWriter
from tests.support.link_peer import TestPeer, mav
from tests.support.ports import free_port

GCS_SYSTEM = LinkSettings().own_system  # the GCS's default MAVLink system id (246)

KEY_HEX = "a1" * 32
KEY = bytes.fromhex(KEY_HEX)


def _settings(port: int, key_hex: str | None) -> LinkSettings:
    return LinkSettings(
        url=f"udpin://127.0.0.1:{port}", heartbeat_timeout_s=1.0, signing_key_hex=key_hex
    )


def test_signed_link_works_and_signs_outgoing() -> None:
    port = free_port()

    async def main() -> None:
        async with await connect(_settings(port, KEY_HEX)) as v:
            await v.action.arm()  # the peer only accepts signed packets too
            assert v.stats.bad_signature == 0

    with TestPeer(f"udpout:127.0.0.1:{port}", key=KEY) as peer:
        asyncio.run(main())
    assert peer.armed
    assert peer.conn.mav.signing.goodsig_count >= 2
    assert peer.conn.mav.signing.badsig_count == 0


@pytest.mark.parametrize(("peer_key", "label"), [(None, "unsigned"), (b"\x07" * 32, "wrong key")])
def test_unsigned_or_wrongly_signed_vehicle_rejected(peer_key: bytes | None, label: str) -> None:
    port = free_port()

    async def main() -> None:
        await connect(_settings(port, KEY_HEX))

    with (
        TestPeer(f"udpout:127.0.0.1:{port}", key=peer_key),
        pytest.raises(NoHeartbeatError, match=r"saw 0 packets; \d+ with a bad signature"),
    ):
        asyncio.run(main())


def test_key_must_be_32_bytes_of_hex() -> None:
    assert parse_key(KEY_HEX) == KEY
    with pytest.raises(SigningKeyError, match="64 hex digits"):
        parse_key("abcd")
    with pytest.raises(SigningKeyError, match="hexadecimal"):
        parse_key("zz" * 32)


def test_tlog_tee_is_readable_by_mavutil(tmp_path) -> None:  # type: ignore[no-untyped-def]
    port = free_port()
    path = tmp_path / "flight.tlog"

    async def main() -> None:
        with TlogWriter(path) as tlog:
            async with await connect(_settings(port, None), tap=tlog.write) as v:
                await v.action.arm()
                peer.send(peer.conn.mav.attitude_encode(42, 0.1, 0.2, 0.3, 0, 0, 0))
                await asyncio.sleep(0.2)

    with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
        asyncio.run(main())
    log = mavutil.mavlink_connection(str(path))
    seen: dict[tuple[str, int], int] = {}
    stamps = []
    while (m := log.recv_match()) is not None:
        key = (m.get_type(), m.get_srcSystem())
        seen[key] = seen.get(key, 0) + 1
        stamps.append(m._timestamp)
    assert seen[("HEARTBEAT", 1)] >= 1  # received from the vehicle
    assert seen[("HEARTBEAT", GCS_SYSTEM)] >= 1  # the GCS's own, sent
    assert seen[("COMMAND_LONG", GCS_SYSTEM)] == 1 and seen[("COMMAND_ACK", 1)] == 1
    assert seen[("ATTITUDE", 1)] == 1
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] < 10.0


def test_tlog_flushes_within_its_period(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Data written before the period elapsed reaches the file at the next write after it."""
    path = tmp_path / "t.tlog"
    m = mav.MAVLink(None, 1, 1)
    packet = bytes(m.heartbeat_encode(2, 12, 0, 0, 4).pack(m))
    w = TlogWriter(path, flush_period_s=0.0)
    w.write(packet, 1.0)
    assert path.stat().st_size == 8 + len(packet)  # on disk before close: a crash keeps it
    assert path.read_bytes()[:8] == (1_000_000).to_bytes(8, "big")
    w.close()
