"""Blind benchmark of the diagnoser on pseudo-real logs whose effect is withheld.

Each case hides one effect from the library (randomised parameters), none, two (pairs from
the library, on one channel or on two), the random GE altimeter fault process, or one that is
outside the library, in the project's simulator, on a Bebop-sized or a 1.5 kg-sized vehicle
with randomised sensor noise. Flights are split by flight AND by condition: the train flights
hold at some heights, the test flights at others (the table-pass flights at another height).
The diagnoser sees only the logs and the nominal vehicle. Scores: top-1 family accuracy
(single in-library effects), false alarms on clean flights, mean test closure (in-library),
pairs with both effects named, random altimeter faults recognised as such, out-of-library
cases called unexplained/partial, z/R band localisation, confusion matrix, and per case the
simulator re-run with the exported effects (:mod:`lab.diagnose.rerun`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core.vehicle_settings import VehicleSettings
from lab.diagnose.pseudo_real import (
    BEBOP,
    MID,
    FlightPlan,
    Hidden,
    fly,
    height_grid,
    holds_plan,
    landing_plan,
    nominal_vehicle,
    table_pass_plan,
)
from lab.diagnose.rerun import RerunResult, rerun, rerun_json
from simgap.export import fragment
from simgap.fit import Verdict
from simgap.logs import FlightLog
from simgap.pipeline import GapReport, diagnose
from simgap.stochastic import FAMILY as STOCHASTIC_FAMILY

HOLD_S = 7.0
TRAIN_Z_OVER_R = ((12.0, 6.0, 3.0, 2.0), (2.5, 8.0, 3.5, 14.0))
TEST_Z_OVER_R = ((9.0, 4.0, 2.2, 5.0), (16.0, 2.8, 7.0, 3.2))
CEILING_CLEARANCE_Z_OVER_R = ((8.0, 3.0, 1.6, 5.0), (2.2, 6.0, 1.8, 10.0))
"""Train / test hold heights as z/r (r rotor radius): disjoint sets (split by condition)."""

NEAR_GROUND = {"ground_effect_thrust", "altimeter_ground_effect", STOCHASTIC_FAMILY}
LAG_PAIR = "double:ground_effect_thrust+actuator_lag"
KIND_ORDER = (
    "ground_effect_thrust",
    "none",
    "altimeter_ground_effect",
    "actuator_lag",
    "latency",
    "drag",
    "ceiling_effect",
    "thrust_scale_drift",
    "range_surface_jump",
    "outside:scheduled",
    "double",
    STOCHASTIC_FAMILY,
    LAG_PAIR,
)


@dataclass(frozen=True)
class BenchCase:
    """One blind case: what is hidden, on which vehicle, with which flights."""

    index: int
    kind: str
    """single family name, "none", "double" / "double:<a>+<b>" (pairs), or "outside:<plugin>"."""
    truth: tuple[str, ...]
    hidden: Hidden
    airframe: VehicleSettings
    noise: dict[str, float]
    seed: int
    ceiling: bool = False
    table: bool = False

    @property
    def label(self) -> str:
        return "+".join(self.truth) if self.truth else "none"


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _hidden_for(
    kind: str, rng: np.random.Generator, airframe: VehicleSettings
) -> tuple[Hidden, tuple[str, ...]]:
    """Randomised hidden effect(s) of a case kind and the families the diagnoser should name."""
    mass_scale = airframe.mass_kg / BEBOP.mass_kg
    if kind == "ground_effect_thrust":
        choice = rng.integers(5)
        ge = [
            ("thesis", {"radius_scale": _u(rng, 3.0, 5.0)}),
            ("hayden", {"radius_scale": _u(rng, 2.0, 4.0)}),
            ("cheeseman_bennett", {"radius_scale": _u(rng, 2.5, 4.5)}),
            ("exponential", {"c_a": _u(rng, 0.2, 0.4), "c_b": _u(rng, 1.0, 2.0)}),
            ("sanchez_cuevas", {"k_b": _u(rng, 1.0, 4.0)}),
        ][int(choice)]
        return Hidden(ground_effect=ge), ("ground_effect_thrust",)
    if kind == "none":
        return Hidden(), ()
    if kind == "altimeter_ground_effect":
        amp = _u(rng, 0.05, 0.15) * (1.0 if rng.random() < 0.5 else -1.0)
        fault = ("ge_bias", {"amplitude_m": amp, "decay_z_over_r": _u(rng, 0.5, 2.0)})
        return Hidden(fault=fault), (kind,)
    if kind == "actuator_lag":
        return Hidden(effects=(("actuator_lag", {"tau_s": _u(rng, 0.01, 0.02)}),)), (kind,)
    if kind == "latency":
        return Hidden(effects=(("latency", {"delay_s": _u(rng, 0.05, 0.2)}),)), (kind,)
    if kind == "drag":
        if rng.random() < 0.5:
            eff = ("linear_drag", {"coefficient": min(_u(rng, 0.4, 1.0) * mass_scale, 2.0)})
        else:  # the plugin allows c <= 1 N s^2/m^2
            eff = ("quadratic_drag", {"coefficient": _u(rng, 0.8, 1.0)})
        return Hidden(effects=(eff,)), (kind,)
    if kind == "ceiling_effect":
        eff = ("ceiling", {"coefficient": _u(rng, 2.0, 4.0)})
        return Hidden(effects=(eff,), ceiling_m=2.0), (kind,)
    if kind == "thrust_scale_drift":
        eff = ("thrust_drift", {"rate_per_s": _u(rng, 5e-4, 1.5e-3)})
        return Hidden(effects=(eff,)), (kind,)
    if kind == "range_surface_jump":
        box = (1.0, 2.0, _u(rng, 0.3, 0.6))
        return Hidden(fault=("range_surface_jump", {}), box=box), (kind,)
    if kind == "double":
        ge = ("thesis", {"radius_scale": _u(rng, 3.0, 5.0)})
        fault = (
            "ge_bias",
            {"amplitude_m": _u(rng, 0.05, 0.15), "decay_z_over_r": _u(rng, 0.5, 2.0)},
        )
        return Hidden(ground_effect=ge, fault=fault), (
            "ground_effect_thrust",
            "altimeter_ground_effect",
        )
    if kind == "outside:scheduled":
        windows = [(t, t + _u(rng, 1.0, 3.0)) for t in (5.0, 15.0, 25.0)]
        params: dict[str, Any] = {
            "windows_s": windows,
            "low_m": 0.02,
            "high_m": 0.15,
            "sample_period_s": 0.5,
        }
        fault = ("scheduled", params)
        return Hidden(fault=fault), ()
    if kind == STOCHASTIC_FAMILY:
        params = {"rate_hz": _u(rng, 0.2, 0.4), "magnitude_m": _u(rng, 0.15, 0.3)}
        return Hidden(fault=("stochastic_ge", params)), (kind,)
    if kind == LAG_PAIR:
        ge = ("thesis", {"radius_scale": _u(rng, 3.0, 5.0)})
        lag = ("actuator_lag", {"tau_s": _u(rng, 0.01, 0.02)})
        return Hidden(ground_effect=ge, effects=(lag,)), ("ground_effect_thrust", "actuator_lag")
    raise ValueError(f"unknown gap-bench case kind {kind!r}")


def make_cases(
    n: int, seed: int = 0, kinds: Sequence[str] = KIND_ORDER, first: int = 0
) -> list[BenchCase]:
    """Cases ``first`` .. ``n - 1`` of the sequence cycling through ``kinds`` (default: every
    kind), parameters from ``seed``; the airframe alternates between Bebop-sized and 1.5
    kg-sized every cycle. (A range of cases is the same cases whatever ``first`` is.)"""
    unknown = sorted(set(kinds) - set(KIND_ORDER))
    if unknown or not kinds:
        raise ValueError(f"unknown gap-bench kinds {unknown}; choose from {', '.join(KIND_ORDER)}")
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n):
        kind = kinds[i % len(kinds)]
        airframe = BEBOP if (i // len(kinds)) % 2 == 0 else MID
        hidden, truth = _hidden_for(kind, rng, airframe)
        noise = {"altimeter_m": _u(rng, 0.001, 0.004), "vision_m": _u(rng, 0.001, 0.005)}
        cases.append(
            BenchCase(
                index=i,
                kind=kind,
                truth=truth,
                hidden=hidden,
                airframe=airframe,
                noise=noise,
                seed=int(rng.integers(2**31)),
                ceiling=kind == "ceiling_effect",
                table=kind == "range_surface_jump",
            )
        )
    return cases[first:]


def flight_plans(case: BenchCase) -> tuple[list[FlightPlan], list[FlightPlan]]:
    """Train and test flights of a case: holds, step descents and landings at disjoint heights."""
    a = case.airframe
    if case.table:
        return (
            [table_pass_plan(1.0, 3.0, 30.0), table_pass_plan(1.2, 3.0, 30.0)],
            [table_pass_plan(0.9, 3.0, 30.0), table_pass_plan(1.1, 3.0, 30.0)],
        )
    if case.ceiling:
        ceiling = case.hidden.ceiling_m or 2.0

        def below(ks: Sequence[float]) -> list[float]:
            return [ceiling - k * a.rotor_radius_m for k in ks]

        tr, te = CEILING_CLEARANCE_Z_OVER_R
        return (
            [holds_plan(below(tr), HOLD_S, 1.2), holds_plan(below(tr[::-1]), HOLD_S, 1.2)],
            [holds_plan(below(te), HOLD_S, 1.2), holds_plan(below(te[::-1]), HOLD_S, 1.2)],
        )
    start = 1.0 if a is BEBOP else 1.3
    train = [
        holds_plan(height_grid(a, TRAIN_Z_OVER_R[0]), HOLD_S, start),
        landing_plan(height_grid(a, TRAIN_Z_OVER_R[1]), HOLD_S, start),
    ]
    test = [
        holds_plan(height_grid(a, TEST_Z_OVER_R[0]), HOLD_S, start),
        landing_plan(height_grid(a, TEST_Z_OVER_R[1]), HOLD_S, start),
    ]
    return train, test


def fly_case(case: BenchCase) -> tuple[list[FlightLog], list[FlightLog]]:
    """The case's pseudo-real train and test logs (seeded by the case)."""
    rng = np.random.default_rng(case.seed)
    train_plans, test_plans = flight_plans(case)
    train = [
        fly(p, case.airframe, case.hidden, rng, case.noise, name=f"case{case.index}-train{i}")
        for i, p in enumerate(train_plans)
    ]
    test = [
        fly(p, case.airframe, case.hidden, rng, case.noise, name=f"case{case.index}-test{i}")
        for i, p in enumerate(test_plans)
    ]
    return train, test


@dataclass(frozen=True)
class CaseResult:
    case: BenchCase
    verdict: Verdict
    band: tuple[float, float] | None
    channel: str
    localised: bool | None
    seconds: float
    log_seconds: float
    rerun: RerunResult | None = None

    @property
    def predicted(self) -> str:
        return self.verdict.family

    @property
    def correct(self) -> bool:
        return top1_correct(self.case.kind, self.case.truth, self.verdict)

    @property
    def found_all(self) -> bool:
        return found_all(self.case.truth, self.verdict)


def top1_correct(kind: str, truth: Sequence[str], verdict: Verdict) -> bool:
    """Top-1 family right (single and double: the verdict names a hidden family); clean: none;
    outside the library: unexplained or partial."""
    if kind == "none":
        return verdict.family == "none"
    if kind.startswith("outside:"):
        return verdict.status in ("unexplained", "partial")
    return verdict.family in truth


def found_all(truth: Sequence[str], verdict: Verdict) -> bool:
    """Every hidden family is in the verdict (its combination, members, random fault)."""
    found = {f.family for f in verdict.combination} | {verdict.family}
    for f in verdict.combination:
        found |= {m.family for m in f.members}
    if verdict.stochastic is not None and verdict.stochastic.recognised:
        found.add(STOCHASTIC_FAMILY)
    return set(truth) <= found


def _localised(
    case: BenchCase, report: GapReport
) -> tuple[bool | None, tuple[float, float] | None, str]:
    """Does the reported z/R band hold the lowest (near-ground effects) or highest (ceiling)
    z/R flown in the test logs? None where the effect has no height signature."""
    main = report.main_where
    band = main.band if main else None
    channel = main.channel if main else ""
    truth = set(case.truth) | ({case.kind} if case.kind.startswith("outside:") else set())
    r = report.vehicle.airframe.rotor_radius_m
    chans = next(iter(report.channels_test.values()))
    heights = np.concatenate([ch.height_m for ch in chans])
    if truth & NEAR_GROUND:
        target = float(np.quantile(heights, 0.02)) / r
    elif "ceiling_effect" in truth:
        target = float(np.quantile(heights, 0.98)) / r
    else:
        return None, band, channel
    if band is None:
        return False, band, channel
    return band[0] <= target <= band[1] + 1e-9, band, channel


def run_case(case: BenchCase) -> CaseResult:
    """Fly the case, diagnose it blind (only the logs and the nominal vehicle), score it."""
    train, test = fly_case(case)
    t1 = time.perf_counter()
    report = diagnose(train, test, nominal_vehicle(case.airframe), seed=case.seed)
    t2 = time.perf_counter()
    localised, band, channel = _localised(case, report)
    log_s = sum(g.duration_s for g in (*train, *test))
    frag, _ = fragment(report.diagnosis.verdict)
    again = rerun(test, report.vehicle, frag, seed=case.seed)
    verdict = report.diagnosis.verdict
    return CaseResult(case, verdict, band, channel, localised, t2 - t1, log_s, again)


@dataclass(frozen=True)
class BenchSummary:
    results: tuple[CaseResult, ...]
    metrics: dict[str, Any] = field(default_factory=dict)


def summarise(results: Sequence[CaseResult]) -> BenchSummary:
    single = [r for r in results if len(r.case.truth) == 1 and r.case.kind != STOCHASTIC_FAMILY]
    clean = [r for r in results if r.case.kind == "none"]
    outside = [r for r in results if r.case.kind.startswith("outside:")]
    double = [r for r in results if r.case.kind.startswith("double")]
    stochastic = [r for r in results if r.case.kind == STOCHASTIC_FAMILY]
    reruns = [r.rerun for r in results if r.rerun is not None]
    in_lib = single + double
    loc = [r for r in results if r.localised is not None]

    def frac(xs: Sequence[bool]) -> float | None:
        return float(np.mean(xs)) if xs else None

    metrics = {
        "cases": len(results),
        "top1_accuracy_single": frac([r.correct for r in single]),
        "n_single": len(single),
        "false_alarm_rate_clean": frac([r.predicted != "none" for r in clean]),
        "n_clean": len(clean),
        "mean_closure_in_library": float(np.mean([r.verdict.closure_test for r in in_lib]))
        if in_lib
        else None,
        "outside_unexplained_or_partial": frac([r.correct for r in outside]),
        "n_outside": len(outside),
        "double_top1": frac([r.correct for r in double]),
        "double_found_both": frac([r.found_all for r in double]),
        "n_double": len(double),
        "stochastic_recognised": frac([r.correct for r in stochastic]),
        "n_stochastic": len(stochastic),
        "rerun_height_rmse_before_m": float(np.mean([x.rmse_before_m for x in reruns]))
        if reruns
        else None,
        "rerun_height_rmse_after_m": float(np.mean([x.rmse_after_m for x in reruns]))
        if reruns
        else None,
        "localisation_agreement": frac([bool(r.localised) for r in loc]),
        "n_localisable": len(loc),
        "diagnose_seconds_per_10min_log": float(
            np.mean([r.seconds / r.log_seconds * 600.0 for r in results])
        )
        if results
        else None,
    }
    return BenchSummary(tuple(results), metrics)


def true_label(case: BenchCase) -> str:
    """The confusion-matrix row of a case: its hidden families, "none" or "outside:<plugin>"."""
    return case.kind if case.kind.startswith("outside:") else case.label


def confusion(results: Sequence[CaseResult]) -> tuple[list[str], list[str], np.ndarray]:
    """Rows: true label; columns: verdict family; entries: case counts."""
    rows = sorted({true_label(r.case) for r in results})
    cols = sorted({r.predicted for r in results})
    m = np.zeros((len(rows), len(cols)), dtype=int)
    for r in results:
        m[rows.index(true_label(r.case)), cols.index(r.predicted)] += 1
    return rows, cols, m


def run_bench(
    n_cases: int,
    seed: int = 0,
    progress: Callable[[CaseResult], None] | None = None,
    kinds: Sequence[str] = KIND_ORDER,
    first: int = 0,
) -> BenchSummary:
    results = []
    for case in make_cases(n_cases, seed, kinds, first):
        res = run_case(case)
        if progress:
            progress(res)
        results.append(res)
    return summarise(results)


def summary_json(summary: BenchSummary) -> dict[str, Any]:
    rows, cols, m = confusion(summary.results)
    return {
        "metrics": summary.metrics,
        "confusion": {"rows_true": rows, "cols_predicted": cols, "counts": m.tolist()},
        "cases": [
            {
                "index": r.case.index,
                "kind": r.case.kind,
                "truth": list(r.case.truth),
                "hidden": {
                    "ground_effect": r.case.hidden.ground_effect,
                    "fault": r.case.hidden.fault,
                    "effects": [list(e) for e in r.case.hidden.effects],
                },
                "vehicle": r.case.airframe.name,
                "verdict_family": r.verdict.family,
                "verdict_effect": r.verdict.effect,
                "status": r.verdict.status,
                "closure_test": r.verdict.closure_test,
                "combination": [f.family for f in r.verdict.combination],
                "channel": r.channel,
                "band": list(r.band) if r.band else [],
                "localised": r.localised,
                "correct": r.correct,
                "found_all": r.found_all,
                "seconds": r.seconds,
                "rerun": rerun_json(r.rerun) if r.rerun else None,
            }
            for r in summary.results
        ],
    }
