"""Where a soak's Python memory grows: two ``tracemalloc`` snapshots of the ground station's
process, one after warm-up and one late in the flight, and the allocation sites that grew most
between them (numpy's array buffers are traced too; OpenCV's and other C libraries' own heaps
are not, so RSS growth the sites do not explain is native).

Tracing starts with the vision loop (the flight CSV's first row), not before: it slows every
allocation, and a take-off on a ground station that slow lost its mode change (its socket
overflowed). Growth between the snapshots is all in blocks allocated after the start.
"""

from __future__ import annotations

import math
import tracemalloc
from dataclasses import dataclass, field
from typing import Any

TRACE_FRAMES = 4  # stack depth kept per allocation: enough to see who called numpy


@dataclass
class MemoryTrace:
    """Snapshots at simulation times ``warm_s`` and ``late_s`` [s] (the flight CSV's clock)."""

    warm_s: float
    late_s: float
    snapshots: list[tracemalloc.Snapshot] = field(default_factory=list)
    snapshot_sim_s: list[float] = field(default_factory=list)

    def stop(self) -> None:
        tracemalloc.stop()

    def observe(self, sim_s: float) -> None:
        """Start tracing at the flight's first time; take the next snapshot once the flight has
        reached its time (NaN: no flight time yet)."""
        if not math.isfinite(sim_s):
            return
        if not tracemalloc.is_tracing():
            tracemalloc.start(TRACE_FRAMES)
        due = (self.warm_s, self.late_s)
        n = len(self.snapshots)
        if n < len(due) and sim_s >= due[n]:
            self.snapshots.append(tracemalloc.take_snapshot())
            self.snapshot_sim_s.append(sim_s)

    def growth(self, top: int = 15) -> dict[str, Any]:
        """The ``top`` sites by growth between the two snapshots (bytes per simulated minute),
        and the total traced growth; empty when the flight ended before the late snapshot."""
        if len(self.snapshots) < 2:
            return {}
        minutes = (self.snapshot_sim_s[1] - self.snapshot_sim_s[0]) / 60.0
        diff = self.snapshots[1].compare_to(self.snapshots[0], "traceback")
        total = sum(d.size_diff for d in diff)
        sites = []
        for d in sorted(diff, key=lambda d: d.size_diff, reverse=True)[:top]:
            sites.append(
                {
                    "kb_per_sim_min": d.size_diff / 1e3 / minutes,
                    "blocks_diff": d.count_diff,
                    "stack": [f"{f.filename}:{f.lineno}" for f in d.traceback],
                }
            )
        return {
            "sim_s": self.snapshot_sim_s,
            "traced_mb_per_sim_min": total / 1e6 / minutes,
            "sites": sites,
        }
