"""Scores of one run: height-error statistics and detection precision/recall against the truth.

Detection is scored two ways against the recorded fault truth, on the outer-loop samples (a
sample is *fault-present* when the true delta satisfies |delta| >= the truth threshold, and
*flagged* when the detector's fault flag is set):

- per sample: precision = flagged and present / flagged, recall = flagged and present /
  present (every sample counts, so onset and release lags cost);
- per episode: a truth episode is a maximal run of consecutive fault-present samples, a flag
  episode a maximal run of consecutive flagged samples. Episode recall = truth episodes that
  at least one flagged sample overlaps / truth episodes; episode precision = flag episodes
  that overlap at least one fault-present sample / flag episodes (a chattering flag makes
  many flag episodes, a false alarm one that overlaps nothing).
"""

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
    when the detector's fault flag is set; episode_precision / episode_recall and the counts
    n_fault_episodes / n_flag_episodes: per episode (see the module). NaN when undefined (no
    flag / no fault).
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
    episode_precision: float = math.nan
    episode_recall: float = math.nan
    n_fault_episodes: int = 0
    n_flag_episodes: int = 0

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _ratio(num: int, den: int) -> float:
    return num / den if den else math.nan


def episodes(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of the maximal runs of True in ``mask``."""
    m = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(m[1:] != m[:-1])
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def episode_scores(flagged: np.ndarray, present: np.ndarray) -> tuple[float, float, int, int]:
    """(episode precision, episode recall, truth episodes, flag episodes); see the module."""
    faults, flags = episodes(present), episodes(flagged)
    hit_faults = sum(bool(flagged[a:b].any()) for a, b in faults)
    true_flags = sum(bool(present[a:b].any()) for a, b in flags)
    return (
        _ratio(true_flags, len(flags)),
        _ratio(hit_faults, len(faults)),
        len(faults),
        len(flags),
    )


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
    ep_precision, ep_recall, n_faults, n_flags = episode_scores(flagged, present)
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
        episode_precision=ep_precision,
        episode_recall=ep_recall,
        n_fault_episodes=n_faults,
        n_flag_episodes=n_flags,
    )
