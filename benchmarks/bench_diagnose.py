"""Speed of ``gcs diagnose`` on a 10-minute 200 Hz log (target: < 60 s), against a baseline
measured in the same run: loading the same log from CSV (what any analysis has to pay).

    /work/venv/bin/python benchmarks/bench_diagnose.py [--minutes 10]

The log is flown by the project's simulator (ground-effect thrust hidden), written as CSV,
then diagnosed with the first half of the flight time as one train flight and the second as
a test flight (split by flight: two separate simulated flights).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from lab.diagnose.pseudo_real import BEBOP, Hidden, fly, height_grid, holds_plan, nominal_vehicle
from simgap.logs import load_log, write_log
from simgap.pipeline import diagnose


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args()
    heights = height_grid(BEBOP, (12.0, 6.0, 3.0, 2.0, 8.0, 4.0))
    hold_s = 10.0
    n_cycles = max(1, round(args.minutes * 60.0 / (hold_s * len(heights))))
    plan = holds_plan(heights * n_cycles, hold_s, 1.0)
    hidden = Hidden(ground_effect=("thesis", {}))
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    flights = [fly(plan, BEBOP, hidden, rng, name=f"flight{i}") for i in range(2)]
    t_fly = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        paths = [Path(tmp) / f"{g.name}.csv" for g in flights]
        for g, p in zip(flights, paths, strict=True):
            write_log(g, p)
        t0 = time.perf_counter()
        logs = [load_log(p) for p in paths]
        t_load = (time.perf_counter() - t0) / 2.0
    t0 = time.perf_counter()
    report = diagnose([logs[0]], [logs[1]], nominal_vehicle(BEBOP))
    t_diag = time.perf_counter() - t0
    minutes = logs[0].duration_s / 60.0
    rate = (logs[0].n - 1) / logs[0].duration_s
    per_log = t_diag / 2.0
    v = report.diagnosis.verdict
    print(
        f"log: {minutes:.1f} min at {rate:.0f} Hz, {logs[0].n} rows per flight "
        f"(simulated in {t_fly:.0f} s)"
    )
    print(f"baseline  load CSV per log: {t_load:.2f} s")
    print(
        f"diagnose  2 logs (1 train + 1 test): {t_diag:.1f} s = {per_log:.1f} s per log "
        f"({per_log / t_load:.1f} x loading it); target < 60 s per 10-minute log"
    )
    print(f"verdict: {v.family} ({v.effect}), {v.status}, closure {100 * v.closure_test:.0f} %")


if __name__ == "__main__":
    main()
