"""A random altimeter fault in the diagnosis: the deterministic part under it (fitted outside
the fault episodes) and the verdict that attributes the altimeter gap to the fault process
(:mod:`simgap.stochastic`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from simgap.candidates import Candidate
from simgap.channels import PRACTICAL_GAP, Channel, subset
from simgap.fit import FitResult, Verdict, evaluate, prediction, status_of
from simgap.stochastic import FAMILY, PLUGIN, Episode, StochasticFit, detect_episodes
from simgap.where import ChannelWhere, fast_noise

MIN_DETERMINISTIC_CLOSURE = 0.2
"""A deterministic altimeter effect under the faults is kept when it closes this much of the
gap outside the episodes."""


def episode_mask(ch: Channel, episodes: Sequence[Episode], margin_s: float = 0.5) -> np.ndarray:
    """True outside every episode of this log (widened by ``margin_s``)."""
    keep = np.ones(len(ch.t), dtype=bool)
    for e in episodes:
        if e.log == ch.log:
            keep &= ~((ch.t >= e.t0_s - margin_s) & (ch.t <= e.t1_s + margin_s))
    return keep


def deterministic_part(
    candidates: Sequence[Candidate],
    none: Candidate,
    train: Sequence[Channel],
    test: Sequence[Channel],
    tau_samples: float,
) -> FitResult | None:
    """The best deterministic altimeter effect fitted and judged outside the fault episodes
    (latency, bias), when it closes at least ``MIN_DETERMINISTIC_CLOSURE`` there."""
    noise_m, tau = fast_noise(train)
    masked = []
    for chs in (train, test):
        part = []
        for ch in chs:
            keep = episode_mask(ch, detect_episodes(ch, ch.residual, noise_m, tau))
            if keep.sum() >= 10:
                part.append(subset(ch, keep))
        masked.append(part)
    if not masked[0] or not masked[1]:
        return None
    best = None
    for c in candidates:
        if c.family == "none":
            continue
        f = evaluate([c], none, masked[0], masked[1], tau_samples)
        if best is None or f.gap_after < best.gap_after:
            best = f
    if best is None or best.closure_test < MIN_DETERMINISTIC_CLOSURE:
        return None
    # its closure stays the one outside the episodes; the residual covers the whole flights
    after = tuple(ch.measured - prediction(best, none, ch) for ch in test)
    return replace(best, residual_after=after)


def attribute(
    verdict: Verdict,
    fit: StochasticFit,
    deterministic: FitResult | None,
    where: Mapping[str, ChannelWhere],
) -> Verdict:
    """The verdict with the altimeter gap attributed to the random fault process (main when the
    altimeter holds the largest gap, in units of each channel's practical gap, or nothing else
    was blamed)."""
    others = tuple(f for f in verdict.combination if f.channel != "altimeter")
    combo = ((deterministic,) if deterministic is not None else ()) + others
    unexplained = tuple(c for c in verdict.unexplained_channels if c != "altimeter")
    if verdict.family != "none" and _size(where, verdict.channel) > _size(where, "altimeter"):
        return replace(verdict, combination=combo, unexplained_channels=unexplained, stochastic=fit)
    effect = PLUGIN if deterministic is None else f"{PLUGIN}+{deterministic.effect}"
    return replace(
        verdict,
        family=FAMILY,
        effect=effect,
        channel="altimeter",
        status=status_of(fit.closure_of_removable),
        closure_test=fit.closure_of_removable,
        combination=combo,
        unexplained_channels=unexplained,
        stochastic=fit,
    )


def _size(where: Mapping[str, ChannelWhere], channel: str) -> float:
    """A channel's gap in units of its practical gap (compares channels of different units)."""
    return where[channel].gap_rms / PRACTICAL_GAP[channel] if channel in where else 0.0
