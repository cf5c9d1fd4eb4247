"""The real-data case of the gap benchmark: LOW / HIGH / CHEESEMAN step runs of a 1.5 kg PX4
quadrotor (github:aurelappius/offboard at fcaa4cf, no licence: read from a path, never copied).

    python benchmarks/bench_real_logs.py --real OFFBOARD_AT_fcaa4cf:OFFBOARD_AT_HEAD
    # or GEBRIDGE_OFFBOARD_LOGS=...:... (either checkout alone runs its group)

Each set: train runs 01-02, test runs 03-05, the other two sets as reference flights. Prints
the verdict, its reasons, the ranking head and whether the written-down truth holds
(:mod:`lab.diagnose.real_flights`).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

from lab.diagnose.real_flights import (
    ENV_VAR,
    SETS,
    THESIS_SETS,
    RealSet,
    SetResult,
    hovering_file,
    judge,
    judge_thesis,
    judge_withheld,
    logs_dir,
    run_hovering,
    run_set,
    run_withheld_latency,
    thesis_dir,
)


def _run(root: Path, sets: Sequence[RealSet], wanted: set[str]) -> list[SetResult]:
    results = []
    for s in sets:
        if wanted and s.name not in wanted:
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
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--real", default=None, help=f"offboard checkout (else ${ENV_VAR})")
    parser.add_argument("--sets", default="", help="only these sets (comma separated)")
    parser.add_argument("--no-thesis", action="store_true", help="skip the thesis group")
    args = parser.parse_args()
    root, thesis = logs_dir(args.real), thesis_dir(args.real)
    if root is None and thesis is None:
        raise SystemExit(f"no step runs found: give --real PATH[:PATH] or set {ENV_VAR}")
    wanted = set(args.sets.split(",")) if args.sets else set()
    if root is not None:
        results = _run(root, SETS, wanted)
        print("== truths (step runs, fcaa4cf)")
        for name, ok, what in judge(results):
            print(f"{name:10s} {'MET' if ok else 'NOT MET':8s} {what}")
        if not wanted or "LOW+latency" in wanted:
            two = run_withheld_latency(root)
            plain = next((r for r in results if r.set.name == "LOW"), None)
            ok, what = judge_withheld(two, plain)
            for why in two.verdict.reasons:
                print(f"  why: {why}")
            print(f"{'LOW+lat':10s} {'MET' if ok else 'NOT MET':8s} {what}")
    if thesis is not None and not args.no_thesis:
        results = _run(thesis, THESIS_SETS, wanted)
        print("== truths (thesis step responses, HEAD)")
        for name, ok2, what in judge_thesis(results):
            word = "reported" if ok2 is None else "MET" if ok2 else "NOT MET"
            print(f"{name:16s} {word:8s} {what}")
    hover = hovering_file(args.real)
    if hover is not None and not args.no_thesis and (not wanted or "HOVERING" in wanted):
        h = run_hovering(hover)
        v = h.verdict
        print(f"== HOVERING (truth: {h.set.truth})")
        print(f"verdict: {v.family} ({v.effect}) {v.status}, test closure {v.closure_test:.2f}")
        for why in v.reasons:
            print(f"  why: {why}")
        for x in h.report.diagnosis.ranking[:6]:
            print(
                f"  {x.fit.effect:26s} {x.fit.family:22s} w {x.weight:.3f} dIC "
                f"{x.delta_ic:7.1f} closure {x.fit.closure_test:5.2f}"
            )


if __name__ == "__main__":
    main()
