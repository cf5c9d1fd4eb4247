"""Where the gap is: residual statistics binned by z/R, vertical speed, flight phase and time
since the start of the flight, and flagged time windows, each with a significance test that
accounts for autocorrelation.

The null hypothesis of a bin is "the residual has zero mean there". Its spread is estimated
by a moving-block bootstrap of the residual with the binned structure removed (blocks of
twice the integrated autocorrelation time), so correlated noise is not taken for a gap.
p-values are two-sided (normal approximation with the bootstrap standard error) and
Bonferroni-corrected over the bins of a table, or over the candidate windows. A bin or window
is flagged only if it is also practically significant: |mean| >= the channel's
``PRACTICAL_GAP`` (below that the simulator is good enough, however many samples there are).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.special import erfc

from plugins.base import FloatArray
from simgap.channels import HOLD_VZ_M_S, PRACTICAL_GAP, Channel
from simgap.signals import moving_average

Z_OVER_R_EDGES: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, math.inf)
VZ_EDGES_M_S: tuple[float, ...] = (-math.inf, -0.3, -0.1, 0.1, 0.3, math.inf)
PHASES: tuple[str, ...] = ("hold", "climb", "descent")
FLIGHT_TIME_EDGES_S: tuple[float, ...] = (0.0, 10.0, 20.0, 40.0, 80.0, 160.0, 320.0, math.inf)
"""Time since the start of each log: a gap that grows during a flight (battery sag) shows here."""
ALPHA = 0.01
BOOTSTRAP_REPLICATES = 200
WINDOW_S = 1.0
MIN_BIN_SAMPLES = 10
BAND_FRACTION = 0.25
"""The z/R band spans the significant bins whose |mean| is at least this fraction of the largest."""


@dataclass(frozen=True, slots=True)
class BinStat:
    """Residual in one bin: mean and RMS [channel unit], bootstrap SE, corrected p-value."""

    label: str
    lo: float
    hi: float
    n: int
    mean: float
    rms: float
    se: float
    p_value: float
    min_gap: float = 0.0

    @property
    def significant(self) -> bool:
        """Statistically (p < ALPHA) and practically (|mean| >= the channel's min gap)."""
        return self.p_value < ALPHA and abs(self.mean) >= self.min_gap


@dataclass(frozen=True, slots=True)
class Window:
    """A flagged time window of one log where the smoothed residual departs from zero."""

    log: str
    t0_s: float
    t1_s: float
    mean: float
    p_value: float


@dataclass(frozen=True, slots=True)
class ChannelWhere:
    """Where one channel's gap sits. gap_rms: see :func:`gap_rms`."""

    channel: str
    unit: str
    n: int
    gap_rms: float
    z_bins: tuple[BinStat, ...]
    vz_bins: tuple[BinStat, ...]
    phase_bins: tuple[BinStat, ...]
    time_bins: tuple[BinStat, ...]
    windows: tuple[Window, ...]
    band: tuple[float, float] | None
    block_samples: int
    tau_samples: float
    """Integrated autocorrelation time of the residual noise (structure removed) [samples]."""
    strength: float = field(default=0.0)
    """Largest |mean| / SE over the z/R bins (compares channels of different units)."""
    band_at_hold: bool = False
    """The band is that of the hold samples (|vz| < HOLD_VZ_M_S): the height law apart from
    what moving adds (a fast descent passes some heights only while braking; the speed and
    phase tables show that part). False: no hold bin is flagged, the band is of all samples."""

    @property
    def significant(self) -> bool:
        tables = self.z_bins + self.vz_bins + self.phase_bins + self.time_bins
        return any(b.significant for b in tables) or bool(self.windows)


def normal_p_value(z: FloatArray | float) -> FloatArray:
    """Two-sided p-value of a standard normal score."""
    return erfc(np.abs(np.asarray(z, dtype=np.float64)) / math.sqrt(2.0))


def integrated_autocorrelation(x: FloatArray, max_lag: int | None = None) -> float:
    """tau = 1 + 2 sum rho_k, summed up to the first non-positive rho (in samples, >= 1)."""
    x = np.asarray(x, dtype=np.float64) - float(np.mean(x))
    n = len(x)
    var = float(np.dot(x, x))
    if n < 4 or var <= 0.0:
        return 1.0
    max_lag = min(max_lag or n // 4, n - 1)
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[: max_lag + 1] / var
    neg = np.nonzero(acf[1:] <= 0.0)[0]
    stop = int(neg[0]) + 1 if len(neg) else max_lag + 1
    return max(1.0, 1.0 + 2.0 * float(np.sum(acf[1:stop])))


def block_length(noise: FloatArray) -> int:
    """Moving-block length in samples: twice the integrated autocorrelation time."""
    tau = integrated_autocorrelation(noise)
    return int(np.clip(round(2.0 * tau), 2, max(2, len(noise) // 10)))


def bootstrap_bin_se(
    noise: FloatArray, labels: np.ndarray, n_bins: int, block: int, rng: np.random.Generator
) -> FloatArray:
    """Standard error of each bin's mean under the null, by moving-block bootstrap of ``noise``.

    ``labels`` give each sample's bin (-1: none). The resampled series keeps the bins of the
    original positions, so the number and layout of samples per bin are preserved. A block
    whose positions all lie in one bin adds a sum of ``block`` consecutive noise samples to it
    (a difference of prefix sums); only blocks across a bin edge are summed sample by sample.
    """
    n = len(noise)
    noise = np.asarray(noise, dtype=np.float64)
    n_blocks = -(-n // block)
    valid = labels >= 0
    counts = np.bincount(labels[valid], minlength=n_bins).astype(np.float64)
    padded = np.full(n_blocks * block, -1, dtype=np.int64)
    padded[:n] = labels
    per_block = padded.reshape(n_blocks, block)
    uniform = np.all(per_block == per_block[:, :1], axis=1) & (per_block[:, 0] >= 0)
    # the last block may be cut short by the end of the series
    lengths = np.minimum(block, n - block * np.arange(n_blocks))
    uni, mixed = np.flatnonzero(uniform), np.flatnonzero(~uniform)
    prefix = np.concatenate(([0.0], np.cumsum(noise)))
    mixed_pos = (mixed[:, None] * block + np.arange(block)[None, :]).ravel()
    mixed_ok = mixed_pos < n
    onehot = np.zeros((len(mixed_pos), n_bins))
    lab = np.where(mixed_ok, padded[mixed_pos], -1)
    onehot[np.flatnonzero(lab >= 0), lab[lab >= 0]] = 1.0
    means = []
    for chunk in range(0, BOOTSTRAP_REPLICATES, 20):
        b = min(20, BOOTSTRAP_REPLICATES - chunk)
        starts = rng.integers(0, n - block + 1, size=(b, n_blocks))
        s_uni = starts[:, uni]
        sums_uni = prefix[s_uni + lengths[uni]] - prefix[s_uni]
        flat = (np.arange(b)[:, None] * n_bins + per_block[uni, 0][None, :]).ravel()
        binned = np.bincount(flat, weights=sums_uni.ravel(), minlength=b * n_bins)
        sums = binned.astype(np.float64).reshape(b, n_bins)  # int when no block is uniform
        if len(mixed):
            idx = (starts[:, mixed][:, :, None] + np.arange(block)[None, None, :]).reshape(b, -1)
            sums += np.where(mixed_ok, noise[np.minimum(idx, n - 1)], 0.0) @ onehot
        means.append(sums / np.maximum(counts, 1.0))
    return np.std(np.concatenate(means), axis=0, ddof=1)


def _bin_table(
    residual: FloatArray,
    noise: FloatArray,
    labels: np.ndarray,
    names: Sequence[tuple[str, float, float]],
    block: int,
    rng: np.random.Generator,
    min_gap: float,
) -> tuple[BinStat, ...]:
    se = bootstrap_bin_se(noise, labels, len(names), block, rng)
    used = [i for i in range(len(names)) if np.sum(labels == i) >= MIN_BIN_SAMPLES]
    stats = []
    for i in used:
        r = residual[labels == i]
        mean = float(np.mean(r))
        p = float(normal_p_value(mean / se[i])) * len(used) if se[i] > 0 else 0.0
        label, lo, hi = names[i]
        stats.append(
            BinStat(
                label,
                lo,
                hi,
                len(r),
                mean,
                float(np.sqrt(np.mean(r**2))),
                float(se[i]),
                min(p, 1.0),
                min_gap,
            )
        )
    return tuple(stats)


def _digitize(values: FloatArray, edges: Sequence[float]) -> np.ndarray:
    labels = np.searchsorted(np.asarray(edges[1:-1]), values, side="right")
    return labels.astype(np.int64)


def _edges_names(edges: Sequence[float], unit: str) -> list[tuple[str, float, float]]:
    return [(f"{lo:g}..{hi:g}{unit}", lo, hi) for lo, hi in itertools.pairwise(edges)]


def phase_labels(vz_m_s: FloatArray) -> np.ndarray:
    """0 hold (|vz| < 0.1 m/s), 1 climb, 2 descent."""
    labels = np.zeros(len(vz_m_s), dtype=np.int64)
    labels[vz_m_s >= HOLD_VZ_M_S] = 1
    labels[vz_m_s <= -HOLD_VZ_M_S] = 2
    return labels


def smoothed(
    ch: Channel, residual: FloatArray | None = None, window_s: float = WINDOW_S
) -> FloatArray:
    """The residual averaged over ``window_s`` (noise averages out, the gap stays)."""
    r = ch.residual if residual is None else residual
    window = max(1, round(window_s / ch.dt_s)) if ch.dt_s > 0 else 1
    return moving_average(r, window)


def gap_series(
    ch: Channel, residual: FloatArray | None = None, window_s: float = WINDOW_S
) -> FloatArray:
    """The residual the gap is measured on: averaged over ``window_s`` (0: as it is)."""
    return smoothed(ch, residual, window_s)


def gap_rms(
    channels: Sequence[Channel],
    residuals: Sequence[FloatArray] | None = None,
    window_s: float = WINDOW_S,
) -> float:
    """RMS of the gap series over all samples of the channels (the "gap")."""
    parts = [
        gap_series(ch, None if residuals is None else residuals[i], window_s)
        for i, ch in enumerate(channels)
    ]
    allv = np.concatenate(parts)
    return float(np.sqrt(np.mean(allv**2))) if len(allv) else 0.0


def fast_noise(chs: Sequence[Channel]) -> tuple[float, float]:
    """(sigma, tau [samples]) of the residual's fast part (minus its 1 s moving average):
    the measurement noise a 1 s window is tested against, robust to the gap itself (MAD)."""
    parts = []
    for ch in chs:
        w = max(1, round(WINDOW_S / ch.dt_s)) if ch.dt_s > 0 else 1
        parts.append(ch.residual - moving_average(ch.residual, w))
    hp = np.concatenate(parts)
    sigma = 1.4826 * float(np.median(np.abs(hp - np.median(hp))))
    return sigma, integrated_autocorrelation(hp)


def _windows(chs: Sequence[Channel], total_s: float, min_gap: float) -> tuple[Window, ...]:
    """Runs where the 1 s mean residual departs from zero by more than the measurement noise
    allows (Bonferroni over the 1 s windows) and by at least the practical gap."""
    sigma, tau = fast_noise(chs)
    n_tests = max(1.0, total_s / WINDOW_S)
    out: list[Window] = []
    for ch in chs:
        if len(ch.t) < 3:
            continue
        w = max(1, round(WINDOW_S / ch.dt_s))
        se_w = sigma * math.sqrt(tau / w)
        if se_w <= 0:
            continue
        lp = smoothed(ch)
        z = np.abs(lp) / se_w
        # threshold: Bonferroni over the number of 1 s windows
        z_th = _normal_quantile(1.0 - ALPHA / (2.0 * n_tests))
        flagged = (z > z_th) & (np.abs(lp) >= min_gap)
        for start, stop in _runs(flagged, gap=w // 2):
            if ch.t[stop - 1] - ch.t[start] < 0.5 * WINDOW_S:
                continue
            seg = ch.residual[start:stop]
            n_seg = len(seg)
            se = sigma * math.sqrt(tau / n_seg)
            p = float(normal_p_value(float(np.mean(seg)) / se)) * n_tests
            out.append(
                Window(
                    ch.log,
                    float(ch.t[start]),
                    float(ch.t[stop - 1]),
                    float(np.mean(seg)),
                    min(p, 1.0),
                )
            )
    return tuple(out)


def _normal_quantile(q: float) -> float:
    from scipy.special import ndtri

    return float(ndtri(q))


def _runs(mask: np.ndarray, gap: int) -> list[tuple[int, int]]:
    """[start, stop) of True runs, merging runs separated by fewer than ``gap`` False samples."""
    idx = np.flatnonzero(mask)
    if not len(idx):
        return []
    runs = []
    start = prev = int(idx[0])
    for i in idx[1:]:
        i = int(i)
        if i - prev > gap + 1:
            runs.append((start, prev + 1))
            start = i
        prev = i
    runs.append((start, prev + 1))
    return runs


def locate(
    channels: Sequence[Channel], rotor_radius_m: float, rng: np.random.Generator
) -> ChannelWhere:
    """Where the gap of one channel (all logs pooled) lies."""
    name = channels[0].name
    residual = np.concatenate([ch.residual for ch in channels])
    z_over_r = np.concatenate([ch.height_m for ch in channels]) / rotor_radius_m
    vz = np.concatenate([ch.vz_m_s for ch in channels])
    z_lab = _digitize(z_over_r, Z_OVER_R_EDGES)
    vz_lab = _digitize(vz, VZ_EDGES_M_S)
    ph_lab = phase_labels(vz)
    t_lab = _digitize(np.concatenate([ch.t - ch.t[0] for ch in channels]), FLIGHT_TIME_EDGES_S)
    # noise: the residual with its z/R x phase structure, then its time structure, removed
    noise = residual.copy()
    for labels in (z_lab * len(PHASES) + ph_lab, t_lab):
        for k in np.unique(labels):
            sel = labels == k
            noise[sel] -= float(np.mean(noise[sel]))
    block = block_length(noise)
    min_gap = PRACTICAL_GAP[name]
    z_names = _edges_names(Z_OVER_R_EDGES, "")
    vz_names = _edges_names(VZ_EDGES_M_S, " m/s")
    ph_names = [(p, float(i), float(i)) for i, p in enumerate(PHASES)]
    z_bins = _bin_table(residual, noise, z_lab, z_names, block, rng, min_gap)
    vz_bins = _bin_table(residual, noise, vz_lab, vz_names, block, rng, min_gap)
    ph_bins = _bin_table(residual, noise, ph_lab, ph_names, block, rng, min_gap)
    t_names = _edges_names(FLIGHT_TIME_EDGES_S, " s")
    t_bins = _bin_table(residual, noise, t_lab, t_names, block, rng, min_gap)
    hold = ph_lab == 0
    band = None
    if hold.sum() >= MIN_BIN_SAMPLES:
        hold_bins = _bin_table(
            residual[hold], noise[hold], z_lab[hold], z_names, block, rng, min_gap
        )
        band = _band(hold_bins)
    band_at_hold = band is not None
    if band is None:
        band = _band(z_bins)
    tau = integrated_autocorrelation(noise)
    total_s = float(sum(ch.t[-1] - ch.t[0] for ch in channels))
    windows = _windows(channels, total_s, min_gap)
    strength = max((abs(b.mean) / b.se for b in z_bins if b.se > 0), default=0.0)
    return ChannelWhere(
        channel=name,
        unit=channels[0].unit,
        n=len(residual),
        gap_rms=gap_rms(channels),
        z_bins=z_bins,
        vz_bins=vz_bins,
        phase_bins=ph_bins,
        time_bins=t_bins,
        windows=windows,
        band=band,
        block_samples=block,
        tau_samples=tau,
        strength=strength,
        band_at_hold=band_at_hold,
    )


def _band(z_bins: Sequence[BinStat]) -> tuple[float, float] | None:
    sig = [b for b in z_bins if b.significant]
    if not sig:
        return None
    top = max(abs(b.mean) for b in sig)
    strong = [b for b in sig if abs(b.mean) >= BAND_FRACTION * top]
    return (min(b.lo for b in strong), max(b.hi for b in strong))


@dataclass(frozen=True, slots=True)
class EffectBand:
    """Where a fitted effect matters: the z/R bins (R = r) where it changes the prediction by
    more than the noise floor AND the gap is significant; ``band`` spans them. worse_outside:
    bins outside the band where the effect makes the test gap worse (should be empty)."""

    channel: str
    effect: str
    band: tuple[float, float] | None
    bins: tuple[tuple[float, float], ...]
    worse_outside: tuple[tuple[float, float], ...]


WORSE_TOLERANCE = 1.02
"""After/before gap ratio in a bin above which the effect counts as making it worse."""


def effect_band(
    channels: Sequence[Channel],
    change: Sequence[FloatArray],
    after: Sequence[FloatArray],
    where: ChannelWhere,
    rotor_radius_m: float,
    effect: str,
    window_s: float,
) -> EffectBand:
    """The effect's band from its change of the prediction on the test channels (as it is: a
    function of the state, not noise, so not averaged over the gap window, which on a fast
    descent would smear a near-ground change into the heights passed just before), the
    noise floor of each z/R bin (2 bootstrap SE, at least the practical gap) and
    the significance of the bin in ``where``; and the bins outside where it worsens the gap."""
    zr = np.concatenate([ch.height_m for ch in channels]) / rotor_radius_m
    delta = np.concatenate(list(change))
    before = np.concatenate([gap_series(ch, None, window_s) for ch in channels])
    after_s = np.concatenate(
        [gap_series(ch, a, window_s) for ch, a in zip(channels, after, strict=True)]
    )
    sig = {(b.lo, b.hi): b for b in where.z_bins}
    inside, worse = [], []
    for lo, hi in itertools.pairwise(Z_OVER_R_EDGES):
        sel = (zr >= lo) & (zr < hi)
        if sel.sum() < MIN_BIN_SAMPLES:
            continue
        b = sig.get((lo, hi))
        floor = max(PRACTICAL_GAP[where.channel], 2.0 * b.se if b else 0.0)
        if b is not None and b.significant and float(np.sqrt(np.mean(delta[sel] ** 2))) > floor:
            inside.append((lo, hi))
    band = (min(b[0] for b in inside), max(b[1] for b in inside)) if inside else None
    for lo, hi in itertools.pairwise(Z_OVER_R_EDGES):
        sel = (zr >= lo) & (zr < hi)
        if sel.sum() < MIN_BIN_SAMPLES or (band and band[0] <= lo and hi <= band[1]):
            continue
        rb = float(np.sqrt(np.mean(before[sel] ** 2)))
        ra = float(np.sqrt(np.mean(after_s[sel] ** 2)))
        if ra > WORSE_TOLERANCE * rb + 1e-12:
            worse.append((lo, hi))
    return EffectBand(where.channel, effect, band, tuple(inside), tuple(worse))
