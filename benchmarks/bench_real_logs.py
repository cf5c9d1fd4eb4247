"""The real-data case of the gap benchmark: LOW / HIGH / CHEESEMAN step runs of a 1.5 kg PX4
quadrotor (github:aurelappius/offboard at fcaa4cf, no licence: read from a path, never copied).

    python benchmarks/bench_real_logs.py --real /path/to/offboard   # or $GEBRIDGE_OFFBOARD_LOGS

Each set: train runs 01-02, test runs 03-05, the other two sets as reference flights. Prints
the verdict, its reasons, the ranking head and whether the written-down truth holds
(:mod:`lab.diagnose.real_flights`).
"""

from __future__ import annotations

import argparse
import time

from lab.diagnose.real_flights import ENV_VAR, SETS, judge, logs_dir, run_set


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--real", default=None, help=f"offboard checkout (else ${ENV_VAR})")
    parser.add_argument("--sets", default=",".join(s.name for s in SETS))
    args = parser.parse_args()
    root = logs_dir(args.real)
    if root is None:
        raise SystemExit(f"no step runs found: give --real PATH or set {ENV_VAR}")
    wanted = set(args.sets.split(","))
    results = []
    for s in SETS:
        if s.name not in wanted:
            continue
        t0 = time.perf_counter()
        r = run_set(root, s)
        v = r.verdict
        print(f"== {s.name} (truth: {s.truth}) [{time.perf_counter() - t0:.1f} s]")
        print(
            f"verdict: {v.family} ({v.effect}) {v.status}, test closure {v.closure_test:.2f}, "
            f"effect band z/R {r.band}"
        )
        for why in v.reasons:
            print(f"  why: {why}")
        for x in r.report.diagnosis.ranking[:6]:
            print(
                f"  {x.fit.effect:26s} {x.fit.family:22s} w {x.weight:.3f} dIC "
                f"{x.delta_ic:7.1f} closure {x.fit.closure_test:5.2f}"
            )
        results.append(r)
    print("== truths")
    for name, ok, what in judge(results):
        print(f"{name:10s} {'MET' if ok else 'NOT MET':8s} {what}")


if __name__ == "__main__":
    main()
