"""Run time of the thesis scenarios (hover-ge: Table 5.4, multi-controller, bebop-hover) in the
lock-step runner.

Prints seconds per run and the speed-up over real time for each scenario and controller row,
and, as a same-run baseline, the cost of the physics + inner loop alone (no outer loop).
Usage: python benchmarks/bench_hover_ge.py [repeats]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from gcs.scenarios import Scenario, bebop_hover, hover_ge, multi_controller
from lab.sim.runner import build_vehicle, run_scenario


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def vehicle_only(spec: Scenario) -> None:
    v = build_vehicle(spec, np.random.default_rng(0))
    for _ in range(round(spec.duration_s / spec.inner_period_s)):
        v.sense()
        v.act(0.0)


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    run_scenario(hover_ge(), "pd")  # warm up imports and registries
    print(f"{'scenario':24s} {'controller':10s} {'s / run':>9s} {'x real time':>12s}")
    for spec in (hover_ge(), hover_ge("stochastic_ge"), multi_controller(), bebop_hover()):
        base = best_of(lambda s=spec: vehicle_only(s), repeats)
        print(f"{spec.name:24s} {'(vehicle)':10s} {base:9.4f} {spec.duration_s / base:12.0f}")
        for c in spec.controllers:
            dt = best_of(lambda s=spec, c=c: run_scenario(s, c, seed=0), repeats)
            print(f"{spec.name:24s} {c:10s} {dt:9.4f} {spec.duration_s / dt:12.0f}")


if __name__ == "__main__":
    main()
