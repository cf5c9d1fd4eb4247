"""A small blind gap-bench: hidden effects in the simulator, found without being told."""

from __future__ import annotations

import numpy as np
import pytest

from lab.diagnose.gapbench import (
    KIND_ORDER,
    confusion,
    make_cases,
    run_case,
    summarise,
    summary_json,
)
from lab.diagnose.pseudo_real import BEBOP, Hidden, fly, holds_plan

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset


def test_same_seed_gives_bit_identical_logs() -> None:
    plan = holds_plan([1.0, 0.6], 1.5, 1.0)
    hidden = Hidden(fault=("stochastic_ge", {}))
    a = fly(plan, BEBOP, hidden, np.random.default_rng(7))
    b = fly(plan, BEBOP, hidden, np.random.default_rng(7))
    c = fly(plan, BEBOP, hidden, np.random.default_rng(8))
    assert all(np.array_equal(a[k], b[k]) for k in a.columns)
    assert not np.array_equal(a["alt"], c["alt"])


def test_cases_cycle_through_the_kinds_with_random_parameters() -> None:
    n = len(KIND_ORDER)
    cases = make_cases(n + 2, seed=1)
    kinds = [c.kind for c in cases]
    assert kinds[0] == "ground_effect_thrust" and "none" in kinds and "double" in kinds
    assert cases[n].kind == cases[0].kind and cases[n].airframe is not cases[0].airframe
    assert cases[0].hidden != cases[n].hidden
    # a range of cases is the same cases, so ranges can run in parallel
    assert make_cases(n + 2, seed=1, first=n)[0] == cases[n]


def test_small_blind_bench() -> None:
    """Ground-effect thrust, a clean vehicle and an altimeter GE bias, diagnosed blind."""
    results = [run_case(c) for c in make_cases(3, seed=0)]
    for r in results:
        assert r.correct, (r.case.kind, r.verdict)
    ge, clean, alt = results
    assert ge.verdict.closure_test >= 0.8 and alt.verdict.closure_test >= 0.8
    assert ge.localised and alt.localised
    assert clean.verdict.status == "no_gap"
    summary = summarise(results)
    assert summary.metrics["top1_accuracy_single"] == 1.0
    assert summary.metrics["false_alarm_rate_clean"] == 0.0
    rows, cols, m = confusion(results)
    assert m.sum() == 3 and np.trace(m) == 3 and rows == cols
    assert summary_json(summary)["confusion"]["counts"] == m.tolist()
