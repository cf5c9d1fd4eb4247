"""A serial line between two processes on this machine: two pty pairs joined master to master
by a thread that moves the bytes at a UART's pace (8N1: baud / 10 bytes/s each way, at most
``FIFO_BYTES`` in flight, so a writer that outruns the line sees its tty fill up). A fake
around hardware that cannot exist here: a pty ignores the baud rate termios sets."""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty

FIFO_BYTES = 4096  # a UART driver's buffer
BURST_BYTES = 256  # the pacing's granularity


class UartWire:
    """``a_path`` and ``b_path`` are the two ends (tty devices) of a line at ``baud``."""

    def __init__(self, baud: int) -> None:
        self.rate_bytes_s = baud / 10.0
        self._masters: list[int] = []
        self._slaves: list[int] = []
        paths = []
        for _ in range(2):
            master, slave = os.openpty()
            tty.setraw(slave)
            os.set_blocking(master, False)
            self._masters.append(master)
            self._slaves.append(slave)  # kept open: no hang-up while the ends (re)open
            paths.append(os.ttyname(slave))
        self.a_path, self.b_path = paths
        self.moved = [0, 0]  # bytes a -> b, b -> a
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> UartWire:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
        for fd in self._masters + self._slaves:
            with contextlib.suppress(OSError):
                os.close(fd)

    def _run(self) -> None:
        a, b = self._masters
        peer = {a: b, b: a}
        pending = {a: bytearray(), b: bytearray()}  # read from the key, for its peer
        credit = {a: 0.0, b: 0.0}
        last = time.monotonic()
        while not self._stop.is_set():
            readable = [fd for fd in (a, b) if len(pending[fd]) < FIFO_BYTES]
            select.select(readable, [], [], 0.002)
            now = time.monotonic()
            for fd in (a, b):
                credit[fd] = min(credit[fd] + (now - last) * self.rate_bytes_s, BURST_BYTES)
                room = FIFO_BYTES - len(pending[fd])
                if room > 0:
                    with contextlib.suppress(BlockingIOError, OSError):
                        pending[fd] += os.read(fd, room)
                n = min(len(pending[fd]), int(credit[fd]))
                if n:
                    try:
                        sent = os.write(peer[fd], bytes(pending[fd][:n]))
                    except (BlockingIOError, OSError):
                        sent = 0
                    del pending[fd][:sent]
                    credit[fd] -= sent
                    self.moved[0 if fd == a else 1] += sent
            last = now
