"""Keep a long flight's resident memory flat: what glibc and numpy keep of freed memory.

- glibc keeps freed native allocations (OpenCV's ORB, JPEG decoding, numpy temporaries):
  ``malloc_trim(0)`` every :data:`TRIM_PERIOD_S` returns them (the 12-minute soak's fitted
  growth fell from ~0.28 to 0.16-0.17 MB per simulated minute; docs/reliability.md). A no-op
  where the C library has no ``malloc_trim`` (not glibc).
- numpy keeps up to 7 freed data buffers of every size under 1024 bytes for reuse
  (``npy_alloc_cache``, numpy/_core/src/multiarray/alloc.c): at most ~3.6 MB, but a flight's
  temporaries (match masks, index arrays, whose length varies with the matches) meet the rarer
  sizes only slowly, so the cache filled for the whole of a 30-minute soak (glibc's bytes in
  use +0.044 MB per simulated minute). :func:`fill_numpy_buffer_cache` fills it before the
  flight instead.
"""

from __future__ import annotations

import asyncio
import ctypes
import ctypes.util
from collections.abc import Callable

import numpy as np

TRIM_PERIOD_S = 30.0  # wall seconds; a trim takes ~1 ms
NUMPY_CACHED_SIZES = 1024  # bytes: numpy caches data buffers smaller than this (NBUCKETS) ...
NUMPY_CACHED_PER_SIZE = 7  # ... up to this many of each size (NCACHE)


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


def fill_numpy_buffer_cache() -> None:
    """Fill numpy's cache of small freed data buffers to its bound now (~3.6 MB, ~5 ms), so
    that it does not grow during the flight."""
    for size in range(1, NUMPY_CACHED_SIZES):
        held = [np.empty(size, np.uint8) for _ in range(NUMPY_CACHED_PER_SIZE)]
        del held  # freed together: each size's buffers all go to the cache
