"""A serial line between two processes on this machine: two pty pairs joined master to master
by a relay process that moves the bytes at a UART's pace (8N1: baud / 10 bytes/s each way, at
most ``FIFO_BYTES`` in flight, so a writer that outruns the line sees its tty fill up). A fake
around hardware that cannot exist here: a pty ignores the baud rate termios sets. The relay
runs in its own process so that it takes no time from the ground station's."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import select
import time
import tty
from multiprocessing.connection import Connection
from multiprocessing.sharedctypes import Synchronized

FIFO_BYTES = 4096  # a UART driver's buffer
BURST_BYTES = 256  # the pacing's granularity


def _relay(baud: int, paths: Connection, stop: Synchronized, moved: Synchronized) -> None:
    rate = baud / 10.0
    masters, slaves = [], []
    for _ in range(2):
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        masters.append(master)
        slaves.append(slave)  # kept open: no hang-up while the ends (re)open
    paths.send([os.ttyname(s) for s in slaves])
    a, b = masters
    peer = {a: b, b: a}
    pending = {a: bytearray(), b: bytearray()}  # read from the key, for its peer
    credit = {a: 0.0, b: 0.0}
    last = time.monotonic()
    while not stop.value:
        readable = [fd for fd in (a, b) if len(pending[fd]) < FIFO_BYTES]
        select.select(readable, [], [], 0.002)
        now = time.monotonic()
        for fd in (a, b):
            credit[fd] = min(credit[fd] + (now - last) * rate, BURST_BYTES)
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
                if fd == a:
                    moved[0] += sent  # type: ignore[index]
                else:
                    moved[1] += sent  # type: ignore[index]
        last = now


class UartWire:
    """``a_path`` and ``b_path`` are the two ends (tty devices) of a line at ``baud``;
    ``moved`` the bytes carried a -> b and b -> a."""

    def __init__(self, baud: int) -> None:
        ctx = mp.get_context("spawn")
        self._stop = ctx.Value("b", 0)
        self._moved = ctx.Array("q", 2)
        receive, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(
            target=_relay, args=(baud, send, self._stop, self._moved), daemon=True
        )
        self._proc.start()
        self.a_path, self.b_path = receive.recv()

    @property
    def moved(self) -> list[int]:
        return [int(self._moved[0]), int(self._moved[1])]

    def __enter__(self) -> UartWire:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.value = 1
        self._proc.join(5)
        if self._proc.is_alive():
            self._proc.kill()
