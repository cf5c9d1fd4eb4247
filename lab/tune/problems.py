"""Tuning problems as batch objectives: every point of a batch (and every seed of a point) is
one task on the executor.

- ``ReducedObjective``: J (4.16) of the reduced model (4.1) under PD gains (Table 4.3);
- ``FullObjective``: J (4.30) of the full model (4.20) under backstepping gains;
- ``ScenarioObjective``: mean height RMSE over training seeds of a scenario row with some of
  its parameters (override paths, ``lab.campaign.overrides``) set from the point. Bounded
  parameters are optimised in an unconstrained coordinate u: v = lo + (hi - lo) / (1 + e^-u),
  or v = lo + e^u without an upper bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lab.campaign.executors import Executor
from lab.tune import tasks
from lab.tune.full_model import N_GAIN as FULL_N_GAIN
from lab.tune.full_model import BacksteppingTuning
from lab.tune.reduced_model import N_GAIN as REDUCED_N_GAIN
from lab.tune.reduced_model import PDTuning, adjoint_gradient


@dataclass
class ReducedObjective:
    problem: PDTuning
    executor: Executor
    n: int = REDUCED_N_GAIN

    def values(self, points: Sequence[np.ndarray]) -> list[float]:
        return self.executor.map(tasks.reduced_cost, [(self.problem, p) for p in points])

    def adjoint(self, x: np.ndarray, fx: float) -> np.ndarray:
        """dJ/dk by the co-state method (4.5)-(4.6), in this process."""
        return adjoint_gradient(self.problem, x)[1]


@dataclass
class FullObjective:
    problem: BacksteppingTuning
    executor: Executor
    n: int = FULL_N_GAIN

    def values(self, points: Sequence[np.ndarray]) -> list[float]:
        return self.executor.map(tasks.full_cost, [(self.problem, p) for p in points])


@dataclass(frozen=True, slots=True)
class Bounded:
    """A tuned scenario parameter at override ``path``, in [lower, upper] (upper None: no
    upper bound), starting at ``initial`` (strictly inside)."""

    path: str
    initial: float
    lower: float
    upper: float | None = None

    def __post_init__(self) -> None:
        hi = math.inf if self.upper is None else self.upper
        if not self.lower < self.initial < hi:
            raise ValueError(
                f"{self.path}: initial {self.initial} must be strictly inside "
                f"({self.lower}, {self.upper if self.upper is not None else 'inf'})"
            )

    def to_u(self, v: float) -> float:
        if self.upper is None:
            return math.log(v - self.lower)
        s = (v - self.lower) / (self.upper - self.lower)
        return math.log(s / (1.0 - s))

    def to_value(self, u: float) -> float:
        if self.upper is None:
            return self.lower + math.exp(min(u, 700.0))
        return self.lower + (self.upper - self.lower) / (1.0 + math.exp(-max(min(u, 700), -700)))


@dataclass
class ScenarioObjective:
    """Mean RMSE over ``seeds`` of row ``controller`` of ``scenario`` (with ``overrides``)
    when ``params`` take the values of the point (in u coordinates, see the module)."""

    scenario: str
    controller: str
    params: tuple[Bounded, ...]
    seeds: tuple[int, ...]
    executor: Executor
    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def n(self) -> int:
        return len(self.params)

    def initial_u(self) -> np.ndarray:
        return np.array([p.to_u(p.initial) for p in self.params])

    def values_of(self, u: np.ndarray) -> dict[str, float]:
        return {p.path: p.to_value(float(x)) for p, x in zip(self.params, u, strict=True)}

    def task_overrides(self, values: dict[str, float]) -> tuple[tuple[str, Any], ...]:
        return self.overrides + tuple(values.items())

    def rmse_by_seed(
        self, points: Sequence[np.ndarray], seeds: Sequence[int], controller: str | None = None
    ) -> np.ndarray:
        """RMSE [m], shape (points, seeds): every (point, seed) run is one task."""
        row = controller or self.controller
        jobs = [
            (self.scenario, self.task_overrides(self.values_of(u)), row, s)
            for u in points
            for s in seeds
        ]
        out = self.executor.map(tasks.scenario_rmse, jobs)
        return np.asarray(out).reshape(len(points), len(seeds))

    def values(self, points: Sequence[np.ndarray]) -> list[float]:
        return self.rmse_by_seed(points, self.seeds).mean(axis=1).tolist()
