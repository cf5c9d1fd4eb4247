"""Evidence between two models of one channel on flights they were not fitted on.

- :func:`paired_test`: equal predictive accuracy of two models, on the loss differential
  d = gap_a^2 - gap_b^2 (the two models' gap series, same window), two ways, Bonferroni over
  both: (1) Diebold-Mariano: the mean of d over all samples, its variance each flight's
  variance of d times its integrated autocorrelation time (flights independent), so slowly
  varying residuals count as few samples; (2) with three flights or more, the flights as
  replicates: a one-sample t-test of the per-flight means of d (n - 1 degrees of freedom),
  which holds however correlated the samples within a flight are. One-sided p-values for
  "b predicts better" and "a predicts better".
- :func:`correction_correlation`: how alike two models' corrections to the nominal model are
  on the same samples (Pearson r). Two effects that change the prediction alike on the train
  flights and that the test flights do not separate are confounded there.
- :data:`SEPARATE_BY`: what flight would separate two confounded families.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.special import erfc
from scipy.stats import t as student_t

from plugins.base import FloatArray
from simgap.channels import Channel
from simgap.where import gap_series, integrated_autocorrelation

ALPHA = 0.01
"""A paired test decides at this one-sided level."""
CONFOUND_R = 0.5
"""Corrections that correlate at least this much are "alike" (see the module docstring)."""


@dataclass(frozen=True, slots=True)
class PairedTest:
    """Model b against model a on the same flights: gaps [channel unit], z score, p-value
    (one-sided, b better), effective number of independent samples."""

    gap_a: float
    gap_b: float
    z: float
    p_b_better: float
    p_a_better: float
    n_eff: float
    flights: tuple[str, ...]

    @property
    def b_better(self) -> bool:
        return self.p_b_better < ALPHA

    @property
    def a_better(self) -> bool:
        return self.p_a_better < ALPHA

    def better(self, min_gap: float) -> str:
        """"a", "b" or "" (neither): significantly better and by at least ``min_gap`` [channel
        unit] of gap (a difference too small to matter decides nothing)."""
        if abs(self.gap_a - self.gap_b) < min_gap:
            return ""
        return "b" if self.b_better else "a" if self.a_better else ""

    @property
    def p(self) -> float:
        """The p-value of the direction the data lean to."""
        return min(self.p_a_better, self.p_b_better)


def paired_test(
    channels: Sequence[Channel],
    after_a: Sequence[FloatArray],
    after_b: Sequence[FloatArray],
    window_s: float,
) -> PairedTest:
    """Diebold-Mariano test of model b against model a (residuals after each) on ``channels``."""
    ds, ga, gb = [], [], []
    var_sum, n_eff = 0.0, 0.0
    for ch, ra, rb in zip(channels, after_a, after_b, strict=True):
        sa, sb = gap_series(ch, ra, window_s), gap_series(ch, rb, window_s)
        d = sa**2 - sb**2
        tau = integrated_autocorrelation(d)
        var_sum += len(d) * float(np.var(d)) * tau
        n_eff += len(d) / tau
        ds.append(d)
        ga.append(sa)
        gb.append(sb)
    d_all = np.concatenate(ds)
    n = len(d_all)
    mean = float(np.mean(d_all))
    se = math.sqrt(var_sum) / n if n else 0.0
    z = mean / se if se > 0 else (math.inf if mean > 0 else 0.0)
    p_b = [0.5 * float(erfc(z / math.sqrt(2.0)))]
    p_a = [1.0 - p_b[0]]
    if len(ds) >= 3:
        means = np.array([float(np.mean(d)) for d in ds])
        sd = float(np.std(means, ddof=1))
        t = float(np.mean(means)) / (sd / math.sqrt(len(means))) if sd > 0 else z
        p_b.append(float(student_t.sf(t, len(means) - 1)))
        p_a.append(float(student_t.cdf(t, len(means) - 1)))
    k = len(p_b)
    rms = [float(np.sqrt(np.mean(np.concatenate(x) ** 2))) for x in (ga, gb)]
    return PairedTest(
        rms[0], rms[1], z, min(1.0, k * min(p_b)), min(1.0, k * min(p_a)), n_eff,
        tuple(ch.log for ch in channels),
    )  # fmt: skip


def correction_correlation(
    channels: Sequence[Channel],
    change_a: Sequence[FloatArray],
    change_b: Sequence[FloatArray],
    window_s: float,
) -> float:
    """Pearson r of two models' corrections to the nominal prediction (gap-window means)."""
    a, b = (
        np.concatenate([gap_series(ch, x, window_s) for ch, x in zip(channels, c, strict=True)])
        for c in (change_a, change_b)
    )
    sa, sb = float(np.std(a)), float(np.std(b))
    if sa <= 0.0 or sb <= 0.0:
        return 0.0
    return float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))


TIME_LIKE = frozenset({"thrust_scale_drift"})
HEIGHT_LIKE = frozenset({"ground_effect_thrust", "ceiling_effect", "altimeter_ground_effect"})


def separate_by(family_a: str, family_b: str) -> str:
    """What flights would tell two confounded families apart."""
    pair = {family_a, family_b}
    if pair & TIME_LIKE and pair & HEIGHT_LIKE:
        return (
            "a time trend and a height law move together in a flight that steps one way: fly "
            "the steps in the other order (up, not down), hold one low height for long, or "
            "fly the same vehicle and battery away from the ground"
        )
    return (
        "flights whose inputs move these two effects apart (other heights, speeds or "
        "command rates than the train flights)"
    )
