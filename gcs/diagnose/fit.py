"""Which effect: fit every candidate on the train logs, score it on the test logs, rank by an
information criterion with weights that read as probabilities, combine greedily, and call the
result explained, partial or unexplained.

- Fit: ``scipy.optimize.least_squares`` on the raw residual of the train logs, parameters
  normalised to their ParamSpec bounds, three starts. 95 % intervals from the Jacobian, the
  residual variance widened by the residual's integrated autocorrelation time.
- Score: the gap is the RMS of the residual on the test logs, averaged over the channel's
  gap window (1 s for the noisy sensor channels, so noise averages out and a systematic
  disagreement stays; the dynamics residual is already low-passed and is taken as it is, so
  fast effects such as actuator lag stay visible); closure_test = 1 - gap_after / gap_before.
- Rank: AIC on the test logs, IC = n_eff ln(gap^2 + g0^2) + 2 k, n_eff = test samples /
  max(noise correlation time, gap window), g0 the channel's practical gap (a gap far below it
  is as good as none, however precisely it is measured). A single-effect model changes only its
  own channel, so IC differences to "none" are comparable across channels. Weights are Akaike
  weights with a prior that is uniform over families (then over the members of a family), so a
  family with many models is not favoured for its size.
- Verdict: only channels whose gap is significant (:mod:`gcs.diagnose.where`) may be blamed; a
  candidate must beat "none" by ``MIN_DELTA_IC``. Closure >= 0.8 is "explained", >= 0.5
  "partial", below that "unexplained" (the best leaves most of the gap).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from gcs.diagnose.candidates import Candidate, Library
from gcs.diagnose.channels import PRACTICAL_GAP, Channel
from gcs.diagnose.where import (
    WINDOW_S,
    ChannelWhere,
    gap_rms,
    integrated_autocorrelation,
)
from plugins.base import FloatArray, ParamSpec

EXPLAINED_CLOSURE = 0.8
PARTIAL_CLOSURE = 0.5
MIN_DELTA_IC = 6.0
"""A candidate must lower the IC of "none" by this much (weight ratio e^3 = 20) to be blamed."""
MAX_EFFECTS = 3
MIN_CLOSURE_GAIN = 0.1
SCAN = (0.0, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 0.75, 1.0)
"""Scanned start points (fraction of each parameter's range, all parameters together, plus
the ParamSpec defaults); dense near the lower bound, where delays and lags of a few ms sit and
where a periodic command makes the cost ripple."""
N_STARTS = 3
"""Least squares runs from the best scanned points."""
MAX_NFEV = 80


@dataclass(frozen=True)
class FitResult:
    """A candidate (or a combination, members > 1) fitted on train and scored on test."""

    members: tuple[Candidate, ...]
    params: Mapping[str, float]
    ci95: Mapping[str, tuple[float, float]]
    channel: str
    gap_before: float
    gap_after: float
    ic: float
    k: int
    n_eff: float
    residual_after: tuple[FloatArray, ...] = field(repr=False)
    window_s: float = WINDOW_S

    @property
    def effect(self) -> str:
        return "+".join(m.effect for m in self.members)

    @property
    def family(self) -> str:
        return self.members[0].family

    @property
    def closure_test(self) -> float:
        if self.gap_before <= 0.0:
            return 0.0
        return 1.0 - self.gap_after / self.gap_before


@dataclass(frozen=True)
class Ranked:
    """A single-effect fit with its weight and IC difference to "none"."""

    fit: FitResult
    weight: float
    delta_ic: float


@dataclass(frozen=True)
class Verdict:
    """The diagnosis. status: no_gap, explained, partial or unexplained."""

    family: str
    effect: str
    channel: str
    status: str
    closure_test: float
    combination: tuple[FitResult, ...]
    unexplained_channels: tuple[str, ...] = ()
    """Channels with a significant gap that no library effect explains."""

    @property
    def explained(self) -> bool:
        return self.status in ("explained", "no_gap")


def status_of(closure: float) -> str:
    if closure >= EXPLAINED_CLOSURE:
        return "explained"
    if closure >= PARTIAL_CLOSURE:
        return "partial"
    return "unexplained"


# -- fitting one model ----------------------------------------------------------------------


@dataclass(frozen=True)
class _Model:
    """Members combined on one channel: pred = pred_1 + sum_i>1 (pred_i - pred_none)."""

    members: tuple[Candidate, ...]
    none: Candidate
    specs: Mapping[str, ParamSpec]

    @classmethod
    def of(cls, members: Sequence[Candidate], none: Candidate) -> _Model:
        specs: dict[str, ParamSpec] = {}
        for i, m in enumerate(members):
            for k, s in m.specs.items():
                specs[k if (i == 0 or k == "thrust_scale") else f"{m.effect}.{k}"] = s
        return cls(tuple(members), none, specs)

    def member_params(self, i: int, p: Mapping[str, float]) -> dict[str, float]:
        m = self.members[i]
        return {k: p[k if (i == 0 or k == "thrust_scale") else f"{m.effect}.{k}"] for k in m.specs}

    def predict(self, ch: Channel, p: Mapping[str, float]) -> FloatArray:
        out = self.members[0].predict(ch, self.member_params(0, p))
        if len(self.members) > 1:
            base = self.none.predict(ch, {k: p[k] for k in self.none.specs})
            for i in range(1, len(self.members)):
                out = out + self.members[i].predict(ch, self.member_params(i, p)) - base
        return out


def _to_params(specs: Mapping[str, ParamSpec], u: FloatArray) -> dict[str, float]:
    return {
        k: s.lower + float(ui) * (s.upper - s.lower)
        for (k, s), ui in zip(specs.items(), u, strict=True)
    }


def _starts(specs: Mapping[str, ParamSpec]) -> list[FloatArray]:
    default = [
        (min(max(s.default, s.lower), s.upper) - s.lower) / (s.upper - s.lower)
        for s in specs.values()
    ]
    out = [np.asarray(default, dtype=np.float64)]
    for start in SCAN:
        # the nuisance thrust scale stays at its default; the effect parameters scan
        u = [d if k == "thrust_scale" else start for d, k in zip(default, specs, strict=True)]
        out.append(np.asarray(u, dtype=np.float64))
    return out


def fit_model(
    model: _Model, train: Sequence[Channel]
) -> tuple[dict[str, float], dict[str, tuple[float, float]]]:
    """Least-squares fit on the train channels: parameters and 95 % intervals."""
    specs = {k: s for k, s in model.specs.items() if s.upper > s.lower}
    fixed = {k: s.lower for k, s in model.specs.items() if s.upper <= s.lower}
    if not specs:
        return fixed, {k: (v, v) for k, v in fixed.items()}

    def fun(u: FloatArray) -> FloatArray:
        p = {**fixed, **_to_params(specs, u)}
        try:
            return np.concatenate([ch.measured - model.predict(ch, p) for ch in train])
        except ValueError:  # a plugin rejected the point (e.g. an invalid combination)
            n = sum(len(ch.t) for ch in train)
            return np.full(n, 1e3)

    starts = sorted(_starts(specs), key=lambda u: float(np.sum(fun(u) ** 2)))
    best = None
    for u0 in starts[:N_STARTS]:
        res = least_squares(
            fun, u0, bounds=(0.0, 1.0), x_scale=1.0, diff_step=1e-3, max_nfev=MAX_NFEV
        )
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    params = {**fixed, **_to_params(specs, best.x)}
    ci = _intervals(specs, best, train)
    ci.update({k: (v, v) for k, v in fixed.items()})
    return params, ci


def _intervals(
    specs: Mapping[str, ParamSpec], res, train: Sequence[Channel]
) -> dict[str, tuple[float, float]]:
    """95 % intervals from J^T J, widened by the autocorrelation time of the residual."""
    n, k = len(res.fun), len(specs)
    tau = 1.0
    start = 0
    taus = []
    for ch in train:
        seg = res.fun[start : start + len(ch.t)]
        start += len(ch.t)
        taus.append(integrated_autocorrelation(seg))
    tau = float(np.mean(taus)) if taus else 1.0
    s2 = 2.0 * res.cost / max(n - k, 1)
    cov = np.linalg.pinv(res.jac.T @ res.jac) * s2 * tau
    out = {}
    for i, (name, s) in enumerate(specs.items()):
        half = 1.96 * math.sqrt(max(float(cov[i, i]), 0.0)) * (s.upper - s.lower)
        v = s.lower + float(res.x[i]) * (s.upper - s.lower)
        out[name] = (v - half, v + half)
    return out


def _n_eff(test: Sequence[Channel], window_s: float, tau_samples: float) -> float:
    """Independent samples in the test gap series: samples / max(noise correlation time,
    averaging window), the noise being the residual with its z/R, phase and time structure
    removed (:mod:`gcs.diagnose.where`), not the gap itself."""
    n_eff = 0.0
    for ch in test:
        window = window_s / ch.dt_s if ch.dt_s > 0 else 1.0
        n_eff += len(ch.t) / max(tau_samples, window, 1.0)
    return max(n_eff, 2.0)


def evaluate(
    members: Sequence[Candidate],
    none: Candidate,
    train: Sequence[Channel],
    test: Sequence[Channel],
    tau_samples: float,
    window_s: float | None = None,
) -> FitResult:
    """Fit on ``train``, score on ``test`` (one channel) on the first member's gap window."""
    window = members[0].gap_window_s if window_s is None else window_s
    model = _Model.of(members, none)
    params, ci = fit_model(model, train)
    after = tuple(ch.measured - model.predict(ch, params) for ch in test)
    before = gap_rms(test, None, window)
    gap = gap_rms(test, after, window)
    n_eff = _n_eff(test, window, tau_samples)
    k = sum(1 for s in model.specs.values() if s.upper > s.lower)
    floor = PRACTICAL_GAP[test[0].name]
    ic = n_eff * math.log(gap**2 + floor**2) + 2.0 * k
    return FitResult(
        tuple(members), params, ci, test[0].name, before, gap, ic, k, n_eff, after, window
    )


# -- ranking and verdict -----------------------------------------------------------------------


@dataclass(frozen=True)
class Diagnosis:
    """Ranking (single effects, best first) and verdict; none_by_channel: the baseline fits."""

    ranking: tuple[Ranked, ...]
    verdict: Verdict
    none_by_channel: Mapping[str, FitResult]


def rank_and_decide(
    library: Library,
    train: Mapping[str, Sequence[Channel]],
    test: Mapping[str, Sequence[Channel]],
    where: Mapping[str, ChannelWhere],
) -> Diagnosis:
    """Fit every candidate, rank, and decide (see the module docstring)."""
    channels = [c for c in test if c in train and library.for_channel(c)]
    none_fit: dict[str, FitResult] = {}
    none_ic: dict[tuple[str, float], float] = {}
    none_cand: dict[str, Candidate] = {}
    fits: list[FitResult] = []
    for c in channels:
        cands = library.for_channel(c)
        none = next(x for x in cands if x.family == "none")
        none_cand[c] = none
        tau = where[c].tau_samples
        none_fit[c] = evaluate([none], none, train[c], test[c], tau, WINDOW_S)
        for window in {x.gap_window_s for x in cands}:
            none_ic[(c, window)] = evaluate([none], none, train[c], test[c], tau, window).ic
        fits += [evaluate([x], none, train[c], test[c], tau) for x in cands if x.family != "none"]
    significant = {c for c, w in where.items() if w.significant}
    ranking = _weights(fits, none_fit, none_ic, significant)
    verdict = _decide(ranking, none_fit, none_cand, train, test, where)
    return Diagnosis(ranking, verdict, none_fit)


def _weights(
    fits: Sequence[FitResult],
    none_fit: Mapping[str, FitResult],
    none_ic: Mapping[tuple[str, float], float],
    significant: set[str],
) -> tuple[Ranked, ...]:
    """Akaike weights (family-uniform prior) over "none" and the candidates on channels with
    a significant gap; candidates on other channels get weight 0 (nothing there to explain)."""
    ranked_out = [f for f in fits if f.channel not in significant]
    fits = [f for f in fits if f.channel in significant]
    families = {f.family for f in fits} | {"none"}
    members: dict[str, int] = {}
    for f in fits:
        members[f.family] = members.get(f.family, 0) + 1
    deltas = [f.ic - none_ic[(f.channel, f.window_s)] for f in fits]
    logw = [
        -0.5 * d - math.log(len(families) * members[f.family])
        for f, d in zip(fits, deltas, strict=True)
    ]
    log_none = -math.log(len(families))
    top = max([log_none, *logw])
    z = math.exp(log_none - top) + sum(math.exp(v - top) for v in logw)
    ranked = [
        Ranked(f, math.exp(v - top) / z, d) for f, v, d in zip(fits, logw, deltas, strict=True)
    ]
    none_channel = max(none_fit, key=lambda c: none_fit[c].gap_before) if none_fit else ""
    if none_channel:
        ranked.append(Ranked(none_fit[none_channel], math.exp(log_none - top) / z, 0.0))
    ranked += [Ranked(f, 0.0, f.ic - none_ic[(f.channel, f.window_s)]) for f in ranked_out]
    return tuple(sorted(ranked, key=lambda r: (-r.weight, r.delta_ic)))


def _decide(
    ranking: Sequence[Ranked],
    none_fit: Mapping[str, FitResult],
    none_cand: Mapping[str, Candidate],
    train: Mapping[str, Sequence[Channel]],
    test: Mapping[str, Sequence[Channel]],
    where: Mapping[str, ChannelWhere],
) -> Verdict:
    significant = [c for c, w in where.items() if w.significant and c in none_fit]
    if not significant:
        return Verdict("none", "none", "", "no_gap", 0.0, ())
    eligible = [
        r
        for r in ranking
        if r.fit.family != "none" and r.fit.channel in significant and r.delta_ic < -MIN_DELTA_IC
    ]
    strongest = max(significant, key=lambda c: where[c].strength)
    if not eligible:
        return Verdict("none", "none", strongest, "unexplained", 0.0, (), tuple(significant))
    first = eligible[0]
    combo = [first.fit]
    channel = first.fit.channel
    # same channel: add a second effect jointly when the first leaves too much
    if first.fit.closure_test < EXPLAINED_CLOSURE:
        better = _best_addition(
            first, ranking, none_cand[channel], train[channel], test[channel], where[channel]
        )
        if better is not None:
            combo[0] = better
    # other significant channels: their own best effect (channels are independent)
    for c in significant:
        if c == channel or len(combo) >= MAX_EFFECTS:
            continue
        own = [r for r in eligible if r.fit.channel == c]
        if own:
            combo.append(own[0].fit)
    main = combo[0]
    explained = {f.channel for f in combo}
    return Verdict(
        first.fit.family,
        main.effect,
        channel,
        status_of(main.closure_test),
        main.closure_test,
        tuple(combo),
        tuple(c for c in significant if c not in explained),
    )


def _best_addition(
    first: Ranked,
    ranking: Sequence[Ranked],
    none: Candidate,
    train: Sequence[Channel],
    test: Sequence[Channel],
    where: ChannelWhere,
) -> FitResult | None:
    """The best joint fit of ``first`` with one other-family candidate on the same channel."""
    channel = first.fit.channel
    others = [
        r
        for r in ranking
        if r.fit.channel == channel and r.fit.family not in (first.fit.family, "none")
    ]
    seen: set[str] = set()
    best: FitResult | None = None
    for r in others:
        if r.fit.family in seen or len(seen) >= MAX_EFFECTS + 1:
            continue
        seen.add(r.fit.family)
        joint = evaluate([*first.fit.members, *r.fit.members], none, train, test, where.tau_samples)
        gain = joint.closure_test - first.fit.closure_test
        better = joint.ic < first.fit.ic - MIN_DELTA_IC and gain >= MIN_CLOSURE_GAIN
        if better and (best is None or joint.ic < best.ic):
            best = joint
    return best
