"""Message bus: subscribers get received MAVLink messages by type through bounded queues.

A slow subscriber never blocks the link or the other subscribers: when its queue is full the
oldest message is dropped (and counted), so it always sees the newest data.
"""

from __future__ import annotations

import asyncio
from collections import defaultdict
from typing import Any

ANY = "*"  # subscribe to every message type


class DropOldestQueue(asyncio.Queue[Any]):
    """An ``asyncio.Queue`` whose ``put_nowait`` drops the oldest item instead of failing."""

    def __init__(self, maxsize: int) -> None:
        if maxsize < 1:
            raise ValueError(f"queue size must be >= 1, got {maxsize}")
        super().__init__(maxsize)
        self.dropped = 0

    def put_nowait(self, item: Any) -> None:
        if self.full():
            self.get_nowait()
            self.dropped += 1
        super().put_nowait(item)


class MessageBus:
    """Fan-out of messages by type name (``msg.get_type()``, e.g. ``"ATTITUDE"``) or :data:`ANY`."""

    def __init__(self) -> None:
        self._queues: dict[str, list[DropOldestQueue]] = defaultdict(list)
        self._latest: dict[str, Any] = {}

    def subscribe(self, msg_type: str, maxsize: int = 16) -> DropOldestQueue:
        """A new queue receiving every later message of ``msg_type`` (or all with :data:`ANY`)."""
        q = DropOldestQueue(maxsize)
        self._queues[msg_type].append(q)
        return q

    def unsubscribe(self, msg_type: str, q: DropOldestQueue) -> None:
        """Stop delivering to ``q`` (no error when it is already gone)."""
        queues = self._queues.get(msg_type, [])
        if q in queues:
            queues.remove(q)

    def publish(self, msg: Any) -> None:
        """Deliver ``msg`` to its type's subscribers and the :data:`ANY` subscribers."""
        msg_type = msg.get_type()
        self._latest[msg_type] = msg
        for q in self._queues.get(msg_type, ()):
            q.put_nowait(msg)
        for q in self._queues.get(ANY, ()):
            q.put_nowait(msg)

    def latest(self, msg_type: str) -> Any | None:
        """The newest message of ``msg_type`` received so far, or None."""
        return self._latest.get(msg_type)

    def subscriber_count(self, msg_type: str) -> int:
        return len(self._queues.get(msg_type, ()))
