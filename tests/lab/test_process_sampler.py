"""The sampler reads resident memory and its anonymous part (the heaps) from ``/proc``."""

from __future__ import annotations

import os

import numpy as np

from lab.reliability.sampler import ProcessSampler, resident_mb


def test_touched_heap_memory_shows_as_anonymous() -> None:
    rss0, anon0 = resident_mb(os.getpid())
    block = np.ones(64 * 2**20 // 8)  # 64 MB, every page written
    rss1, anon1 = resident_mb(os.getpid())
    assert anon0 <= rss0 and anon1 <= rss1
    assert 60.0 < anon1 - anon0 < 70.0
    del block


def test_a_process_that_is_gone_is_left_out() -> None:
    got = ProcessSampler().sample({"me": os.getpid(), "gone": 2**22 + 7})
    assert set(got) == {"me"} and got["me"].anon_mb <= got["me"].rss_mb
