"""The flight's periodic ``malloc_trim`` (glibc here): callable, and the task trims until
cancelled without raising; numpy's small-buffer cache filled before the flight does not grow."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

import gcs.app.heap as heap
from lab.reliability.heap_stats import _MALLINFO2, heap_stats


def test_glibc_malloc_trim_is_found_and_runs() -> None:
    trim = heap.malloc_trim()
    assert trim is not None  # the machines here run glibc
    assert trim() in (0, 1)  # 1: memory was released


def test_the_task_trims_every_period_until_cancelled(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    real = heap.malloc_trim()
    assert real is not None
    monkeypatch.setattr(heap, "malloc_trim", lambda: lambda: calls.append(int(real())))

    async def run() -> None:
        task = asyncio.create_task(heap.trim_heap_periodically(0.01))
        await asyncio.sleep(0.1)
        assert not task.done()
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(run())
    assert len(calls) >= 3


@pytest.mark.skipif(_MALLINFO2 is None, reason="no glibc mallinfo2 here")
def test_after_the_fill_small_temporaries_of_any_size_leave_the_c_heap_flat() -> None:
    """Without the fill the same loop grows glibc's bytes in use by ~3.6 MB (numpy's cache)."""
    heap.fill_numpy_buffer_cache()
    rng = np.random.default_rng(0)
    before = heap_stats().c_in_use_mb
    for _ in range(50_000):
        size = int(rng.integers(1, heap.NUMPY_CACHED_SIZES))
        held = [np.empty(size, np.uint8) for _ in range(int(rng.integers(1, 8)))]
        del held
    assert heap_stats().c_in_use_mb - before < 0.2
