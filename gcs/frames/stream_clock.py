"""Stream time (RTP timestamps, PTS) onto the application's clock, without network jitter."""

from __future__ import annotations

import math


class StreamClock:
    """``t = stream_s + offset``, the offset being the smallest ``receive - stream`` time seen
    so far: stamps keep the exposures' spacing and follow the least delayed frame."""

    def __init__(self) -> None:
        self._offset_s = math.inf

    def stamp(self, stream_s: float, received_s: float) -> float:
        """Capture time [s, application clock] of a frame of stream time ``stream_s``
        received at ``received_s``."""
        self._offset_s = min(self._offset_s, received_s - stream_s)
        return stream_s + self._offset_s
