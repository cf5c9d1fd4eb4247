"""Message bus: subscribers get received MAVLink messages by type through bounded queues.

A slow subscriber never blocks the link or the other subscribers: when its queue is full the
oldest message is dropped (and counted), so it always sees the newest data. A listener is a
plain function called in the receive path for every message of its type (no queue, no drop:
for consumers that must see every packet, e.g. image chunk reassembly); it must be quick, and
an exception in it is logged and counted, never passed to the link.
"""

from __future__ import annotations

import asyncio
import logging
from collections import defaultdict
from collections.abc import AsyncIterator, Callable
from typing import Any, TypeVar

Listener = Callable[[Any], None]
_LOG = logging.getLogger(__name__)

ANY = "*"  # subscribe to every message type


T = TypeVar("T")


class DropOldestQueue(asyncio.Queue[T]):
    """An ``asyncio.Queue`` whose ``put_nowait`` drops the oldest item instead of failing."""

    def __init__(self, maxsize: int) -> None:
        if maxsize < 1:
            raise ValueError(f"queue size must be >= 1, got {maxsize}")
        super().__init__(maxsize)
        self.dropped = 0

    def put_nowait(self, item: T) -> None:
        if self.full():
            self.get_nowait()
            self.dropped += 1
        super().put_nowait(item)


async def converted_items(
    q: asyncio.Queue[Any], convert: Callable[[Any], T | None]
) -> AsyncIterator[T]:
    """Every item of ``q`` through ``convert``, skipping None results (an endless stream)."""
    while True:
        sample = convert(await q.get())
        if sample is not None:
            yield sample


class MessageBus:
    """Fan-out of messages by type name (``msg.get_type()``, e.g. ``"ATTITUDE"``) or :data:`ANY`."""

    def __init__(self) -> None:
        self._queues: dict[str, list[DropOldestQueue]] = defaultdict(list)
        self._latest: dict[str, Any] = {}
        self._listeners: dict[str, list[Listener]] = defaultdict(list)
        self.listener_errors = 0

    def subscribe(self, msg_type: str, maxsize: int = 16) -> DropOldestQueue[Any]:
        """A new queue receiving every later message of ``msg_type`` (or all with :data:`ANY`)."""
        q: DropOldestQueue[Any] = DropOldestQueue(maxsize)
        self._queues[msg_type].append(q)
        return q

    def unsubscribe(self, msg_type: str, q: DropOldestQueue) -> None:
        """Stop delivering to ``q`` (no error when it is already gone)."""
        queues = self._queues.get(msg_type, [])
        if q in queues:
            queues.remove(q)

    def add_listener(self, msg_type: str, listener: Listener) -> None:
        """Call ``listener(msg)`` synchronously for every later message of ``msg_type``."""
        self._listeners[msg_type].append(listener)

    def remove_listener(self, msg_type: str, listener: Listener) -> None:
        listeners = self._listeners.get(msg_type, [])
        if listener in listeners:
            listeners.remove(listener)

    def publish(self, msg: Any) -> None:
        """Deliver ``msg`` to its type's listeners, subscribers and the :data:`ANY` ones."""
        msg_type = msg.get_type()
        self._latest[msg_type] = msg
        for listener in self._listeners.get(msg_type, ()):
            try:
                listener(msg)
            except Exception:
                self.listener_errors += 1
                _LOG.exception("bus listener %r failed on %s", listener, msg_type)
        for q in self._queues.get(msg_type, ()):
            q.put_nowait(msg)
        for q in self._queues.get(ANY, ()):
            q.put_nowait(msg)

    def latest(self, msg_type: str) -> Any | None:
        """The newest message of ``msg_type`` received so far, or None."""
        return self._latest.get(msg_type)

    async def converted(
        self, msg_type: str, convert: Callable[[Any], T | None], maxsize: int = 16
    ) -> AsyncIterator[T]:
        """Every later ``msg_type`` message through ``convert`` (None results are skipped), as
        an async stream that unsubscribes when it is closed."""
        q = self.subscribe(msg_type, maxsize)
        try:
            async for sample in converted_items(q, convert):
                yield sample
        finally:
            self.unsubscribe(msg_type, q)

    def subscriber_count(self, msg_type: str) -> int:
        return len(self._queues.get(msg_type, ()))
