"""Frames from an RTP H.264 stream on UDP (``udp://[HOST]:PORT``, the PX4 / QGroundControl
convention is port 5600), depacketised by :mod:`gcs.frames.rtp_h264` and decoded by FFmpeg
(PyAV) on the event loop as datagrams arrive (about 1 ms per 320x240 frame).

Timestamps: with an RTCP sender report from the same stream (rtcp-mux, or on PORT + 1) the
capture time of every frame is known in the sender's wall clock; on a synchronised clock
(same host, NTP/PTP) ``latency_s = receive - capture`` is measured and the frame is stamped
``clock() - latency_s x clock_rate``. Without a sender report the RTP timestamps still give
the spacing of the exposures: the frame is stamped ``rtp_s + offset``, with the offset the
smallest receive-minus-RTP time seen so far (the least delayed frame), so network jitter does
not reach the stamps; ``latency_s`` is then None.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

from gcs.frames.frame import Frame
from gcs.frames.pyav import h264_decoder, import_av, to_image
from gcs.frames.rtp_h264 import AccessUnit, H264Depacketizer
from gcs.frames.stream_clock import StreamClock
from gcs.frames.video_source import VideoSourceError
from gcs.link.bus import DropOldestQueue

RTP_CLOCK_HZ = 90_000
QUEUE_FRAMES = 4  # decoded frames waiting for the consumer (oldest dropped)
RECEIVE_BUFFER_BYTES = 4 * 1024 * 1024  # asked for; Linux caps it at net.core.rmem_max


def parse_udp_url(url: str) -> tuple[str, int]:
    """(bind host, port) of ``udp://[HOST]:PORT`` (empty host: every interface)."""
    rest = url.strip().removeprefix("udp://")
    host, colon, port_text = rest.rpartition(":")
    if not url.strip().startswith("udp://") or not colon or not port_text.isdigit():
        raise VideoSourceError(f"RTP video URL must be udp://[HOST]:PORT, got {url!r}")
    port = int(port_text)
    if not 1 <= port <= 65535:
        raise VideoSourceError(f"RTP video port must be in 1..65535, got {url!r}")
    return host.strip("[]") or "0.0.0.0", port


class _Receiver(asyncio.DatagramProtocol):
    def __init__(self, on_datagram: Callable[[bytes], object]) -> None:
        self.on_datagram = on_datagram

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.on_datagram(data)


class RtpH264Source:
    """One RTP H.264 stream. ``frames()`` may be iterated once.

    clock: the application's clock [s] (vehicle time); clock_rate: vehicle seconds per wall
    second; wall: the Unix wall clock [s] the sender reports are compared with; grayscale:
    (H, W) images like the MAVLink camera's default.
    """

    def __init__(
        self,
        url: str,
        *,
        clock: Callable[[], float] = time.monotonic,
        clock_rate: float = 1.0,
        wall: Callable[[], float] = time.time,
        grayscale: bool = False,
    ) -> None:
        self.host, self.port = parse_udp_url(url)
        self.description = f"RTP H.264 stream on UDP {self.host}:{self.port}"
        self.clock, self.clock_rate, self.wall = clock, clock_rate, wall
        self.grayscale = grayscale
        self.depacketizer = H264Depacketizer()
        self.decode_errors = 0
        self.dropped_unread = 0
        self._av = import_av()
        self._decoder = h264_decoder()
        self._queue: DropOldestQueue = DropOldestQueue(QUEUE_FRAMES)
        self._seq = 0
        self._rtp_unwrapped: int | None = None
        self._stream_clock = StreamClock()

    @property
    def counters(self) -> dict[str, int]:
        """What happened to the stream's packets and frames so far."""
        return self.depacketizer.counters.as_dict() | {"decode_errors": self.decode_errors}

    def feed(self, data: bytes) -> Frame | None:
        """One datagram in; the decoded frame it completed, if any (also queued)."""
        au = self.depacketizer.feed(data)
        if au is None:
            return None
        try:
            decoded = self._decoder.decode(self._av.Packet(au.annexb))
        except Exception:  # FFmpeg rejects corrupt data with an av.error subclass
            self.decode_errors += 1
            self.depacketizer.require_idr()
            return None
        frame = None
        for image in decoded:
            frame = self._stamp(au, to_image(image, self.grayscale))
            self._queue.put_nowait(frame)
        return frame

    def _stamp(self, au: AccessUnit, image: Any) -> Frame:
        now_clock, now_wall = self.clock(), self.wall()
        report = self.depacketizer.last_report
        latency_s = None
        if report is not None and report.ssrc == self.depacketizer.ssrc:
            ticks = _signed32(au.rtp_timestamp - report.rtp_timestamp)
            latency_s = now_wall - (report.unix_s + ticks / RTP_CLOCK_HZ)
            t_s = now_clock - latency_s * self.clock_rate
        else:
            previous = self._rtp_unwrapped
            self._rtp_unwrapped = (
                au.rtp_timestamp
                if previous is None
                else previous + _signed32(au.rtp_timestamp - (previous & 0xFFFFFFFF))
            )
            t_s = self._stream_clock.stamp(self._rtp_unwrapped / RTP_CLOCK_HZ, now_clock)
        frame = Frame(t_s=t_s, seq=self._seq, image=image, latency_s=latency_s)
        self._seq += 1
        return frame

    async def frames(self) -> AsyncIterator[Frame]:
        """Decoded frames in arrival order, until cancelled. Raises VideoSourceError when
        the port cannot be bound."""
        loop = asyncio.get_running_loop()
        transports = []
        try:
            for port in (self.port, self.port + 1):  # RTP (+ muxed RTCP), then plain RTCP
                try:
                    transport, _ = await loop.create_datagram_endpoint(
                        lambda: _Receiver(self.feed), local_addr=(self.host, port)
                    )
                except OSError as err:
                    if port == self.port:
                        raise VideoSourceError(f"cannot open {self.description}: {err}") from err
                    continue  # RTCP on PORT + 1 is optional
                sock = transport.get_extra_info("socket")
                if sock is not None:  # room for bursts while the event loop runs the SLAM
                    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
                transports.append(transport)
            while True:
                yield await self._queue.get()
        finally:
            self.dropped_unread = self._queue.dropped
            for transport in transports:
                with contextlib.suppress(Exception):
                    transport.close()


def _signed32(delta: int) -> int:
    """A 32-bit wrapped difference as a signed number of ticks."""
    delta &= 0xFFFFFFFF
    return delta - (1 << 32) if delta >= 1 << 31 else delta
