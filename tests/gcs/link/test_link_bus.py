"""Message bus: per-type fan-out with bounded drop-oldest queues."""

import asyncio

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.bus import ANY, DropOldestQueue, MessageBus

MAV = mavlink.MAVLink(None, 1, 1)


def _att(t_ms: int) -> mavlink.MAVLink_attitude_message:
    return MAV.attitude_encode(t_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_drop_oldest_keeps_newest() -> None:
    q = DropOldestQueue(3)
    for i in range(10):
        q.put_nowait(i)
    assert [q.get_nowait() for _ in range(3)] == [7, 8, 9]
    assert q.dropped == 7


def test_queue_size_must_be_positive() -> None:
    with pytest.raises(ValueError, match=">= 1"):
        DropOldestQueue(0)


def test_fan_out_by_type_and_any() -> None:
    bus = MessageBus()
    att, alt, every = (
        bus.subscribe("ATTITUDE", 4),
        bus.subscribe("ALTITUDE", 4),
        bus.subscribe(ANY, 4),
    )
    bus.publish(_att(5))
    assert att.qsize() == 1 and alt.qsize() == 0 and every.qsize() == 1
    assert bus.latest("ATTITUDE").time_boot_ms == 5
    assert bus.latest("ALTITUDE") is None
    bus.unsubscribe("ATTITUDE", att)
    bus.unsubscribe("ATTITUDE", att)  # twice is fine
    bus.publish(_att(6))
    assert att.qsize() == 1 and every.qsize() == 2


def test_slow_subscriber_does_not_block_fast_one() -> None:
    async def main() -> tuple[list[int], int]:
        bus = MessageBus()
        slow, fast = bus.subscribe("ATTITUDE", 2), bus.subscribe("ATTITUDE", 100)
        for i in range(50):
            bus.publish(_att(i))
        got = [(await fast.get()).time_boot_ms for _ in range(50)]
        return got, slow.dropped

    got, dropped = asyncio.run(main())
    assert got == list(range(50))
    assert dropped == 48


def test_listener_sees_every_message_and_cannot_break_the_bus() -> None:
    bus = MessageBus()
    got: list[int] = []
    bus.add_listener("ATTITUDE", lambda m: got.append(m.time_boot_ms))

    def broken(_m: object) -> None:
        raise RuntimeError("consumer bug")

    bus.add_listener("ATTITUDE", broken)
    q = bus.subscribe("ATTITUDE", 2)
    for i in range(300):
        bus.publish(_att(i))
    assert got == list(range(300))  # no queue, nothing dropped
    assert bus.listener_errors == 300
    assert q.qsize() == 2  # the queue subscriber still served
    bus.remove_listener("ATTITUDE", broken)
    bus.publish(_att(300))
    assert bus.listener_errors == 300
