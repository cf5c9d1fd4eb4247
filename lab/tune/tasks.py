"""Module-level (picklable) cost evaluations that the executors run in their workers."""

from __future__ import annotations

from typing import Any

import numpy as np

from lab.campaign.expand import RunTask
from lab.campaign.worker import execute
from lab.tune import full_model, reduced_model


def reduced_cost(args: tuple[reduced_model.PDTuning, np.ndarray]) -> float:
    """J (4.16) of the reduced model under PD gains."""
    problem, gains = args
    return reduced_model.cost(problem, gains)


def full_cost(args: tuple[full_model.BacksteppingTuning, np.ndarray]) -> float:
    """J (4.30) of the full model under backstepping gains."""
    problem, gains = args
    return full_model.cost(problem, gains)


def scenario_rmse(args: tuple[str, tuple[tuple[str, Any], ...], str, int]) -> float:
    """Height RMSE [m] of one scenario run: (scenario, overrides, controller row, seed)."""
    scenario, overrides, controller, seed = args
    return float(execute(RunTask("", scenario, controller, seed, overrides, ()))["rmse_m"])
