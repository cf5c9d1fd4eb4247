"""Messages read late are stamped with their arrival (the kernel's receive stamp), and the
vehicle clock extrapolates from that arrival: a ground station whose loop stalled does not
believe the backlog it then reads is fresh (issue 23: the chaos flight's guard was late under
load because the clock lagged the vehicle by the socket backlog)."""

from __future__ import annotations

import asyncio
import time

from gcs.app.vehicle_clock import VehicleClock
from gcs.link.connection import MavlinkConnection
from tests.support.link_peer import TestPeer
from tests.support.ports import free_port

IDS = {"target_system": 1, "target_component": 1, "own_system": 255, "own_component": 190}
STALL_S = 0.3


def test_a_message_read_after_a_loop_stall_keeps_its_arrival_time() -> None:
    port = free_port()

    async def main() -> tuple[float, float, float]:
        conn = await MavlinkConnection.open(f"udpin://127.0.0.1:{port}", **IDS)
        try:
            with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
                await conn.wait_heartbeat(3.0)
                sent = time.monotonic()
                peer.send(peer.conn.mav.statustext_encode(6, b"sent before the stall"))
                time.sleep(STALL_S)  # the loop is busy (a long SLAM step): nothing is read
                read = time.monotonic()
                for _ in range(100):
                    await asyncio.sleep(0.01)
                    msg = conn.bus.latest("STATUSTEXT")
                    if msg is not None:
                        return sent, read, msg.rx_time_s
                raise AssertionError("the text sent before the stall never arrived")
        finally:
            await conn.close()

    sent, read, rx = asyncio.run(main())
    assert sent <= rx < sent + 0.1, (sent, rx)  # its arrival, not the read after the stall
    assert rx < read - 0.5 * STALL_S


def test_the_clock_extrapolates_from_the_arrival_not_the_reading() -> None:
    clock = VehicleClock(rate=2.0)
    arrived = time.monotonic() - STALL_S  # the sample waited STALL_S in the socket
    clock.observe(10.0, arrived)
    now = clock.now()
    assert now >= 10.0 + 2.0 * STALL_S  # the vehicle has moved on by the backlog
    assert clock.at(arrived) == 10.0
    late = VehicleClock(rate=2.0)
    late.observe(10.0)  # no arrival stamp: read now
    assert late.now() < now
