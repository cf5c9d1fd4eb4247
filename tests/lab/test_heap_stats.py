"""The soak's heap split sees C allocations and Python objects where they are."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lab.reliability.heap_stats import _MALLINFO2, heap_stats


@pytest.mark.skipif(_MALLINFO2 is None, reason="no glibc mallinfo2 here")
def test_a_numpy_block_counts_as_c_heap_in_use() -> None:
    before = heap_stats()
    block = np.ones(32 * 2**20 // 8)  # 32 MB through glibc's malloc (numpy's data)
    during = heap_stats()
    del block
    assert 31.0 < during.c_in_use_mb - before.c_in_use_mb < 33.0
    assert math.isfinite(during.c_free_mb) and during.c_free_mb >= 0.0


def test_small_python_objects_count_as_pymalloc_blocks() -> None:
    before = heap_stats().python_blocks
    kept = [object() for _ in range(10_000)]
    assert heap_stats().python_blocks - before >= 10_000
    del kept
