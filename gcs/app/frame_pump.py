"""Frames from the MAVLink image stream (or a video source) into a one-slot, newest-wins queue,
so that the control loop always gets the latest frame and is never blocked by the camera.

A frame whose pixels equal the previous frame's is a frozen camera (a real sensor always has
noise): it is counted and not delivered, so the control loop sees vision go stale."""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from gcs.frames.frame import Frame
from gcs.frames.reassembler import FrameReassembler
from gcs.link.api import Vehicle
from gcs.link.bus import DropOldestQueue


@dataclass(frozen=True, slots=True)
class ReceivedFrame:
    """A frame and the wall time [s, monotonic] at which it was complete (for latency): the
    arrival of its last packet at the host, not when the ground station got round to reading it."""

    frame: Frame
    received_wall_s: float


class FramePump:
    """Fills ``self.latest`` (maxsize 1) from the vehicle's image stream or a video source.

    ``components``: the MAVLink components whose image stream this pump takes (None: any;
    a vehicle with two cameras needs one pump per camera)."""

    def __init__(self, components: frozenset[int] | None = None) -> None:
        self.components = components
        self.latest: DropOldestQueue[ReceivedFrame] = DropOldestQueue(1)
        self.reassembler = FrameReassembler()
        self.received = 0
        self.frozen = 0
        self.frozen_run = 0  # identical frames since the last fresh one
        self._previous: np.ndarray | None = None

    @property
    def dropped_unprocessed(self) -> int:
        """Complete frames replaced by a newer one before the control loop took them."""
        return self.latest.dropped

    def _deliver(self, frame: Frame, received_wall_s: float) -> None:
        self.received += 1
        previous, self._previous = self._previous, frame.image
        if previous is not None and np.array_equal(previous, frame.image):
            self.frozen += 1
            self.frozen_run += 1
            return
        self.frozen_run = 0
        self.latest.put_nowait(ReceivedFrame(frame, received_wall_s))

    def _on_image_message(self, msg: Any) -> None:
        if self.components is not None and msg.get_srcComponent() not in self.components:
            return
        rx_s = getattr(msg, "rx_time_s", None)  # the link's arrival stamp
        rx_s = time.monotonic() if rx_s is None else rx_s
        frame = self.reassembler.feed(msg, rx_s)
        if frame is not None:
            self._deliver(frame, rx_s)

    async def from_mavlink(self, vehicle: Vehicle) -> None:
        """Reassemble frames from the vehicle's image-protocol messages, synchronously on the
        receive path (in arrival order, never dropped), until cancelled."""
        vehicle.images.add_listener(self._on_image_message)
        try:
            await asyncio.Event().wait()
        finally:
            vehicle.images.remove_listener(self._on_image_message)

    async def from_source(self, frames: AsyncIterator[Frame]) -> None:
        """Forward the frames of a video source (stamped by the source)."""
        async for frame in frames:
            self._deliver(frame, time.monotonic())

    async def next(self, timeout_s: float) -> ReceivedFrame | None:
        """The newest frame, waiting at most ``timeout_s``; None if none came."""
        try:
            return await asyncio.wait_for(self.latest.get(), timeout_s)
        except TimeoutError:
            return None
