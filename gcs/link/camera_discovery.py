"""Find a vehicle's video stream through the MAVLink camera protocol (v2).

A camera component (MAV_COMP_ID_CAMERA..CAMERA6, ``link.camera_components``) announces itself
with a HEARTBEAT; the ground station sends it MAV_CMD_REQUEST_MESSAGE(VIDEO_STREAM_INFORMATION)
and reads the stream's ``uri``: an RTSP/TCP URL to connect to, or for RTP/UDP and MPEG-TS/UDP
the port to listen on (a ``udp://HOST:PORT`` spelling is accepted too). The requested
message is the answer that counts, so the request is resent until it arrives.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mav

from gcs.link.bus import MessageBus

ANNOUNCE_WAIT_S = 1.5  # camera heartbeats come at 1 Hz
REQUEST_TIMEOUT_S = 1.0
REQUEST_TRIES = 3


@dataclass(frozen=True, slots=True)
class VideoStreamInfo:
    """What VIDEO_STREAM_INFORMATION said, and the ``--video`` spec that opens it."""

    component: int
    stream_type: int
    uri: str
    width_px: int
    height_px: int
    rate_hz: float
    encoding: int

    @property
    def video_spec(self) -> str | None:
        """``udp://:PORT`` for an RTP/UDP stream, the URI itself for RTSP; None for a stream
        type this ground station does not open (MPEG-TS, TCP)."""
        uri = self.uri.strip()
        if self.stream_type == mav.VIDEO_STREAM_TYPE_RTPUDP:
            port = uri.rpartition(":")[2]
            return f"udp://:{port}" if port.isdigit() else None
        if self.stream_type == mav.VIDEO_STREAM_TYPE_RTSP and uri.startswith("rtsp"):
            return uri
        return None


class CameraDiscovery:
    """The vehicle's ``cameras`` service (both backends): ``announced`` gives the camera
    components of the target system that sent a HEARTBEAT (lowest first), ``request`` sends
    one of them MAV_CMD_REQUEST_MESSAGE(VIDEO_STREAM_INFORMATION) with a confirmation number;
    the answers arrive on ``bus``."""

    def __init__(
        self,
        bus: MessageBus,
        announced: Callable[[], list[int]],
        request: Callable[[int, int], Awaitable[None]],
    ) -> None:
        self._bus = bus
        self.announced = announced
        self._request = request

    async def video_stream(
        self, announce_wait_s: float = ANNOUNCE_WAIT_S
    ) -> VideoStreamInfo | None:
        """The first camera's stream, or None when no camera announces itself within
        ``announce_wait_s`` or none answers the request."""
        deadline = time.monotonic() + announce_wait_s
        while not (cameras := self.announced()) and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        for component in cameras:
            info = await self._request_stream(component)
            if info is not None:
                return info
        return None

    async def _request_stream(self, component: int) -> VideoStreamInfo | None:
        answers = self._bus.subscribe("VIDEO_STREAM_INFORMATION", 4)
        try:
            for confirmation in range(REQUEST_TRIES):
                await self._request(component, confirmation)
                deadline = time.monotonic() + REQUEST_TIMEOUT_S
                while (left := deadline - time.monotonic()) > 0:
                    try:
                        msg = await asyncio.wait_for(answers.get(), left)
                    except TimeoutError:
                        break
                    if msg.get_srcComponent() == component:
                        return _info(component, msg)
            return None
        finally:
            self._bus.unsubscribe("VIDEO_STREAM_INFORMATION", answers)


def _info(component: int, msg: Any) -> VideoStreamInfo:
    uri = msg.uri if isinstance(msg.uri, str) else bytes(msg.uri).decode("utf-8", "replace")
    return VideoStreamInfo(
        component=component,
        stream_type=int(msg.type),
        uri=uri.rstrip("\0"),
        width_px=int(msg.resolution_h),
        height_px=int(msg.resolution_v),
        rate_hz=float(msg.framerate),
        encoding=int(getattr(msg, "encoding", 0)),
    )
