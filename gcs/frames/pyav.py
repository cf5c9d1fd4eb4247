"""PyAV (FFmpeg) access for the video sources: a clear error when the extra is missing, and
decoded frames as the images the SLAM takes."""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np

from gcs.frames.video_source import VideoSourceError

MISSING = "this video source needs PyAV (FFmpeg): pip install -e '.[video]'"


def import_av() -> ModuleType:
    """The ``av`` module, or a :class:`VideoSourceError` naming the extra to install."""
    try:
        import av
    except ImportError as err:
        raise VideoSourceError(MISSING) from err
    return av


def h264_decoder() -> Any:
    """An FFmpeg H.264 decoder that returns each frame as soon as its packet is in
    (one thread: no frame-threading delay)."""
    ctx = import_av().CodecContext.create("h264", "r")
    ctx.thread_count = 1
    return ctx


def to_image(frame: Any, grayscale: bool) -> np.ndarray:
    """An av.VideoFrame as (H, W) gray or (H, W, 3) BGR uint8."""
    return frame.to_ndarray(format="gray" if grayscale else "bgr24")
