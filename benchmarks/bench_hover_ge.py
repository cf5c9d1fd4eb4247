"""Run time of the 30 s hover-ge scenario (thesis Table 5.4) in the lock-step runner.

Prints seconds per run and the speed-up over real time for each controller and fault model,
and, as a same-run baseline, the cost of the physics + inner loop alone (no outer loop).
Usage: python benchmarks/bench_hover_ge.py [repeats]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from gcs.sim.runner import build_vehicle, run_scenario
from gcs.sim.scenarios import hover_ge


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def vehicle_only(fault: str) -> None:
    spec = hover_ge(fault)
    v = build_vehicle(spec, np.random.default_rng(0))
    for _ in range(round(spec.duration_s / spec.inner_period_s)):
        v.sense()
        v.act(0.0)


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    run_scenario(hover_ge(), "pd")  # warm up imports and registries
    print(f"{'fault':14s} {'controller':10s} {'s / 30 s run':>13s} {'x real time':>12s}")
    for fault in ("scheduled", "stochastic_ge"):
        spec = hover_ge(fault)
        base = best_of(lambda f=fault: vehicle_only(f), repeats)
        print(f"{fault:14s} {'(vehicle)':10s} {base:13.4f} {spec.duration_s / base:12.0f}")
        for c in ("pd", "ftc1", "ftc2", "multi"):
            dt = best_of(lambda s=spec, c=c: run_scenario(s, c, seed=0), repeats)
            print(f"{fault:14s} {c:10s} {dt:13.4f} {spec.duration_s / dt:12.0f}")


if __name__ == "__main__":
    main()
