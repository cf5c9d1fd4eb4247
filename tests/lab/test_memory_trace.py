"""The soak's memory trace finds the allocation site that grew between its two snapshots."""

from __future__ import annotations

import math
import tracemalloc

from lab.reliability.memory_trace import MemoryTrace


def test_the_growing_site_comes_first_with_its_rate_per_simulated_minute() -> None:
    trace = MemoryTrace(warm_s=60.0, late_s=120.0)
    try:
        trace.observe(math.nan)  # before the flight CSV has a row: not tracing yet
        assert not tracemalloc.is_tracing()
        trace.observe(30.0)  # the vision loop runs: tracing, before warm-up
        assert tracemalloc.is_tracing() and trace.snapshots == []
        trace.observe(60.0)
        kept = [bytearray(100_000) for _ in range(20)]  # 2 MB over one simulated minute
        trace.observe(90.0)  # not yet late
        assert len(trace.snapshots) == 1
        trace.observe(120.0)
        trace.observe(200.0)  # both taken: no third
    finally:
        trace.stop()
    growth = trace.growth()
    assert len(trace.snapshots) == 2 and growth["sim_s"] == [60.0, 120.0]
    top = growth["sites"][0]
    assert any(__file__ in frame for frame in top["stack"])
    assert 1900 < top["kb_per_sim_min"] < 2300 and top["blocks_diff"] >= 20
    assert growth["traced_mb_per_sim_min"] > 1.9
    assert len(kept) == 20


def test_no_growth_is_claimed_without_the_late_snapshot() -> None:
    trace = MemoryTrace(warm_s=1.0, late_s=2.0)
    try:
        trace.observe(1.5)
    finally:
        trace.stop()
    assert trace.growth() == {}
