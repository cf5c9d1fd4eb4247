"""The image protocol's messages as a link service (docs/image-protocol.md): listeners get every
CAMERA_TRIGGER / DATA_TRANSMISSION_HANDSHAKE / ENCAPSULATED_DATA synchronously on the receive
path, in arrival order and never dropped (reassembly needs every chunk it can get)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from gcs.link.bus import MessageBus
from gcs.link.connection import IMAGE_MESSAGES


class ImageMessages:
    """Add / remove a listener on all image-protocol messages of a vehicle's bus."""

    def __init__(self, bus: MessageBus) -> None:
        self._bus = bus

    def add_listener(self, listener: Callable[[Any], None]) -> None:
        for name in IMAGE_MESSAGES:
            self._bus.add_listener(name, listener)

    def remove_listener(self, listener: Callable[[Any], None]) -> None:
        for name in IMAGE_MESSAGES:
            self._bus.remove_listener(name, listener)
