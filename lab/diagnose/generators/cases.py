"""What the independent-generator cases share: the case record, the flight heights (those of
the project's gap-bench, split by condition), and the scoring (gap-bench's own rules)."""

from __future__ import annotations

import pickle
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lab.diagnose.gapbench import HOLD_S, TEST_Z_OVER_R, TRAIN_Z_OVER_R, found_all, top1_correct
from simgap.fit import Verdict
from simgap.logs import FlightLog
from simgap.pipeline import GapReport, diagnose
from simgap.stochastic import FAMILY as STOCHASTIC_FAMILY
from simgap.vehicle import VehicleDescription

FlightSpec = tuple[tuple[float, ...], float, bool]
"""(hold heights [m], hold time [s], land at the end)."""


@dataclass(frozen=True)
class GeneratorCase:
    """One blind case of a generator: its kind, the families the diagnoser should name and
    the generator's own description of the withheld effect."""

    generator: str
    index: int
    kind: str
    truth: tuple[str, ...]
    withheld: Any
    seed: int


def split_plans(
    rotor_radius_m: float, rest_height_m: float, hold_s: float = HOLD_S
) -> tuple[list[FlightSpec], list[FlightSpec]]:
    """Train / test flights at disjoint heights (gap-bench's z/r sets): a holds flight and a
    holds-then-land flight each; no height below 2 cm above the resting height."""
    floor = rest_height_m + 0.02

    def heights(ks: Sequence[float]) -> tuple[float, ...]:
        return tuple(max(floor, rest_height_m + k * rotor_radius_m) for k in ks)

    train = [
        (heights(TRAIN_Z_OVER_R[0]), hold_s, False),
        (heights(TRAIN_Z_OVER_R[1]), hold_s, True),
    ]
    test = [(heights(TEST_Z_OVER_R[0]), hold_s, False), (heights(TEST_Z_OVER_R[1]), hold_s, True)]
    return train, test


@dataclass(frozen=True)
class GeneratorResult:
    case: GeneratorCase
    verdict: Verdict
    band: tuple[float, float] | None
    seconds: float

    @property
    def correct(self) -> bool:
        return top1_correct(self.case.kind, self.case.truth, self.verdict)

    @property
    def found_all(self) -> bool:
        return found_all(self.case.truth, self.verdict)


Flights = tuple[list[FlightLog], list[FlightLog]]


def flown(
    case: GeneratorCase, fly_case: Callable[[GeneratorCase], Flights], store: Path | None
) -> Flights:
    """The case's train and test logs: flown, or read back from ``store`` where an earlier
    run of the same case (generator, seed, index, kind, withheld effect) left them."""
    if store is None:
        return fly_case(case)
    path = store / f"{case.generator}-seed{case.seed}-case{case.index:03d}.pkl"
    if path.is_file():
        kept, flights = pickle.loads(path.read_bytes())
        if kept == case:
            return flights
    flights = fly_case(case)
    store.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps((case, flights)))
    return flights


def nominal(
    generator: str, identify: Callable[[], VehicleDescription], store: Path | None
) -> VehicleDescription:
    """The generator's nominal vehicle (``identify``: from its clean calibration flight), kept
    in ``store`` like the flights."""
    if store is None:
        return identify()
    path = store / f"{generator}-vehicle.pkl"
    if path.is_file():
        return pickle.loads(path.read_bytes())
    vehicle = identify()
    store.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(vehicle))
    return vehicle


def run_cases(
    cases: Sequence[GeneratorCase],
    fly_case: Callable[[GeneratorCase], Flights],
    vehicle: VehicleDescription,
    progress: Callable[[GeneratorResult], None] | None = None,
    store: Path | None = None,
) -> list[GeneratorResult]:
    """Fly each case with its generator (or read it from ``store``, see :func:`flown`),
    diagnose it blind (logs + nominal vehicle), score."""
    results = []
    for case in cases:
        train, test = flown(case, fly_case, store)
        t0 = time.perf_counter()
        report: GapReport = diagnose(train, test, vehicle, seed=case.seed)
        main = report.main_where
        res = GeneratorResult(
            case, report.diagnosis.verdict, main.band if main else None, time.perf_counter() - t0
        )
        if progress:
            progress(res)
        results.append(res)
    return results


def metrics(results: Sequence[GeneratorResult]) -> dict[str, Any]:
    """Top-1 on single in-library effects, pairs with both named, stochastic recognised,
    false alarms on clean flights (gap-bench's definitions)."""
    single = [r for r in results if len(r.case.truth) == 1 and r.case.kind != STOCHASTIC_FAMILY]
    pairs = [r for r in results if len(r.case.truth) == 2]
    stochastic = [r for r in results if r.case.kind == STOCHASTIC_FAMILY]
    clean = [r for r in results if r.case.kind == "none"]

    def frac(xs: Sequence[bool]) -> float | None:
        return float(np.mean(xs)) if xs else None

    return {
        "cases": len(results),
        "top1_accuracy_single": frac([r.correct for r in single]),
        "n_single": len(single),
        "pairs_found_both": frac([r.found_all for r in pairs]),
        "pairs_top1": frac([r.correct for r in pairs]),
        "n_pairs": len(pairs),
        "stochastic_recognised": frac([r.correct for r in stochastic]),
        "n_stochastic": len(stochastic),
        "false_alarm_rate_clean": frac([r.verdict.family != "none" for r in clean]),
        "n_clean": len(clean),
    }


def result_json(r: GeneratorResult) -> dict[str, Any]:
    return {
        "generator": r.case.generator,
        "index": r.case.index,
        "kind": r.case.kind,
        "truth": list(r.case.truth),
        "withheld": repr(r.case.withheld),
        "verdict_family": r.verdict.family,
        "verdict_effect": r.verdict.effect,
        "status": r.verdict.status,
        "closure_test": r.verdict.closure_test,
        "combination": [f.family for f in r.verdict.combination],
        "band": list(r.band) if r.band else [],
        "correct": r.correct,
        "found_all": r.found_all,
        "seconds": r.seconds,
    }
