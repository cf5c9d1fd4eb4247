"""Give the C heap's free memory back to the system now and then during a flight.

A long flight's resident memory crept up ~0.28 MB per simulated minute with no Python
container growing (docs/reliability.md, the soak): freed native allocations (OpenCV's ORB,
JPEG decoding, numpy temporaries) kept by glibc's allocator. ``malloc_trim(0)`` every
:data:`TRIM_PERIOD_S` returns them: in the 12-minute soak the fitted growth fell to 0.16-0.17
MB per simulated minute. A no-op where the C library has no ``malloc_trim`` (not glibc).
"""

from __future__ import annotations

import asyncio
import ctypes
import ctypes.util
from collections.abc import Callable

TRIM_PERIOD_S = 30.0  # wall seconds; a trim takes ~1 ms


def malloc_trim() -> Callable[[], object] | None:
    """glibc's ``malloc_trim(0)``, or None without it."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
        trim = getattr(libc, "malloc_trim", None)
    except OSError:
        return None
    return None if trim is None else lambda: trim(0)


async def trim_heap_periodically(period_s: float = TRIM_PERIOD_S) -> None:
    """Until cancelled: ``malloc_trim(0)`` every ``period_s`` wall seconds (if available)."""
    trim = malloc_trim()
    if trim is None:
        return
    while True:
        await asyncio.sleep(period_s)
        trim()
