"""Random altimeter faults identified by their statistics (thesis 5.2.3: episodes of 2-5 s that
grow near the ground), fitted as the parameters of the ``stochastic_ge`` fault plugin, and
judged in distribution.

A random process is not a function of the logged state, so it is not fitted sample by sample.
Instead, on the altimeter residual (after any deterministic altimeter effect):

- **Episodes**: runs where the residual averaged over ``SMOOTH_S`` exceeds ``K_HIGH`` times its
  noise (and 1 cm), extended while it stays above half of that (hysteresis). Each has an onset
  time and height, a signed peak and a duration.
- **Fit** (maximum likelihood on the train flights): onsets are a Poisson process of rate
  ``rate_hz * p(z)`` over the time free of an episode, and peak sizes ``U(0.2, 1) * magnitude_m
  * p(z)`` (Gaussian approximation), with the plugin's proximity ``p(z) = clip((zone - z/4r) /
  (zone - full), 0, 1)``; zone and full on a grid, rate and magnitude in closed form (the
  magnitude by least squares of the peak sizes on p). The onsets alone decide which zones are
  plausible; the sizes pick among those (see :func:`fit_process`).
  Durations, ramp, sign and turbulence from their sample statistics.
- **Height dependence**: likelihood ratio of the onsets against a rate with p = 1 everywhere
  (chi-square, 2 degrees of freedom): random episodes that do not grow near the ground are not
  this plugin's fault. Out of sample: the onset law fitted on train against the constant rate
  fitted on train, on the test flights' onsets (``test_lr``).
- **Random or scheduled**: a random process has Poisson onsets, a scheduled fault (the
  ``scheduled`` plugin's windows) starts at the same flight times in every flight. The
  statistic is the mean distance from each onset to the nearest onset of another flight; its
  null distribution comes from the fitted process itself, its onsets drawn on every flight's
  own height trajectory (``N_ONSET_DRAWS`` times), so flights with the same plan, which also
  bunch height-driven random onsets in time, are judged against that bunching. Onsets more
  aligned than the fitted random process gives (p < ``SCHEDULE_ALPHA``) are a time-scheduled
  fault: not this plugin.
- **Recognised** when the fitted process closes the distribution (below), or where the
  flights are too short for any random model to (two draws of the process differ more than
  the real residual differs from noise) when the height dependence holds on train and out of
  sample (see :attr:`StochasticFit.recognised`).
- **Closure in distribution**: per z/R band of the test flights, the 1-Wasserstein distance
  (``scipy.stats.wasserstein_distance``) between the real residual and the residual the
  simulator gives on the same height trajectory, without the fault (noise only) and with the
  fitted plugin (``N_DRAWS`` seeds pooled), before and after.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2, wasserstein_distance

from plugins.base import AltimeterContext, FloatArray
from plugins.faults import ALTIMETER_FAULTS
from plugins.faults.stochastic_ge import StochasticGroundEffectFault
from simgap.channels import Channel
from simgap.signals import moving_average
from simgap.where import Z_OVER_R_EDGES, fast_noise

PLUGIN = "stochastic_ge"
FAMILY = "stochastic_altimeter_fault"
SMOOTH_S = 0.25
K_HIGH = 5.0
MIN_EPISODE_M = 0.01
MIN_EPISODE_S = 0.3
MERGE_GAP_S = 0.3
MIN_EPISODES = 3
LR_ALPHA = 0.01
RECOGNISED_CLOSURE = 0.1
"""The fitted process must lower the Wasserstein distance to the real residual by this much
(the floor a true model leaves is often most of W_before on flights of a minute)."""
ONSET_LL_INTERVAL = 2.0
"""Zones whose onset log-likelihood is within this of the best are plausible (~95 %)."""
TEST_LR_MIN = 6.0
"""Out-of-sample evidence asked of the height law where the distribution cannot judge
(likelihood ratio e^3, the verdict's ``MIN_DELTA_IC``)."""
SCHEDULE_ALPHA = 0.001
N_ONSET_DRAWS = 1999
"""Onsets this unlikely under the fitted random process are taken as scheduled (a strict
level: real random episodes must not be lost to it; a scheduled fault's onsets align to the
detector's resolution, far beyond any draw)."""
N_DRAWS = 6
"""Draws of the fitted process. The real residual is compared with all draws pooled; each draw
with the others pooled gives the null spread (two realisations of a random process never match
sample by sample): the floor (median) and the limit a true model stays below (mean + 3 SD)."""
ZONE_GRID = np.linspace(1.0, 10.0, 37)
FULL_FRACTIONS = np.linspace(0.0, 0.9, 10)
"""full_z_over_r = fraction * zone (kept below the plugin's bound of 4)."""
DURATION_QUANTILES = (0.1, 0.9)
"""The plugin's duration range U(min, max) from these quantiles of the episodes' durations."""
UNIFORM_MEAN, UNIFORM_STD = 0.6, 0.8 / math.sqrt(12.0)
"""Mean and standard deviation of U(0.2, 1), the plugin's episode size factor."""


@dataclass(frozen=True, slots=True)
class Episode:
    """One detected fault episode of one log: onset [s], height at onset and at the peak [m],
    signed peak of the smoothed residual [m], duration [s], rise time to the peak [s]."""

    log: str
    t0_s: float
    t1_s: float
    z_onset_m: float
    z_peak_m: float
    peak_m: float
    rise_s: float

    @property
    def duration_s(self) -> float:
        return self.t1_s - self.t0_s


@dataclass(frozen=True, slots=True)
class BandStats:
    """Episode statistics in one z/R band (R = r): onsets per second of free time, mean |peak|
    [m], mean duration [s]; and the distributional gap before/after (Wasserstein [m])."""

    lo: float
    hi: float
    exposure_s: float
    onsets: int
    rate_hz: float
    mean_peak_m: float
    mean_duration_s: float
    w_before_m: float = math.nan
    w_after_m: float = math.nan


@dataclass(frozen=True)
class StochasticFit:
    """The fitted fault process (``params`` of the ``stochastic_ge`` plugin) and its evidence."""

    params: Mapping[str, float]
    episodes_train: int
    episodes_test: int
    lr_statistic: float
    lr_p_value: float
    bands: tuple[BandStats, ...]
    w_before_m: float
    w_after_m: float
    w_floor_m: float
    w_null_limit_m: float
    noise_m: float
    schedule_p_value: float = 1.0
    """p-value of onsets this aligned in flight time across flights under the fitted random
    process (small: a time-scheduled fault)."""
    test_lr: float = 0.0
    """The onsets' own height law against a height-independent rate on the test flights'
    onsets, 2 x log-likelihood ratio, both as fitted on train (:func:`_test_height_lr`)."""

    @property
    def closure(self) -> float:
        """1 - W_after / W_before, pooled over the bands (sample-weighted)."""
        return 1.0 - self.w_after_m / self.w_before_m if self.w_before_m > 0 else 0.0

    @property
    def closure_of_removable(self) -> float:
        """(W_before - W_after) / (W_before - W_floor), in [0, 1]: the share of the gap a
        random model can remove at all that the fitted one removes (1 - W_after / W_before
        when the floor is not below W_before: the flights are too short to tell more)."""
        room = self.w_before_m - self.w_floor_m
        if room <= 0.0:
            return max(self.closure, 0.0)
        return float(np.clip((self.w_before_m - self.w_after_m) / room, 0.0, 1.0))

    @property
    def time_scheduled(self) -> bool:
        return bool(self.schedule_p_value < SCHEDULE_ALPHA)

    @property
    def height_dependent(self) -> bool:
        return bool(self.lr_p_value < LR_ALPHA)

    @property
    def recognised(self) -> bool:
        """Enough episodes on the train flights, and on the test flights the process brings the
        simulated residual distribution closer to the real one by RECOGNISED_CLOSURE; or,
        where the flights are too short for any random model to close the distribution
        (W_floor >= W_before), the episodes grow near the ground on train and the height
        law fitted there predicts where the test flights' episodes start
        (``predicts_heights``). The onsets must not be ``time_scheduled`` (aligned in flight
        time beyond what the fitted random process gives on the same height trajectories).
        (Flights that stay inside the fault zone cannot show the height dependence, hence
        the distribution path. ``w_null_limit_m`` is reported, not required: a few dozen
        episodes leave the distance of even the true process to the real flights above the
        spread of its own draws. A height dependence judged on train alone, with the sizes
        pulling on the zone, recognised ArduPilot's EKF take-off and touchdown excursions as
        a fault in 4 of 8 flight sets without one.)"""
        in_distribution = self.closure >= RECOGNISED_CLOSURE
        return bool(
            self.episodes_train >= MIN_EPISODES
            and (in_distribution or (self.too_short_for_distribution and self.predicts_heights))
            and not self.time_scheduled
        )

    @property
    def too_short_for_distribution(self) -> bool:
        """Two draws of the fitted process differ more than the real residual differs from
        noise: no random model, the true one included, can close the distribution here."""
        return self.w_floor_m >= self.w_before_m

    @property
    def predicts_heights(self) -> bool:
        """The episodes grow near the ground on the train flights (likelihood ratio), and the
        height law fitted there predicts where the test flights' episodes start better than
        a constant rate by the verdict's evidence bar (2 x log LR >= TEST_LR_MIN)."""
        return self.height_dependent and self.test_lr >= TEST_LR_MIN

    @property
    def fragment(self) -> dict[str, object]:
        """``altimeter.fault`` of a config file."""
        return {"name": PLUGIN, "params": {k: round(float(v), 5) for k, v in self.params.items()}}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the True runs of ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def detect_episodes(
    ch: Channel, residual: FloatArray, noise_m: float, noise_tau: float
) -> list[Episode]:
    """Fault episodes of one altimeter channel (hysteresis on the smoothed residual)."""
    dt = ch.dt_s
    if dt <= 0 or len(residual) < 10:
        return []
    w = max(1, round(SMOOTH_S / dt))
    r = moving_average(residual - float(np.median(residual)), w)
    high = max(K_HIGH * noise_m * math.sqrt(max(noise_tau, 1.0) / w), MIN_EPISODE_M)
    above_low = np.abs(r) > 0.5 * high
    # merge short dips
    gap = round(MERGE_GAP_S / dt)
    for a, b in _runs(~above_low):
        if b - a <= gap and a > 0 and b < len(r):
            above_low[a:b] = True
    out = []
    for a, b in _runs(above_low):
        seg = r[a:b]
        if np.max(np.abs(seg)) < high or (b - a) * dt < MIN_EPISODE_S:
            continue
        k = a + int(np.argmax(np.abs(seg)))
        out.append(
            Episode(
                ch.log,
                float(ch.t[a]),
                float(ch.t[b - 1]),
                float(ch.height_m[a]),
                float(ch.height_m[k]),
                float(r[k]),
                float(ch.t[k] - ch.t[a]),
            )
        )
    return out


def proximity(height_m: FloatArray, rotor_radius_m: float, zone: float, full: float) -> FloatArray:
    """The plugin's p(z) (its z/R uses R = 4 r, as eq. 5.36)."""
    cls = StochasticGroundEffectFault
    s = np.asarray(height_m) / (cls.radius_scale * rotor_radius_m)
    return np.clip((zone - s) / (zone - full), 0.0, 1.0)


def _free_heights(
    channels: Sequence[Channel], episodes: Sequence[Episode]
) -> tuple[FloatArray, FloatArray]:
    """Heights [m] and time steps [s] of the samples outside every episode (the exposure)."""
    zs, dts = [], []
    for ch in channels:
        free = np.ones(len(ch.t), dtype=bool)
        for e in episodes:
            if e.log == ch.log:
                free &= ~((ch.t >= e.t0_s) & (ch.t <= e.t1_s))
        zs.append(ch.height_m[free])
        dts.append(np.full(int(free.sum()), ch.dt_s))
    return np.concatenate(zs), np.concatenate(dts)


def _onset_log_likelihood(
    episodes: Sequence[Episode],
    z_free: FloatArray,
    dt_free: FloatArray,
    p_of,
    rate_hz: float | None = None,
) -> tuple[float, float]:
    """(log-likelihood, rate_hz) of the onsets as a Poisson process of rate ``rate p(z)``
    over the time free of an episode, for one p(z); the rate fitted (maximum likelihood,
    onsets / exposure) unless ``rate_hz`` is given."""
    n = len(episodes)
    exposure = float(np.sum(p_of(z_free) * dt_free))
    rate = n / exposure if rate_hz is None and exposure > 0 else (rate_hz or 0.0)
    if (n == 0 and rate_hz is None) or exposure <= 0 or rate <= 0:
        return -math.inf, 0.0
    p_on = np.maximum(p_of(np.array([e.z_onset_m for e in episodes])), 1e-3)
    return float(np.sum(np.log(p_on))) + n * math.log(rate) - rate * exposure, rate


def _magnitude(episodes: Sequence[Episode], p_of) -> float:
    """magnitude_m by least squares of size = UNIFORM_MEAN * magnitude * p(z at the peak): an
    episode that peaks where p is small weighs little (a mean of size / p lets one such
    episode set the magnitude)."""
    p_pk = np.maximum(p_of(np.array([e.z_peak_m for e in episodes])), 1e-3)
    size = np.abs(np.array([e.peak_m for e in episodes]))
    return float(np.sum(size * p_pk) / np.sum(p_pk**2)) / UNIFORM_MEAN


def _size_log_likelihood(episodes: Sequence[Episode], p_of, noise_m: float) -> float:
    """Log-likelihood of the peak sizes ``U(0.2, 1) * magnitude * p(z at the peak)``
    (Gaussian approximation, magnitude by :func:`_magnitude`), for one p(z)."""
    p_pk = np.maximum(p_of(np.array([e.z_peak_m for e in episodes])), 1e-3)
    size = np.abs(np.array([e.peak_m for e in episodes]))
    magnitude = _magnitude(episodes, p_of)
    sd = UNIFORM_STD * magnitude * p_pk + noise_m
    return float(np.sum(-np.log(sd) - 0.5 * ((size - UNIFORM_MEAN * magnitude * p_pk) / sd) ** 2))


@dataclass(frozen=True)
class OnsetLaw:
    """Onset rate ``rate_hz * p(z)`` with the plugin's proximity p of ``zone`` / ``full``."""

    rate_hz: float
    zone_z_over_r: float
    full_z_over_r: float


def fit_process(
    channels: Sequence[Channel],
    episodes: Sequence[Episode],
    rotor_radius_m: float,
    noise_m: float,
    turbulence_m: float,
) -> tuple[dict[str, float], float, OnsetLaw]:
    """Plugin parameters, the likelihood-ratio statistic of the onsets against a rate that
    does not depend on the height, and the onsets' own best law (for the test flights'
    check, :func:`_test_height_lr`). The onsets decide which zones are plausible (within
    ``ONSET_LL_INTERVAL`` of their best log-likelihood); among those the joint likelihood
    with the peak sizes (the plugin scales both by p(z)) picks one. Whether episodes start
    more often near the ground is the fault's signature; their sizes need not follow it,
    and where they do not (rotorpy's episodes) sizes that pulled on the zone alone spread
    the process over heights where no episode starts."""
    z_free, dt_free = _free_heights(channels, episodes)
    grid = []
    for zone, frac in itertools.product(ZONE_GRID, FULL_FRACTIONS):
        full = min(frac * zone, 4.0)
        if full >= zone:
            continue

        def p_of(z: FloatArray, zone: float = zone, full: float = full) -> FloatArray:
            return proximity(z, rotor_radius_m, zone, full)

        ll_on, rate = _onset_log_likelihood(episodes, z_free, dt_free, p_of)
        ll_joint = ll_on + _size_log_likelihood(episodes, p_of, noise_m)
        grid.append((ll_on, ll_joint, rate, zone, full))
    onset_best = max(grid, key=lambda g: g[0])
    plausible = [g for g in grid if g[0] >= onset_best[0] - ONSET_LL_INTERVAL]
    _, _, rate, zone, full = max(plausible, key=lambda g: g[1])
    ll_const, _ = _onset_log_likelihood(
        episodes, z_free, dt_free, lambda z: np.ones_like(np.asarray(z, dtype=float))
    )
    mag = _magnitude(episodes, lambda z: proximity(z, rotor_radius_m, zone, full))
    specs = StochasticGroundEffectFault.parameters
    # the middle 80 % of the durations: one long run (episodes merged while the vehicle sat
    # on the floor) does not set the range every drawn episode spans
    lo_q, hi_q = np.quantile([e.duration_s for e in episodes], DURATION_QUANTILES)
    lo_d = float(np.clip(lo_q, specs["min_duration_s"].lower, 10.0))
    hi_d = float(np.clip(hi_q, lo_d, specs["max_duration_s"].upper))
    rise = max(e.rise_s for e in episodes)
    params = {
        "rate_hz": float(np.clip(rate, 0.0, specs["rate_hz"].upper)),
        "magnitude_m": float(np.clip(mag, 0.0, specs["magnitude_m"].upper)),
        "zone_z_over_r": zone,
        "full_z_over_r": full,
        "min_duration_s": lo_d,
        "max_duration_s": hi_d,
        "max_ramp_up_s": float(np.clip(rise, specs["max_ramp_up_s"].lower, 5.0)),
        "turbulence_m": float(np.clip(turbulence_m, 0.0, specs["turbulence_m"].upper)),
        "p_upward": float(np.mean([e.peak_m > 0 for e in episodes])),
    }
    lr = 2.0 * (onset_best[0] - ll_const) if math.isfinite(ll_const) else math.inf
    return params, lr, OnsetLaw(onset_best[2], onset_best[3], onset_best[4])


def simulate_residual(
    ch: Channel, params: Mapping[str, float] | None, noise_m: float, seed: int, r_m: float
) -> FloatArray:
    """The altimeter residual the simulator gives on this channel's height trajectory: the
    fault plugin (None: no fault) plus white noise of ``noise_m``; the fault sees the logged
    rotor wash (``thrust_over_weight`` input, else hover all along)."""
    rng = np.random.default_rng(seed)
    out = rng.normal(0.0, noise_m, len(ch.t))
    if params is None:
        return out
    fault = ALTIMETER_FAULTS.create(PLUGIN, **params)
    fault.reset(np.random.default_rng(seed + 1))
    wash = ch.inputs.get("thrust_over_weight", np.ones(len(ch.t)))
    for i, (t, z, vz) in enumerate(zip(ch.t, ch.height_m, ch.vz_m_s, strict=True)):
        ctx = AltimeterContext(float(t), float(z), float(z), 0.0, float(vz), r_m, float(wash[i]))
        out[i] += fault.delta(ctx)
    return out


def _band_labels(height_m: FloatArray, r_m: float) -> np.ndarray:
    return np.searchsorted(np.asarray(Z_OVER_R_EDGES[1:-1]), height_m / r_m, side="right")


def identify(
    train: Sequence[Channel],
    test: Sequence[Channel],
    residual_train: Sequence[FloatArray],
    residual_test: Sequence[FloatArray],
    rotor_radius_m: float,
    seed: int = 0,
) -> StochasticFit | None:
    """Fit the fault process on the train altimeter channels and judge it on the test ones.
    None when the train flights hold fewer than ``MIN_EPISODES`` episodes."""
    noise_m, tau = fast_noise(train)
    eps_train = [
        e
        for ch, r in zip(train, residual_train, strict=True)
        for e in detect_episodes(ch, r, noise_m, tau)
    ]
    if len(eps_train) < MIN_EPISODES:
        return None
    eps_test = [
        e
        for ch, r in zip(test, residual_test, strict=True)
        for e in detect_episodes(ch, r, noise_m, tau)
    ]
    turbulence = _turbulence(train, residual_train, eps_train, rotor_radius_m, noise_m)
    params, lr, law = fit_process(train, eps_train, rotor_radius_m, noise_m, turbulence)
    test_lr = _test_height_lr(train, eps_train, test, eps_test, law, rotor_radius_m)
    real = np.concatenate([r - float(np.median(r)) for r in residual_test])
    labels = np.concatenate([_band_labels(ch.height_m, rotor_radius_m) for ch in test])
    before = np.concatenate(
        [
            simulate_residual(ch, None, noise_m, seed + i, rotor_radius_m)
            for i, ch in enumerate(test)
        ]
    )
    after = [
        np.concatenate(
            [
                simulate_residual(ch, params, noise_m, seed + 1000 * d + i, rotor_radius_m)
                for i, ch in enumerate(test)
            ]
        )
        for d in range(N_DRAWS)
    ]
    bands, wb, wa, n_all = [], 0.0, 0.0, 0
    null = np.zeros(N_DRAWS)
    free_z, free_dt = _free_heights(test, eps_test)
    for k, (lo, hi) in enumerate(itertools.pairwise(Z_OVER_R_EDGES)):
        sel = labels == k
        if sel.sum() < 10:
            continue
        w_b = wasserstein_distance(real[sel], before[sel])
        w_a = wasserstein_distance(real[sel], np.concatenate([a[sel] for a in after]))
        for d in range(N_DRAWS):
            rest = np.concatenate([a[sel] for j, a in enumerate(after) if j != d])
            null[d] += wasserstein_distance(after[d][sel], rest) * sel.sum()
        n_b = int(sel.sum())
        wb, wa, n_all = wb + w_b * n_b, wa + w_a * n_b, n_all + n_b
        in_band = [e for e in eps_test if lo <= e.z_onset_m / rotor_radius_m < hi]
        zr_free = free_z / rotor_radius_m
        exposure = float(np.sum(free_dt[(zr_free >= lo) & (zr_free < hi)]))
        bands.append(
            BandStats(
                lo,
                hi,
                exposure,
                len(in_band),
                len(in_band) / exposure if exposure > 0 else 0.0,
                float(np.mean([abs(e.peak_m) for e in in_band])) if in_band else 0.0,
                float(np.mean([e.duration_s for e in in_band])) if in_band else 0.0,
                float(w_b),
                float(w_a),
            )
        )
    return StochasticFit(
        params=params,
        episodes_train=len(eps_train),
        episodes_test=len(eps_test),
        lr_statistic=lr,
        lr_p_value=float(chi2.sf(lr, 2)) if math.isfinite(lr) else 0.0,
        bands=tuple(bands),
        w_before_m=wb / max(n_all, 1),
        w_after_m=wa / max(n_all, 1),
        w_floor_m=float(np.median(null)) / max(n_all, 1),
        w_null_limit_m=float(np.mean(null) + 3.0 * np.std(null, ddof=1)) / max(n_all, 1),
        noise_m=noise_m,
        test_lr=test_lr,
        schedule_p_value=schedule_p_value(
            [*train, *test], [*eps_train, *eps_test], params, rotor_radius_m, seed
        ),
    )


def _test_height_lr(
    train: Sequence[Channel],
    eps_train: Sequence[Episode],
    test: Sequence[Channel],
    eps_test: Sequence[Episode],
    law: OnsetLaw,
    rotor_radius_m: float,
) -> float:
    """2 x log-likelihood ratio of the test flights' onsets under the onset law fitted on
    the train flights against a rate that does not depend on the height, also fitted on
    train (nothing is fitted on test: an out-of-sample check that the episodes start more
    often near the ground)."""

    def p_fit(z: FloatArray) -> FloatArray:
        return proximity(z, rotor_radius_m, law.zone_z_over_r, law.full_z_over_r)

    def ones(z: FloatArray) -> FloatArray:
        return np.ones_like(np.asarray(z, dtype=float))

    _, rate_const = _onset_log_likelihood(eps_train, *_free_heights(train, eps_train), ones)
    z_te, dt_te = _free_heights(test, eps_test)
    ll_fit, _ = _onset_log_likelihood(eps_test, z_te, dt_te, p_fit, law.rate_hz)
    ll_const, _ = _onset_log_likelihood(eps_test, z_te, dt_te, ones, rate_const)
    if not (math.isfinite(ll_fit) and math.isfinite(ll_const)):
        return 0.0
    return 2.0 * (ll_fit - ll_const)


def _nearest_other(onsets: Sequence[np.ndarray]) -> float:
    """Mean distance [s] from each onset to the nearest onset of another flight."""
    d = []
    for i, a in enumerate(onsets):
        others = np.concatenate([b for j, b in enumerate(onsets) if j != i])
        if len(a) and len(others):
            d.append(np.min(np.abs(a[:, None] - others[None, :]), axis=1))
    return float(np.mean(np.concatenate(d))) if d else math.inf


def draw_onsets(
    ch: Channel, params: Mapping[str, float], rotor_radius_m: float, rng: np.random.Generator
) -> FloatArray:
    """Onset times [s] of the fitted process on one flight's height trajectory: the plugin's
    cumulative hazard rate_hz * p(z) against Exp(1) thresholds, no onset inside an episode
    (durations U(min_duration_s, max_duration_s))."""
    p = proximity(ch.height_m, rotor_radius_m, params["zone_z_over_r"], params["full_z_over_r"])
    dt = np.diff(ch.t, prepend=ch.t[0])
    hazard = np.cumsum(params["rate_hz"] * p * dt)
    out, free_from = [], float(ch.t[0])
    while True:
        k0 = int(np.searchsorted(ch.t, free_from))
        if k0 >= len(ch.t):
            break
        base = hazard[k0 - 1] if k0 > 0 else 0.0
        k = int(np.searchsorted(hazard, base + rng.exponential(), side="left"))
        if k >= len(ch.t):
            break
        out.append(float(ch.t[k]))
        free_from = out[-1] + rng.uniform(params["min_duration_s"], params["max_duration_s"])
    return np.asarray(out)


def schedule_p_value(
    channels: Sequence[Channel],
    episodes: Sequence[Episode],
    params: Mapping[str, float],
    rotor_radius_m: float,
    seed: int = 0,
) -> float:
    """p-value that the onsets are no more aligned in flight time across flights than the
    fitted random process makes them on the same flights (``N_ONSET_DRAWS`` draws)."""
    starts = {ch.log: float(ch.t[0]) for ch in channels}
    # an episode under way when the log starts has no observed onset
    onsets = [
        np.array([e.t0_s - t0 for e in episodes if e.log == log and e.t0_s - t0 > SMOOTH_S])
        for log, t0 in starts.items()
    ]
    if sum(len(o) > 0 for o in onsets) < 2:
        return 1.0
    observed = _nearest_other(onsets)
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(N_ONSET_DRAWS):
        drawn = [draw_onsets(ch, params, rotor_radius_m, rng) - starts[ch.log] for ch in channels]
        hits += _nearest_other(drawn) <= observed
    return (hits + 1) / (N_ONSET_DRAWS + 1)


def _turbulence(
    channels: Sequence[Channel],
    residuals: Sequence[FloatArray],
    episodes: Sequence[Episode],
    r_m: float,
    noise_m: float,
) -> float:
    """Std [m] of the slow residual outside episodes below z/R = 4 beyond what the noise gives."""
    parts = []
    for ch, r in zip(channels, residuals, strict=True):
        free = ch.height_m / r_m < 4.0
        for e in episodes:
            if e.log == ch.log:
                free &= ~((ch.t >= e.t0_s) & (ch.t <= e.t1_s))
        w = max(1, round(SMOOTH_S / ch.dt_s)) if ch.dt_s > 0 else 1
        parts.append((moving_average(r - float(np.median(r)), w))[free])
    slow = np.concatenate(parts) if parts else np.zeros(0)
    if len(slow) < 20:
        return 0.0
    spread = 1.4826 * float(np.median(np.abs(slow - np.median(slow))))  # robust to small faults
    return math.sqrt(max(spread**2 - noise_m**2 / 10.0, 0.0))
