"""The flight's periodic ``malloc_trim`` (glibc here): callable, and the task trims until
cancelled without raising."""

from __future__ import annotations

import asyncio

import pytest

import gcs.app.heap_trim as heap_trim


def test_glibc_malloc_trim_is_found_and_runs() -> None:
    trim = heap_trim.malloc_trim()
    assert trim is not None  # the machines here run glibc
    assert trim() in (0, 1)  # 1: memory was released


def test_the_task_trims_every_period_until_cancelled(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    real = heap_trim.malloc_trim()
    assert real is not None
    monkeypatch.setattr(heap_trim, "malloc_trim", lambda: lambda: calls.append(int(real())))

    async def run() -> None:
        task = asyncio.create_task(heap_trim.trim_heap_periodically(0.01))
        await asyncio.sleep(0.1)
        assert not task.done()
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(run())
    assert len(calls) >= 3
