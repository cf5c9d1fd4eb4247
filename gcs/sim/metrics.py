"""Scores of one run: height-error statistics and detection precision/recall against the truth."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class RunMetrics:
    """Height error e = z_ref - truth_z (eq. 5.2) over outer-loop samples with t >= rmse_from_s:
    rmse_m, mean_error_m, std_error_m (population std, so rmse^2 = mean^2 + std^2, as in
    Table 5.3) and max_abs_error_m; rmse_full_m: the RMSE over the whole run.
    precision / recall: per outer-loop sample, a sample is fault-present when the true delta
    of the altimeter sample taken at that instant satisfies |delta| >= threshold, and flagged
    when the detector's fault flag is set. NaN when undefined (no flag / no fault).
    """

    rmse_m: float
    rmse_full_m: float
    mean_error_m: float
    std_error_m: float
    max_abs_error_m: float
    precision: float
    recall: float
    flagged_fraction: float
    fault_fraction: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _ratio(num: int, den: int) -> float:
    return num / den if den else math.nan


def score(
    t_s: np.ndarray,
    error_m: np.ndarray,
    flagged: np.ndarray,
    delta_true_m: np.ndarray,
    rmse_from_s: float,
    truth_threshold_m: float,
) -> RunMetrics:
    window = error_m[t_s >= rmse_from_s - 1e-9]
    present = np.abs(delta_true_m) >= truth_threshold_m
    tp = int(np.count_nonzero(flagged & present))
    return RunMetrics(
        rmse_m=float(np.sqrt(np.mean(window**2))),
        rmse_full_m=float(np.sqrt(np.mean(error_m**2))),
        mean_error_m=float(np.mean(window)),
        std_error_m=float(np.std(window)),
        max_abs_error_m=float(np.max(np.abs(window))),
        precision=_ratio(tp, int(np.count_nonzero(flagged))),
        recall=_ratio(tp, int(np.count_nonzero(present))),
        flagged_fraction=float(np.mean(flagged)),
        fault_fraction=float(np.mean(present)),
    )
