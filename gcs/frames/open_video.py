"""The video source for a ``--video`` spec: RTP/UDP H.264, RTSP/HTTP/file (PyAV), or OpenCV
(a device index, a GStreamer pipeline, or URLs and files when PyAV is not installed)."""

from __future__ import annotations

import importlib.util
from collections.abc import AsyncIterator, Callable
from typing import Protocol

from gcs.frames.frame import Frame
from gcs.frames.video_source import VideoSource


class FrameSource(Protocol):
    """A video source: ``frames()`` yields decoded frames (iterate once)."""

    def frames(self) -> AsyncIterator[Frame]: ...


def open_video(
    spec: str,
    clock: Callable[[], float],
    clock_rate: float = 1.0,
    grayscale: bool = True,
) -> FrameSource:
    """Frames of ``spec``: ``udp://[HOST]:PORT`` (RTP H.264, needs the ``video`` extra),
    ``rtsp://...``, ``http(s)://...`` or a file path (PyAV when installed, else OpenCV),
    a device index or a GStreamer pipeline (OpenCV). Raises VideoSourceError for a bad spec."""
    text = spec.strip()
    if text.startswith("udp://"):
        from gcs.frames.rtp_source import RtpH264Source

        return RtpH264Source(text, clock=clock, clock_rate=clock_rate, grayscale=grayscale)
    opencv_only = text.isdigit() or " ! " in text
    if not opencv_only and importlib.util.find_spec("av") is not None:
        from gcs.frames.av_source import AvSource

        return AvSource(text, clock=clock, grayscale=grayscale)
    return VideoSource(text, clock=clock, grayscale=grayscale)
