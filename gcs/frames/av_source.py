"""Frames from RTSP, HTTP or a video file through PyAV (FFmpeg), stamped from their PTS.

A file plays in real time (frame k is delivered at its PTS after the first), like a camera.

FFmpeg's demuxer and decoder block, so they run in a private single-thread executor and
the event loop never waits for the camera. A live RTSP stream is opened for low delay (no
input buffering, RTP over TCP unless the URL says otherwise by ``rtsp_transport`` option).
The PTS of each frame (seconds of stream time) is mapped onto the application's clock by
:class:`~gcs.frames.stream_clock.StreamClock`; a frame without PTS gets its receive time.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from gcs.frames.frame import Frame
from gcs.frames.pyav import import_av, to_image
from gcs.frames.stream_clock import StreamClock
from gcs.frames.video_source import VideoSourceError

OPEN_TIMEOUT_S = 10.0
LIVE_OPTIONS = {"fflags": "nobuffer", "flags": "low_delay", "rtsp_transport": "tcp"}


class AvSource:
    """One PyAV container (RTSP/HTTP URL or file). ``frames()`` may be iterated once.

    clock: the application's clock [s]; grayscale: (H, W) images.
    """

    def __init__(
        self,
        source: str,
        *,
        clock: Callable[[], float] = time.monotonic,
        grayscale: bool = False,
    ) -> None:
        if not isinstance(source, str) or not source.strip():
            raise VideoSourceError(f"video source must be a URL or a file, got {source!r}")
        self.source = source.strip()
        self.live = "://" in self.source
        self.description = f"video {'URL' if self.live else 'file'} {self.source!r}"
        self.clock = clock
        self.grayscale = grayscale
        self._av = import_av()
        self._stream_clock = StreamClock()
        self._start: tuple[float, float] | None = None  # (monotonic, PTS) of a file's first frame

    def _open(self) -> tuple[Any, Iterator[Any]]:
        options = LIVE_OPTIONS if self.source.startswith("rtsp") else {}
        try:
            container = self._av.open(self.source, options=options, timeout=OPEN_TIMEOUT_S)
        except (OSError, self._av.FFmpegError) as err:
            raise VideoSourceError(f"cannot open {self.description}: {err}") from err
        if not container.streams.video:
            container.close()
            raise VideoSourceError(f"{self.description} has no video stream")
        stream = container.streams.video[0]
        stream.thread_count = 1
        return container, container.decode(stream)

    def _read(self, decoded: Iterator[Any]) -> Frame | None:
        try:
            frame = next(decoded)
        except (StopIteration, self._av.FFmpegError):
            return None
        if not self.live and frame.time is not None:  # a file plays at its own pace
            if self._start is None:
                self._start = (time.monotonic(), float(frame.time))
            due = self._start[0] + float(frame.time) - self._start[1]
            time.sleep(max(0.0, due - time.monotonic()))
        now = self.clock()
        t_s = now if frame.time is None else self._stream_clock.stamp(float(frame.time), now)
        return Frame(t_s=t_s, seq=0, image=to_image(frame, self.grayscale))

    async def frames(self) -> AsyncIterator[Frame]:
        """Frames in decoding order; ends with the stream. Raises VideoSourceError (naming
        the source) if it cannot be opened."""
        loop = asyncio.get_running_loop()
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="av-source")
        container = None
        try:
            container, decoded = await loop.run_in_executor(pool, self._open)
            seq = 0
            while (frame := await loop.run_in_executor(pool, self._read, decoded)) is not None:
                yield Frame(frame.t_s, seq, frame.image)
                seq += 1
        finally:
            if container is not None:
                pool.submit(container.close)
            pool.shutdown(wait=False)
