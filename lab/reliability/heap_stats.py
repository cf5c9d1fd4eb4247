"""Where this process's heap memory sits, to tell a leak from fragmentation in a soak.

glibc's ``mallinfo2()`` splits the C heap into bytes in use (numpy data, OpenCV, Python
objects over 512 bytes) and free bytes the allocator keeps (fragmentation); Python's small
objects live in pymalloc's own arenas, counted by ``sys.getallocatedblocks()``. Without glibc
(or before 2.33, which added ``mallinfo2``) the C heap fields are NaN.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass


class _Mallinfo2(ctypes.Structure):
    _fields_ = [
        (name, ctypes.c_size_t)
        for name in (
            "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
            "fordblks", "keepcost",
        )
    ]  # fmt: skip


def _mallinfo2() -> Callable[[], _Mallinfo2] | None:
    name = ctypes.util.find_library("c")
    try:
        fn = getattr(ctypes.CDLL(name), "mallinfo2", None) if name else None
    except OSError:
        return None
    if fn is None:
        return None
    fn.restype = _Mallinfo2
    return fn  # type: ignore[no-any-return]


_MALLINFO2 = _mallinfo2()


@dataclass(frozen=True, slots=True)
class HeapStats:
    """c_in_use_mb: glibc bytes handed out (including its mmapped blocks) [MB];
    c_free_mb: free bytes glibc keeps in its arenas [MB]; python_blocks: pymalloc blocks."""

    c_in_use_mb: float
    c_free_mb: float
    python_blocks: int


def heap_stats() -> HeapStats:
    """This process's heap now (a few microseconds)."""
    blocks = sys.getallocatedblocks()
    if _MALLINFO2 is None:
        return HeapStats(math.nan, math.nan, blocks)
    info = _MALLINFO2()
    return HeapStats((info.uordblks + info.hblkhd) / 2**20, info.fordblks / 2**20, blocks)
