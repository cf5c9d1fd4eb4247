"""Scores of a flown mission (its :class:`~gcs.record.columns.Columns` rows): altitude RMSE,
detection precision/recall, SLAM trajectory error."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gcs.record.columns import Columns
from gcs.record.run_metrics import score
from gcs.slam.evaluation import ate_rmse, rigid_alignment


@dataclass(frozen=True, slots=True)
class TrajectoryError:
    """evo-style ATE (RMSE after a rigid SE(3) alignment) and RPE over ``rpe_step`` samples [m];
    ``ate_fraction`` = ATE / true path length; ``z_rmse_m``: altitude error without alignment."""

    ate_m: float
    ate_fraction: float
    rpe_m: float
    z_rmse_m: float
    path_length_m: float


def trajectory_error(est_m: np.ndarray, true_m: np.ndarray, rpe_step: int = 15) -> TrajectoryError:
    """Compare (N, 3) estimated and true positions sampled at the same instants (the SLAM frame's
    origin is below the vehicle at initialisation, hence the rigid alignment for ATE / RPE)."""
    if len(est_m) < 3 or len(est_m) != len(true_m):
        nan = math.nan
        return TrajectoryError(nan, nan, nan, nan, nan)
    rot, _ = rigid_alignment(est_m, true_m)
    path = float(np.sum(np.linalg.norm(np.diff(true_m, axis=0), axis=1)))
    k = max(1, min(rpe_step, len(est_m) - 1))
    d_est, d_true = (est_m[k:] - est_m[:-k]) @ rot.T, true_m[k:] - true_m[:-k]
    ate = ate_rmse(est_m, true_m, align=True)
    return TrajectoryError(
        ate_m=ate,
        ate_fraction=ate / path if path > 0 else math.nan,
        rpe_m=float(np.sqrt(np.mean(np.sum((d_est - d_true) ** 2, axis=1)))),
        z_rmse_m=float(np.sqrt(np.mean((est_m[:, 2] - true_m[:, 2]) ** 2))),
        path_length_m=path,
    )


NO_TRUTH = "no truth: z_ref - z_vision (SLAM), the control error, not the height error"


def altitude_scores(
    rows: Columns, rmse_from_s: float, truth_threshold_m: float, truth_source: str
) -> dict[str, float | int | str]:
    """RMSE and peak of the height error z_ref - truth_z from ``rmse_from_s`` (``rmse_against``
    names ``truth_source``), and detection precision/recall against the recorded fault truth
    over the whole flight (every vision-rate row; ``delta_true`` is the newest ALT_DELTA the
    SITL sent when the row was made): per sample (``precision`` / ``recall``) and per episode
    (``episode_precision`` / ``episode_recall``), as defined in :mod:`gcs.record.run_metrics`.

    Without truth there is no height error: ``rmse`` and ``max_error`` are NaN and the same
    statistics of z_ref - z_vision are ``rmse_vs_slam`` / ``max_error_vs_slam``."""
    t = rows.column("t")
    truth = rows.column("truth_z")
    has_truth = bool(np.isfinite(truth).any())
    z = truth if has_truth else rows.column("z_vision")
    ok = np.isfinite(z)
    delta = np.nan_to_num(rows.column("delta_true"))
    flagged = rows.column("fault_flag") > 0.5
    against = truth_source if has_truth else NO_TRUTH
    if not ok.any() or not (t[ok] >= rmse_from_s).any():
        return dict.fromkeys(
            ("rmse", "precision", "recall", "episode_precision", "episode_recall", "max_error"),
            math.nan,
        ) | {"rmse_against": against}
    m = score(
        t[ok],
        (rows.column("z_ref") - z)[ok],
        flagged[ok],
        delta[ok],
        rmse_from_s,
        truth_threshold_m,
    )
    has_fault_truth = bool(np.isfinite(rows.column("delta_true")).any())
    errors: dict[str, float | int | str] = (
        {"rmse": m.rmse_m, "max_error": m.max_abs_error_m}
        if has_truth
        else {
            "rmse": math.nan,
            "max_error": math.nan,
            "rmse_vs_slam": m.rmse_m,
            "max_error_vs_slam": m.max_abs_error_m,
        }
    )
    return errors | {
        "rmse_against": against,
        "precision": m.precision if has_fault_truth else math.nan,
        "recall": m.recall if has_fault_truth else math.nan,
        "episode_precision": m.episode_precision if has_fault_truth else math.nan,
        "episode_recall": m.episode_recall if has_fault_truth else math.nan,
        "fault_episodes": m.n_fault_episodes if has_fault_truth else 0,
    }
