"""Frames from a real camera through OpenCV: RTSP/UDP/HTTP URL, GStreamer pipeline, V4L2
device index or a video file, as an async generator stamped with the receive time.

The blocking OpenCV calls run in a private single-thread executor, so the event loop (and
the control loop on it) never waits for the camera.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Callable
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

from gcs.frames.frame import Frame


class VideoSourceError(RuntimeError):
    """The video source cannot be opened."""


def parse_source(source: str | int) -> tuple[str | int, int, str]:
    """(target, OpenCV API preference, description) for a source spec.

    An int or a string of digits is a device index (V4L2 on Linux); a string containing
    ' ! ' is a GStreamer pipeline; anything else is a URL or file path for FFmpeg.
    """
    if isinstance(source, int) or (isinstance(source, str) and source.strip().isdigit()):
        return int(source), cv2.CAP_ANY, f"camera device {int(source)}"
    if not isinstance(source, str) or not source.strip():
        raise VideoSourceError(
            f"video source must be a URL, a file, a pipeline or a device index, got {source!r}"
        )
    if " ! " in source:
        return source, cv2.CAP_GSTREAMER, f"GStreamer pipeline {source!r}"
    return source, cv2.CAP_ANY, f"video URL or file {source!r}"


def _backend_hint(api: int) -> str:
    build = cv2.getBuildInformation()
    if api == cv2.CAP_GSTREAMER and "GStreamer:                   NO" in build:
        return " (this OpenCV build has no GStreamer support; use an RTSP/UDP URL for FFmpeg)"
    return " (check that the URL is reachable, the file exists and its codec is supported)"


class VideoSource:
    """One OpenCV capture. ``frames()`` may be iterated once.

    clock: receive-time stamp source [s] (the application's clock); grayscale: convert
    frames to (H, W) uint8 like the MAVLink camera's default.
    """

    def __init__(
        self,
        source: str | int,
        *,
        clock: Callable[[], float] = time.monotonic,
        grayscale: bool = False,
    ) -> None:
        self.target, self.api, self.description = parse_source(source)
        self.clock = clock
        self.grayscale = grayscale

    def _open(self) -> cv2.VideoCapture:
        cap = cv2.VideoCapture(self.target, self.api)
        if not cap.isOpened():
            cap.release()
            raise VideoSourceError(f"cannot open {self.description}{_backend_hint(self.api)}")
        return cap

    def _read(self, cap: cv2.VideoCapture) -> tuple[float, np.ndarray] | None:
        if not cap.grab():
            return None
        t_s = self.clock()
        ok, image = cap.retrieve()
        if not ok or image is None:
            return None
        if self.grayscale and image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        return t_s, image

    async def frames(self) -> AsyncIterator[Frame]:
        """Frames in arrival order; ends when the source ends or a read fails.

        Raises VideoSourceError (naming the source) if it cannot be opened.
        """
        loop = asyncio.get_running_loop()
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="video-source")
        cap: cv2.VideoCapture | None = None
        try:
            cap = await loop.run_in_executor(pool, self._open)
            seq = 0
            while True:
                got = await loop.run_in_executor(pool, self._read, cap)
                if got is None:
                    return
                yield Frame(t_s=got[0], seq=seq, image=got[1])
                seq += 1
        finally:
            if cap is not None:
                pool.submit(cap.release)
            pool.shutdown(wait=False)
