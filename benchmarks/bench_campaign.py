"""Campaign executors: speed-up from 1 to 2 local workers, and the per-run overhead of the
local process pool and of ray against running the same runs in-process.

The runs are real campaign runs (hover-ge, stochastic GE faults, 30 s simulated each). Every
executor is warmed up (workers started, modules imported) before it is timed. Per-run
overhead = (wall time x workers - the runs' own compute time measured in the workers) / runs.
Usage: python benchmarks/bench_campaign.py [runs]
"""

from __future__ import annotations

import sys
import time

from core.optional_extras import import_extra, main_needing_extras
from lab.campaign.executors import Executor, LocalExecutor, RayExecutor, SerialExecutor
from lab.campaign.expand import expand
from lab.campaign.spec import parse_campaign
from lab.campaign.worker import execute


def tasks(n: int):
    spec = parse_campaign(
        {"name": "bench", "scenarios": ["hover-ge"], "controllers": ["pd", "ftc1"],
         "seeds": {"count": -(-n // 2)}, "set": {"fault": "stochastic_ge"}}
    )  # fmt: skip
    return expand(spec)[:n]


def timed(ex: Executor, work) -> tuple[float, float]:
    """(wall seconds, sum of the runs' in-worker seconds) after a warm-up on every worker."""
    ex.map(execute, work[: 2 * ex.workers])
    t0 = time.perf_counter()
    rows = ex.map(execute, work)
    return time.perf_counter() - t0, sum(r["wall_s"] for r in rows)


@main_needing_extras
def main() -> None:
    import_extra("ray", "bench_campaign.py's ray rows")  # before any timing
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 24
    work = tasks(n)
    print(f"{n} runs of hover-ge (stochastic_ge), 30 s simulated each")
    print(f"{'executor':18s} {'wall [s]':>9s} {'s / run':>8s} {'overhead [ms/run]':>18s}")
    results: dict[str, float] = {}
    for label, make in (
        ("serial", SerialExecutor),
        ("local x1", lambda: LocalExecutor(1)),
        ("local x2", lambda: LocalExecutor(2)),
        ("ray x1", lambda: RayExecutor(1)),
        ("ray x2", lambda: RayExecutor(2)),
    ):
        with make() as ex:
            wall, compute = timed(ex, work)
        results[label] = wall
        overhead_ms = 1e3 * (wall * ex.workers - compute) / n
        print(f"{label:18s} {wall:9.2f} {wall / n:8.3f} {overhead_ms:18.1f}")
    print(f"speed-up local 1 -> 2 workers: {results['local x1'] / results['local x2']:.2f}x")
    print(f"speed-up ray   1 -> 2 workers: {results['ray x1'] / results['ray x2']:.2f}x")


if __name__ == "__main__":
    main()
