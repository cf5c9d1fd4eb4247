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
- Verdict: only channels whose gap is significant (:mod:`simgap.where`) may be blamed. A
  candidate may be named when it closes at least ``MIN_CV_GAIN`` of the gap on the test
  flights, changes their prediction somewhere by at least the channel's practical gap, and
  predicts them better than "none": by ``MIN_DELTA_IC``, or by a paired test of the
  test-flight gaps (:func:`simgap.evidence.paired_test`: Diebold-Mariano within flights, a
  t-test over flights as replicates) that is significant. Of those, the family with the most
  Akaike weight is
  named (a family's weights add up: its posterior probability), by its best member. When
  the best candidate of another family changes the prediction alike on the train flights
  and the test flights do not separate the two (significantly and by at least the practical
  gap), they are reported as confounded, with what flights would separate them; reference
  flights (other flight sets of the vehicle, e.g. away from the ground) decide then, each
  model as fitted on train, and the report says which flights decided. Where the verdict
  differs from the top-weighted family or candidate, or nothing is named although a
  candidate closes part of the gap, ``Verdict.reasons`` say why with the numbers.
- Several effects on one channel: forward selection from the named effect. An effect of
  another family is added while it lowers the cross-validated gap by at least
  ``MIN_CV_GAIN`` of the nominal model's cross-validated gap. The cross-validation is blocked
  within flights (:func:`_folds`: each train flight cut into ``FOLD_BLOCKS`` time blocks,
  one held out of every flight per fold, with a margin), sound with two or three train
  flights; the test flights take no part in the stopping rule. Then a member the others make
  redundant is dropped and a member is swapped for an effect of another family while that
  lowers the cross-validated gap (next to a second effect, another may fit better: a lag,
  not a delay, once ground effect is in). A selection that drops the named effect and closes
  less of the test gap than it alone does not overrule it. Each effect's share of the
  closure is the gain in test closure when it joined.
- Scale terms where they belong: a ground-effect model only acts near the ground, so its
  thrust scale is fitted on the train samples far from the ground (with the GE model's own
  small far-field term), then held while the GE parameters are fitted on all samples.
  Closure >= 0.8 is "explained", >= 0.5 "partial", below that "unexplained".
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import least_squares

from plugins.base import FloatArray, ParamSpec
from simgap.candidates import Candidate, Library
from simgap.channels import FAR_Z_OVER_R, PRACTICAL_GAP, Channel, subset
from simgap.evidence import (
    CONFOUND_R,
    PairedTest,
    correction_correlation,
    paired_test,
    separate_by,
)
from simgap.where import (
    WINDOW_S,
    ChannelWhere,
    gap_rms,
    gap_series,
    integrated_autocorrelation,
)

if TYPE_CHECKING:
    from simgap.stochastic import StochasticFit

EXPLAINED_CLOSURE = 0.8
PARTIAL_CLOSURE = 0.5
MIN_DELTA_IC = 6.0
"""A candidate must lower the IC of "none" by this much (weight ratio e^3 = 20) to be blamed."""
MAX_EFFECTS = 3
MIN_CV_GAIN = 0.1
"""An added effect must lower the cross-validated gap by this fraction of the nominal one's."""
SELECTION_POOL = 4
"""Families tried at each forward-selection step (the best single fits of the channel)."""
MIN_FAR_SAMPLES = 200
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
    shares: tuple[float, ...] = ()
    """Per member: the test closure it added when forward selection took it (sums to the
    closure); empty for a single effect."""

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
    stochastic: StochasticFit | None = None
    """The random altimeter fault process, when its statistics identify one."""
    reasons: tuple[str, ...] = ()
    """Why the verdict is what it is where that is not plain from the ranking: a choice other
    than the top-weighted family or candidate, confounded candidates and the flights that
    separated them, a best candidate too weak to be named (with the numbers)."""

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
    def of(
        cls,
        members: Sequence[Candidate],
        none: Candidate,
        fixed: Mapping[str, float] | None = None,
    ) -> _Model:
        specs: dict[str, ParamSpec] = {}
        for i, m in enumerate(members):
            for k, s in m.specs.items():
                specs[k if (i == 0 or k == "thrust_scale") else f"{m.effect}.{k}"] = s
        for k, v in (fixed or {}).items():
            if k in specs:
                specs[k] = ParamSpec(default=v, lower=v, upper=v, unit=specs[k].unit)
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
    model: _Model, train: Sequence[Channel], start: Mapping[str, float] | None = None
) -> tuple[dict[str, float], dict[str, tuple[float, float]]]:
    """Least-squares fit on the train channels: parameters and 95 % intervals. ``start``: a
    known good point (one run from there instead of the scan)."""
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

    if start is not None:
        starts = [
            np.array([np.clip((start[k] - sp.lower) / (sp.upper - sp.lower), 0.0, 1.0)
                      for k, sp in specs.items()])
        ]  # fmt: skip
    else:
        starts = sorted(_starts(specs), key=lambda u: float(np.sum(fun(u) ** 2)))[:N_STARTS]
    best = None
    for u0 in starts:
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
    removed (:mod:`simgap.where`), not the gap itself."""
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
    far_cut: float | None = None,
) -> FitResult:
    """Fit on ``train``, score on ``test`` (one channel) on the first member's gap window.
    ``far_cut``: height [m] of the far samples a ground effect's thrust scale is fitted on."""
    window = members[0].gap_window_s if window_s is None else window_s
    model, params, ci = fit_members(members, none, train, far_cut)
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


def prediction(fit: FitResult, none: Candidate, ch: Channel) -> FloatArray:
    """What the fitted model predicts for ``ch.measured``."""
    return _Model.of(fit.members, none).predict(ch, fit.params)


def effect_change(fit: FitResult, none_fit: FitResult, none: Candidate, ch: Channel) -> FloatArray:
    """How much the fitted effect changes the prediction of ``ch`` [channel unit]: the fit
    against itself with the effect switched off, i.e. "none" at the fit's own shared
    parameters (its thrust scale); the refitted "none" would absorb part of the effect and
    show as a change everywhere."""
    base = replace(none_fit, params={k: fit.params.get(k, v) for k, v in none_fit.params.items()})
    return prediction(fit, none, ch) - prediction(base, none, ch)


def far_cut_m(train: Sequence[Channel], rotor_radius_m: float) -> float:
    """Height [m] above which train samples count as far from the ground: FAR_Z_OVER_R r, or
    the top quarter of the heights when fewer than MIN_FAR_SAMPLES lie above it."""
    heights = np.concatenate([ch.height_m for ch in train])
    cut = FAR_Z_OVER_R * rotor_radius_m
    if np.sum(heights >= cut) < MIN_FAR_SAMPLES:
        cut = float(np.quantile(heights, 0.75))
    return cut


def fit_members(
    members: Sequence[Candidate],
    none: Candidate,
    train: Sequence[Channel],
    far_cut: float | None,
) -> tuple[_Model, dict[str, float], dict[str, tuple[float, float]]]:
    """Fit a model; with a ground-effect member, its thrust scale is where it belongs: fitted
    on the far samples (with the GE model's own small far-field term), then held while the
    GE parameters are refitted on all samples."""
    model = _Model.of(members, none)
    params, ci = fit_model(model, train)
    if far_cut is None or "thrust_scale" not in model.specs:
        return model, params, ci
    if not any(m.kind == "ground_effect" for m in members):
        return model, params, ci
    far = [x for x in (subset(ch, ch.height_m >= far_cut) for ch in train) if len(x.t) >= 10]
    if not far:
        return model, params, ci
    others = {k: v for k, v in params.items() if k != "thrust_scale"}
    scale, _ = fit_model(_Model.of(members, none, others), far, start=params)
    pinned = _Model.of(members, none, {"thrust_scale": scale["thrust_scale"]})
    params, ci = fit_model(pinned, train, start=params)
    return pinned, params, ci


# -- ranking and verdict -----------------------------------------------------------------------


@dataclass(frozen=True)
class Diagnosis:
    """Ranking (single effects, best first) and verdict; none_by_channel: the baseline fits."""

    ranking: tuple[Ranked, ...]
    verdict: Verdict
    none_by_channel: Mapping[str, FitResult]
    none_candidates: Mapping[str, Candidate] = field(default_factory=dict)


References = Mapping[str, Mapping[str, Sequence[Channel]]]
"""Reference flight sets (name -> channel -> channels): flights of the same vehicle in other
conditions, used only to separate candidates the train and test flights cannot."""


def rank_and_decide(
    library: Library,
    train: Mapping[str, Sequence[Channel]],
    test: Mapping[str, Sequence[Channel]],
    where: Mapping[str, ChannelWhere],
    rotor_radius_m: float,
    references: References | None = None,
) -> Diagnosis:
    """Fit every candidate, rank, and decide (see the module docstring)."""
    channels = [c for c in test if c in train and library.for_channel(c)]
    none_fit: dict[str, FitResult] = {}
    none_ic: dict[tuple[str, float], float] = {}
    none_cand: dict[str, Candidate] = {}
    far_cuts: dict[str, float | None] = {}
    fits: list[FitResult] = []
    for c in channels:
        cands = library.for_channel(c)
        none = next(x for x in cands if x.family == "none")
        none_cand[c] = none
        tau = where[c].tau_samples
        far_cuts[c] = far_cut_m(train[c], rotor_radius_m)
        none_fit[c] = evaluate([none], none, train[c], test[c], tau, WINDOW_S)
        for window in {x.gap_window_s for x in cands}:
            none_ic[(c, window)] = evaluate([none], none, train[c], test[c], tau, window).ic
        fits += [
            evaluate([x], none, train[c], test[c], tau, far_cut=far_cuts[c])
            for x in cands
            if x.family != "none"
        ]
    significant = {c for c, w in where.items() if w.significant}
    ranking = _weights(fits, none_fit, none_ic, significant)
    ctx = _Context(none_fit, none_cand, train, test, where, far_cuts, references or {})
    verdict = _decide(ranking, ctx)
    return Diagnosis(ranking, verdict, none_fit, dict(none_cand))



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


@dataclass(frozen=True)
class _Context:
    """What the decision needs besides the ranking."""

    none_fit: Mapping[str, FitResult]
    none_cand: Mapping[str, Candidate]
    train: Mapping[str, Sequence[Channel]]
    test: Mapping[str, Sequence[Channel]]
    where: Mapping[str, ChannelWhere]
    far_cuts: Mapping[str, float | None]
    references: References
    _peaks: dict[tuple[tuple[str, ...], float], float] = field(default_factory=dict)

    def versus(self, a: FitResult, b: FitResult) -> PairedTest:
        """Paired test of b against a on the test flights (a's window: the slower one)."""
        window = max(a.window_s, b.window_s)
        return paired_test(self.test[a.channel], a.residual_after, b.residual_after, window)

    def on_reference(self, a: FitResult, b: FitResult, chs: Sequence[Channel]) -> PairedTest:
        """Paired test of b against a on reference flights, both as fitted on train."""
        none = self.none_cand[a.channel]
        ra = [ch.measured - prediction(a, none, ch) for ch in chs]
        rb = [ch.measured - prediction(b, none, ch) for ch in chs]
        return paired_test(chs, ra, rb, max(a.window_s, b.window_s))

    def peak_change(self, fit: FitResult) -> float:
        """Largest change the effect makes to the prediction of the test flights, on its own
        gap window [channel unit]; computed once per fit (the verdict and its reasons ask
        again)."""
        key = (tuple(m.key for m in fit.members), fit.window_s)
        if key not in self._peaks:
            none, base = self.none_cand[fit.channel], self.none_fit[fit.channel]
            changes = [(ch, effect_change(fit, base, none, ch)) for ch in self.test[fit.channel]]
            self._peaks[key] = max(
                float(np.max(np.abs(gap_series(ch, d, fit.window_s)))) for ch, d in changes
            )
        return self._peaks[key]

    def correlation(self, a: FitResult, b: FitResult) -> float:
        """Correlation of the two fits' corrections to "none" on the train flights."""
        none = self.none_cand[a.channel]
        base = self.none_fit[a.channel]
        chs = self.train[a.channel]
        ref = [prediction(base, none, ch) for ch in chs]
        da = [prediction(a, none, ch) - r for ch, r in zip(chs, ref, strict=True)]
        db = [prediction(b, none, ch) - r for ch, r in zip(chs, ref, strict=True)]
        return correction_correlation(chs, da, db, max(a.window_s, b.window_s))


def _beats_none(r: Ranked, ctx: _Context) -> bool:
    """Closes part of the gap on the test flights and predicts them better than "none":
    by the information criterion (whose floor is the practical gap), or by a paired test of
    the test-flight gaps that is significant. Either way the candidate must close at least
    ``MIN_CV_GAIN`` of the test gap (the share forward selection asks of an added effect: a
    difference the many samples of a long log make significant but that closes 1-8 % is no
    evidence of an effect; on clean ArduPilot SITL flights it named one) and be of practical
    size (:func:`_too_small`)."""
    if r.fit.closure_test < MIN_CV_GAIN or _too_small(r, ctx):
        return False
    if r.delta_ic < -MIN_DELTA_IC:
        return True
    base = ctx.none_fit[r.fit.channel]
    return ctx.versus(replace(base, window_s=r.fit.window_s), r.fit).b_better


def _too_small(r: Ranked, ctx: _Context) -> bool:
    """The effect never changes the test flights' prediction by the channel's practical gap
    (the smallest mean residual worth reporting): it cannot be what holds a practical gap,
    however well its small correction fits (e.g. a thrust drift of 0.4 % per flight, found
    on clean ArduPilot SITL flights whose gap sits in the steps between holds)."""
    return ctx.peak_change(r.fit) < PRACTICAL_GAP[r.fit.channel]


def _not_named_because(r: Ranked, ctx: _Context) -> str:
    """Why a candidate that is not eligible (:func:`_beats_none`) is not, in words."""
    if r.fit.closure_test < MIN_CV_GAIN:
        return f"it closes less than {_pct(MIN_CV_GAIN)} of the test gap"
    if _too_small(r, ctx):
        return (
            f"it changes the test flights' prediction by at most {ctx.peak_change(r.fit):.3g} "
            f"{ctx.test[r.fit.channel][0].unit}, below the practical gap "
            f"{PRACTICAL_GAP[r.fit.channel]:g}: too small to be what holds the gap"
        )
    return (
        "it does not predict them better than the nominal model (information criterion, or "
        "a paired test)"
    )


def _family_weights(ranking: Sequence[Ranked]) -> dict[str, float]:
    out: dict[str, float] = {}
    for r in ranking:
        out[r.fit.family] = out.get(r.fit.family, 0.0) + r.weight
    return out


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def _against_rivals(
    pick: Ranked, eligible: Sequence[Ranked], ctx: _Context, reasons: list[str]
) -> Ranked:
    """The pick held against the best candidate of every other family on its channel, in
    weight order (:func:`_against`)."""
    seen = {pick.fit.family}
    for r in eligible:
        if r.fit.family in seen or r.fit.channel != pick.fit.channel:
            continue
        seen.add(r.fit.family)
        pick = _against(pick, r, ctx, reasons)
        seen.add(pick.fit.family)
    return pick


def _against(pick: Ranked, rival: Ranked, ctx: _Context, reasons: list[str]) -> Ranked:
    """The pick, or the rival when the test flights (on a common gap window) or, for two
    confounded candidates, reference flights say it predicts better (reasons say which
    flights decided, with the numbers)."""
    a, b = pick.fit, rival.fit
    min_gap = PRACTICAL_GAP[a.channel]
    test = ctx.versus(a, b)
    side = test.better(min_gap)
    if side == "a":
        return pick
    if side == "b":  # weights compare each on its own window; this is a common one
        reasons.append(
            f"{b.effect} ({b.family}) is named, not {a.effect} ({a.family}) of the larger "
            f"weight: on the test flights' gap at a common {max(a.window_s, b.window_s):g} s "
            f"window it predicts better ({test.gap_b:.3g} vs {test.gap_a:.3g}, paired test "
            f"p = {test.p:.2g})"
        )
        return rival
    r = ctx.correlation(a, b)
    if r < CONFOUND_R:
        if b.closure_test > a.closure_test and test.gap_b < test.gap_a:
            reasons.append(
                f"{a.effect} ({a.family}, weight {pick.weight:.3f}, test closure "
                f"{_pct(a.closure_test)} on its {a.window_s:g} s window) is named before "
                f"{b.effect} ({b.family}, weight {rival.weight:.3f}, closure "
                f"{_pct(b.closure_test)} on its {b.window_s:g} s window): on a common "
                f"{max(a.window_s, b.window_s):g} s window the test flights do not separate "
                f"them (gap {test.gap_a:.3g} vs {test.gap_b:.3g}, p = {test.p:.2g})"
            )
        return pick
    reasons.append(
        f"confounded: {a.effect} ({a.family}) and {b.effect} ({b.family}) change the "
        f"prediction alike on the train flights (correlation {r:.2f}) and the test flights do "
        f"not separate them (gap {test.gap_a:.3g} vs {test.gap_b:.3g}, paired test p = "
        f"{test.p:.2g} at n_eff {test.n_eff:.0f}; a difference must be significant and at "
        f"least the practical gap {min_gap:g}); would separate them: "
        f"{separate_by(a.family, b.family)}"
    )
    for name, chans in ctx.references.items():
        chs = chans.get(a.channel, ())
        if not chs:
            continue
        ref = ctx.on_reference(a, b, chs)
        flights = ", ".join(ref.flights)
        side = ref.better(min_gap)
        verdict = {
            "b": f"{b.effect} predicts them better",
            "a": f"{a.effect} predicts them better",
            "": "they do not separate them either",
        }[side]
        reasons.append(
            f"reference flights {name} ({flights}), as fitted on train: gap with {a.effect} "
            f"{ref.gap_a:.3g}, with {b.effect} {ref.gap_b:.3g} {chs[0].unit}; paired test "
            f"p = {ref.p:.2g}: {verdict}"
        )
        if side:
            win, lose = (rival, pick) if side == "b" else (pick, rival)
            base = ctx.none_fit[a.channel]
            informative = ctx.on_reference(base, win.fit, chs)
            if informative.better(min_gap) != "b":
                # both miss these flights (another effect holds them): no evidence either way
                reasons.append(
                    f"{name} does not decide: {win.fit.effect} predicts it no better than the "
                    f"nominal model by the practical gap (gap with it {informative.gap_b:.3g}, "
                    f"nominal {informative.gap_a:.3g})"
                )
                continue
            reasons.append(
                f"decided by {name} ({flights}): {win.fit.effect}, not {lose.fit.effect}"
            )
            return win
    reasons.append(
        f"no flights given here separate them: {a.effect} is named for the larger weight "
        f"({pick.weight:.3f} vs {rival.weight:.3f}, test gap {test.gap_a:.3g} vs "
        f"{test.gap_b:.3g}); {b.effect} stays a rival (give --reference flights to decide)"
    )
    return pick


def _decide(ranking: Sequence[Ranked], ctx: _Context) -> Verdict:
    """The verdict: the family with the most weight among candidates that beat "none" on the
    test flights, its best member, confounding resolved by reference flights, then forward
    selection of further effects (see the module docstring)."""
    where = ctx.where
    significant = [c for c, w in where.items() if w.significant and c in ctx.none_fit]
    if not significant:
        return Verdict("none", "none", "", "no_gap", 0.0, ())
    reasons: list[str] = []
    candidates = [r for r in ranking if r.fit.family != "none" and r.fit.channel in significant]
    eligible = [r for r in candidates if _beats_none(r, ctx)]
    strongest = max(significant, key=lambda c: where[c].strength)
    fam_w = _family_weights(ranking)
    best = max(candidates, key=lambda r: r.fit.closure_test, default=None)
    if not eligible:
        if best is not None:
            reasons.append(
                f"best candidate {best.fit.effect} ({best.fit.family}, {best.fit.channel}) "
                f"closes {_pct(best.fit.closure_test)} on the test flights, dIC "
                f"{best.delta_ic:.1f}: {_not_named_because(best, ctx)}, so nothing is named"
            )
        return Verdict(
            "none", "none", strongest, "unexplained", 0.0, (), tuple(significant), None,
            tuple(reasons),
        )  # fmt: skip
    top_family = max(
        {r.fit.family for r in candidates}, key=lambda f: fam_w.get(f, 0.0), default=""
    )
    families = {r.fit.family for r in eligible}
    family = max(families, key=lambda f: fam_w.get(f, 0.0))
    pick = next(r for r in eligible if r.fit.family == family)
    if family != top_family:
        top = next(r for r in candidates if r.fit.family == top_family)
        reasons.append(
            f"top-weighted family {top_family} (weight {fam_w[top_family]:.3f}) is not named: "
            f"its best member {top.fit.effect} closes {_pct(top.fit.closure_test)} on the test "
            f"flights (dIC {top.delta_ic:.1f}): {_not_named_because(top, ctx)}"
        )
    c0 = candidates[0]
    if family == top_family and c0.fit.family != family:
        reasons.append(
            f"{family} is named although {c0.fit.effect} ({c0.fit.family}) has the largest "
            f"single weight ({c0.weight:.3f} vs {pick.weight:.3f}): the weights of a family "
            f"add up ({family} {fam_w[family]:.3f}, {c0.fit.family} {fam_w[c0.fit.family]:.3f})"
        )
    pick = _against_rivals(pick, eligible, ctx, reasons)
    channel = pick.fit.channel
    main = forward_select(
        pick.fit,
        ranking,
        ctx.none_cand[channel],
        ctx.train[channel],
        ctx.test[channel],
        where[channel].tau_samples,
        ctx.far_cuts.get(channel),
    )
    if main.members[0].key != pick.fit.members[0].key:
        reasons.append(
            f"forward selection (blocked cross-validation within the train flights) started "
            f"from {pick.fit.effect} (test closure {_pct(pick.fit.closure_test)}) and kept "
            f"{main.effect} (test closure {_pct(main.closure_test)})"
        )
    dropped = pick.fit.members[0].key not in {m.key for m in main.members}
    if main.closure_test <= 0.0 < pick.fit.closure_test or (
        dropped and main.closure_test < pick.fit.closure_test
    ):
        reasons.append(
            f"the selection {main.effect} chosen by cross-validation closes "
            f"{_pct(main.closure_test)} on the test flights, {pick.fit.effect} alone "
            f"{_pct(pick.fit.closure_test)}: {pick.fit.effect} is named (the train flights' "
            "cross-validation does not overrule the test flights' evidence)"
        )
        main = pick.fit
    combo = [main]
    # other significant channels: their own best effect (channels are independent)
    for c in significant:
        if c == channel or len(combo) >= MAX_EFFECTS:
            continue
        own = [r for r in eligible if r.fit.channel == c]
        if own:
            combo.append(own[0].fit)
    explained = {f.channel for f in combo}
    return Verdict(
        main.family,
        main.effect,
        channel,
        status_of(main.closure_test),
        main.closure_test,
        tuple(combo),
        tuple(c for c in significant if c not in explained),
        None,
        tuple(reasons),
    )


FOLD_BLOCKS = 4
"""Blocked cross-validation: each train flight is cut into this many contiguous time blocks."""
FOLD_MARGIN_S = 1.0
"""Samples this close to a held-out block are left out of the fit (hv-block: the smoothing
and the residual's correlation would otherwise leak the held-out samples into the fit)."""


def _folds(train: Sequence[Channel]) -> list[tuple[list[Channel], list[Channel]]]:
    """(fit, judge) splits of blocked cross-validation within flights: fold i holds out the
    i-th of FOLD_BLOCKS contiguous time blocks of every train flight (minus a margin on the
    fit side), so every fold fits on every flight and two or three flights are enough."""
    folds = []
    for i in range(FOLD_BLOCKS):
        fit_on, judge = [], []
        for ch in train:
            t0, t1 = float(ch.t[0]), float(ch.t[-1])
            lo = t0 + (t1 - t0) * i / FOLD_BLOCKS
            hi = t0 + (t1 - t0) * (i + 1) / FOLD_BLOCKS
            held = (ch.t >= lo) & (ch.t < hi) if i < FOLD_BLOCKS - 1 else ch.t >= lo
            near = (ch.t >= lo - FOLD_MARGIN_S) & (ch.t < hi + FOLD_MARGIN_S)
            if held.sum() >= 10:
                judge.append(subset(ch, held))
            if (~near).sum() >= 10:
                fit_on.append(subset(ch, ~near))
        if fit_on and judge:
            folds.append((fit_on, judge))
    return folds



def cv_gap(
    members: Sequence[Candidate],
    none: Candidate,
    train: Sequence[Channel],
    window_s: float,
    far_cut: float | None,
) -> float:
    """Cross-validated gap [channel unit] of a model over the train flights (see _folds)."""
    total, n = 0.0, 0
    for fit_on, judge in _folds(train):
        model, params, _ = fit_members(members, none, fit_on, far_cut)
        after = [ch.measured - model.predict(ch, params) for ch in judge]
        m = sum(len(ch.t) for ch in judge)
        total += gap_rms(judge, after, window_s) ** 2 * m
        n += m
    return math.sqrt(total / max(n, 1))


def _pruned(
    chosen: list[Candidate],
    none: Candidate,
    cv: Callable[[Sequence[Candidate], float], float],
) -> list[Candidate]:
    """Drop members the others make redundant: a member goes when the cross-validated gap
    without it is less than ``MIN_CV_GAIN`` of the nominal one's above the gap with it (the
    forward rule backwards; e.g. a delay added first, kept after a lag joined)."""
    while len(chosen) > 1:
        window = min(m.gap_window_s for m in chosen)
        base = cv([none], window)
        loss = [
            ((cv([*chosen[:i], *chosen[i + 1 :]], window) - cv(chosen, window)) / base, i)
            for i in range(len(chosen))
        ]
        worst, i = min(loss)
        if base <= 0 or worst >= MIN_CV_GAIN:
            break
        chosen = [*chosen[:i], *chosen[i + 1 :]]
    return chosen


def _swapped(
    chosen: list[Candidate],
    pool: Sequence[Candidate],
    cv: Callable[[Sequence[Candidate], float], float],
) -> list[Candidate]:
    """Replace members by effects of other families while that lowers the cross-validated gap
    (same number of effects, judged on the shortest gap window of both sets): the first
    effect was picked alone, and with a second one in the model another effect of the first
    one's kind may fit better (e.g. a lag, not a delay, once ground effect is modelled)."""
    for _ in range(len(chosen)):
        best = None
        for i, c in itertools.product(range(len(chosen)), pool):
            if c.family in {m.family for m in chosen}:
                continue
            trial = [*chosen[:i], c, *chosen[i + 1 :]]
            window = min(m.gap_window_s for m in (*chosen, *trial))
            gain = cv(chosen, window) - cv(trial, window)
            if gain > 0.0 and (best is None or gain > best[0]):
                best = (gain, trial)
        if best is None:
            break
        chosen = best[1]
    return chosen


def forward_select(
    first: FitResult,
    ranking: Sequence[Ranked],
    none: Candidate,
    train: Sequence[Channel],
    test: Sequence[Channel],
    tau_samples: float,
    far_cut: float | None,
) -> FitResult:
    """Add effects of other families to ``first`` while the cross-validated gap on the train
    flights drops by MIN_CV_GAIN of the nominal one's; the joint fit scored on test, with
    each member's share of the closure."""
    if first.closure_test >= 1.0 - MIN_CV_GAIN:
        return first  # what is left is less than an addition would have to remove
    channel = first.channel
    pool: list[Candidate] = []
    for r in ranking:
        fam = r.fit.family
        if r.fit.channel != channel or len(r.fit.members) != 1 or fam in ("none", first.family):
            continue
        if fam not in {c.family for c in pool} and len(pool) < SELECTION_POOL:
            pool.append(r.fit.members[0])
    chosen = list(first.members)
    others = list(pool)  # a swap may bring back a family forward selection did not take
    cache: dict[tuple[tuple[str, ...], float], float] = {}

    def cv(members: Sequence[Candidate], window: float) -> float:
        key = (tuple(m.key for m in members), window)
        if key not in cache:
            cache[key] = cv_gap(members, none, train, window, far_cut)
        return cache[key]

    while pool and len(chosen) < MAX_EFFECTS:
        trials = []
        for c in pool:
            window = min(c.gap_window_s, *(m.gap_window_s for m in chosen))
            base = cv([none], window)
            gain = cv(chosen, window) - cv([*chosen, c], window)
            trials.append((gain / base if base > 0 else 0.0, c))
        gain, best = max(trials, key=lambda x: x[0])
        if gain < MIN_CV_GAIN:
            break
        chosen.append(best)
        pool = [c for c in pool if c.family != best.family]
    if len(chosen) > 1:
        chosen = _swapped(_pruned(chosen, none, cv), others, cv)
    if [m.key for m in chosen] == [m.key for m in first.members]:
        return first
    window = min(m.gap_window_s for m in chosen)
    closures = []
    for k in range(1, len(chosen) + 1):
        part = evaluate(chosen[:k], none, train, test, tau_samples, window, far_cut)
        closures.append(part.closure_test)
    shares = tuple(b - a for a, b in zip([0.0, *closures[:-1]], closures, strict=True))
    return replace(part, shares=shares)
