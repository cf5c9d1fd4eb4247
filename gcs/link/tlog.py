"""A .tlog writer: each packet as an 8-byte big-endian Unix time in microseconds + raw bytes.

That is the format MAVProxy and QGroundControl write and ``mavutil.mavlink_connection(path)``
reads. Data reaches the OS at least every ``flush_period_s`` (and on close), so a crash of the
process loses at most the packets of the last period.
"""

from __future__ import annotations

import struct
import time
from pathlib import Path
from types import TracebackType

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append MAVLink packets to a .tlog file. Use as the link's packet tap (``write``)."""

    def __init__(self, path: str | Path, flush_period_s: float = 0.5) -> None:
        if flush_period_s < 0.0:
            raise ValueError(f"flush_period_s must be >= 0, got {flush_period_s}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("ab")
        self._flush_period_s = flush_period_s
        self._last_flush_s = time.monotonic()
        self.packets = 0

    def write(self, packet: bytes, unix_time_s: float | None = None) -> None:
        """Record one raw packet stamped ``unix_time_s`` (default now)."""
        t_s = time.time() if unix_time_s is None else unix_time_s
        self._file.write(_STAMP.pack(int(t_s * 1e6)) + packet)
        self.packets += 1
        now = time.monotonic()
        if now - self._last_flush_s >= self._flush_period_s:
            self.flush()

    def flush(self) -> None:
        self._file.flush()
        self._last_flush_s = time.monotonic()

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
