"""The whole diagnosis of train and test flights: channels, where, which, how much.

``diagnose(train, test, vehicle, seed)`` returns a :class:`GapReport`; ``to_json`` gives the
documented JSON shape (where / ranking / verdict, plus detail).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from simgap.candidates import Library, build_library
from simgap.channels import (
    Channel,
    FlightSignals,
    build_channels,
    estimate_vehicle_thrust,
    flight_signals,
    per_flight_thrust,
    pooled_rest_height,
)
from simgap.closed_loop import closed_loop_channel
from simgap.fit import (
    PARTIAL_CLOSURE,
    Diagnosis,
    FitResult,
    effect_change,
    prediction,
    rank_and_decide,
)
from simgap.logs import FlightLog, MissingColumnsError
from simgap.random_fault import attribute, deterministic_part
from simgap.stochastic import StochasticFit, identify
from simgap.vehicle import ThrustMapEstimate, VehicleDescription
from simgap.where import (
    WINDOW_S,
    Z_OVER_R_EDGES,
    ChannelWhere,
    EffectBand,
    effect_band,
    gap_series,
    locate,
)


@dataclass(frozen=True)
class BandGap:
    """Gap (RMS of the gap series) in one z/R band of the test logs, before and after."""

    lo: float
    hi: float
    n: int
    before: float
    after: float


@dataclass(frozen=True)
class GapReport:
    """Everything the report and the JSON show."""

    vehicle: VehicleDescription
    thrust: ThrustMapEstimate | None
    train: tuple[str, ...]
    test: tuple[str, ...]
    where: Mapping[str, ChannelWhere]
    diagnosis: Diagnosis
    library: Library
    how_much: Mapping[str, tuple[BandGap, ...]]
    channels_test: Mapping[str, tuple[Channel, ...]] = field(repr=False)
    notes: tuple[str, ...] = ()
    effect_bands: tuple[EffectBand, ...] = ()
    """Per blamed effect: where it changes the prediction and the gap is significant."""
    columns_from: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    """Per log whose importer chose its columns (.bin, .ulg): column -> source, and "truth"."""

    @property
    def main_where(self) -> ChannelWhere | None:
        """The channel that holds the gap: the verdict's channel, else the strongest cause
        channel (the closed-loop replay shows consequences, it is never the main one)."""
        v = self.diagnosis.verdict
        if v.channel in self.where:
            return self.where[v.channel]
        sig = [w for w in self.where.values() if w.significant and w.channel != "closed_loop"]
        return max(sig, key=lambda w: w.strength) if sig else None


def split_by_flight(logs: Sequence[FlightLog]) -> tuple[list[FlightLog], list[FlightLog]]:
    """Default split: every second flight is a test flight (never split inside a flight)."""
    if len(logs) < 2:
        raise ValueError(
            "train/test are split by flight: give at least two logs, or --train and --test"
        )
    return [g for i, g in enumerate(logs) if i % 2 == 0], [g for i, g in enumerate(logs) if i % 2]


def diagnose(
    train: Sequence[FlightLog],
    test: Sequence[FlightLog],
    vehicle: VehicleDescription,
    seed: int = 0,
    references: Mapping[str, Sequence[FlightLog]] | None = None,
) -> GapReport:
    """Diagnose the gap between the nominal simulator and the logs.

    ``references``: named sets of other flights of the same vehicle (e.g. far from the
    ground), used only to separate candidates the train and test flights cannot tell apart
    (:mod:`simgap.evidence`); the report says when they decided."""
    if not train or not test:
        raise ValueError("need at least one train log and one test log")
    rng = np.random.default_rng(seed)
    notes: list[str] = [s for g in (*train, *test) if (s := g.dropped_summary())]
    notes += [f"{g.name}: frame {g.frame}" for g in (*train, *test) if g.frame]
    notes += [
        f"{g.name}: {c} from {src}" for g in (*train, *test) for c, src in g.columns_from.items()
    ]
    logs = [*train, *test]
    signals = pooled_rest_height(logs, [flight_signals(g, vehicle) for g in logs], vehicle)
    sig_train, sig_test = signals[: len(train)], signals[len(train) :]
    thrust = _thrust_map(sig_train, vehicle, notes)
    sig_refs = {
        name: pooled_rest_height(list(g), [flight_signals(x, vehicle) for x in g], vehicle)
        for name, g in (references or {}).items()
        if g
    }
    if thrust is not None:
        every = [*signals, *(s for group in sig_refs.values() for s in group)]
        thrust = per_flight_thrust(every, vehicle, thrust)
    ch_train = _channels(sig_train, vehicle, thrust)
    ch_test = _channels(sig_test, vehicle, thrust)
    if not ch_test or not ch_train:
        raise MissingColumnsError(
            "no residual channel can be formed: the dynamics channel needs thrust_cmd and a "
            "height (truth_z best); the altimeter channel needs alt and truth_z or z_vision; "
            "the vision channel needs z_vision and truth_z"
        )
    notes += _unbuilt_channels([*train, *test], {*ch_train, *ch_test})
    for name in sorted(set(ch_train) ^ set(ch_test)):
        notes.append(
            f"channel {name} exists only in the {'train' if name in ch_train else 'test'} logs"
        )
    radius_m = vehicle.airframe.rotor_radius_m
    where = {
        name: locate([*ch_train.get(name, ()), *ch_test[name]], radius_m, rng)
        for name in ch_test
    }
    library = build_library(vehicle, ch_train)
    ch_refs = {name: _channels(group, vehicle, thrust) for name, group in sig_refs.items()}
    diagnosis = rank_and_decide(library, ch_train, ch_test, where, radius_m, ch_refs)
    diagnosis = _random_altimeter_fault(diagnosis, library, ch_train, ch_test, where, vehicle, seed)
    bands = tuple(
        _effect_band(f, diagnosis, ch_test[f.channel], where[f.channel], radius_m)
        for f in diagnosis.verdict.combination
    )
    how_much = {
        c: _band_gaps(ch_test[c], after_for(c, diagnosis), radius_m) for c in ch_test
    }
    return GapReport(
        vehicle=vehicle,
        thrust=thrust,
        train=tuple(g.name for g in train),
        test=tuple(g.name for g in test),
        where=where,
        diagnosis=diagnosis,
        library=library,
        how_much=how_much,
        channels_test={k: tuple(v) for k, v in ch_test.items()},
        notes=tuple(notes),
        columns_from={g.name: g.columns_from for g in (*train, *test) if g.columns_from},
        effect_bands=bands,
    )


def _random_altimeter_fault(
    diagnosis: Diagnosis,
    library: Library,
    train: Mapping[str, Sequence[Channel]],
    test: Mapping[str, Sequence[Channel]],
    where: Mapping[str, ChannelWhere],
    vehicle: VehicleDescription,
    seed: int,
) -> Diagnosis:
    """A significant altimeter gap that no deterministic effect explains: look for a random
    fault process (:mod:`simgap.stochastic`) under any deterministic part."""
    if "altimeter" not in train or "altimeter" not in test or not where["altimeter"].significant:
        return diagnosis
    blamed = after_for("altimeter", diagnosis)
    if blamed is not None and blamed.closure_test >= PARTIAL_CLOSURE:
        return diagnosis
    tr, te = train["altimeter"], test["altimeter"]
    none = diagnosis.none_candidates["altimeter"]
    det = deterministic_part(
        library.for_channel("altimeter"), none, tr, te, where["altimeter"].tau_samples
    )

    def residuals(chs: Sequence[Channel]) -> list[np.ndarray]:
        return [ch.measured - prediction(det, none, ch) if det else ch.residual for ch in chs]

    fit = identify(tr, te, residuals(tr), residuals(te), vehicle.airframe.rotor_radius_m, seed)
    if fit is None:
        return diagnosis
    v = diagnosis.verdict
    verdict = attribute(v, fit, det, where) if fit.recognised else replace(v, stochastic=fit)
    return replace(diagnosis, verdict=verdict)


def _effect_band(
    fit: FitResult,
    diagnosis: Diagnosis,
    test: Sequence[Channel],
    where: ChannelWhere,
    rotor_radius_m: float,
) -> EffectBand:
    none = diagnosis.none_candidates[fit.channel]
    base = diagnosis.none_by_channel[fit.channel]
    change = [effect_change(fit, base, none, ch) for ch in test]
    return effect_band(
        test, change, fit.residual_after, where, rotor_radius_m, fit.effect, fit.window_s
    )


CHANNEL_COLUMNS = {
    "dynamics": ("thrust_cmd",),
    "altimeter": ("alt",),
    "vision": ("z_vision", "truth_z"),
    "closed_loop": ("vz_cmd",),
}
"""The column each channel needs besides a height (truth_z best)."""


def _unbuilt_channels(logs: Sequence[FlightLog], built: set[str]) -> list[str]:
    """One note per channel that could not be built, naming the missing columns."""
    out = []
    for name, cols in CHANNEL_COLUMNS.items():
        if name in built:
            continue
        missing = sorted({c for g in logs for c in cols if not g.has(c)})
        why = f"no column {', '.join(missing)}" if missing else "too few usable samples"
        out.append(f"channel {name} not built: {why}")
    return out


def _thrust_map(
    signals: Sequence[FlightSignals], vehicle: VehicleDescription, notes: list[str]
) -> ThrustMapEstimate | None:
    try:
        return estimate_vehicle_thrust(list(signals), vehicle)
    except (MissingColumnsError, ValueError) as err:
        notes.append(f"no dynamics channel: {err}")
        return None


def _channels(
    signals: Sequence[FlightSignals], vehicle: VehicleDescription, thrust: ThrustMapEstimate | None
) -> dict[str, list[Channel]]:
    out: dict[str, list[Channel]] = {}
    for sig in signals:
        channels = build_channels(sig, vehicle, thrust)
        replay = closed_loop_channel(sig, vehicle, thrust.for_log(sig.log.name) if thrust else None)
        if replay is not None:
            channels["closed_loop"] = replay
        for name, ch in channels.items():
            out.setdefault(name, []).append(ch)
    return out


def after_for(channel: str, diagnosis: Diagnosis) -> FitResult | None:
    """The fit of the verdict that acts on ``channel``, if any."""
    for fit in diagnosis.verdict.combination:
        if fit.channel == channel:
            return fit
    return None


def _band_gaps(
    channels: Sequence[Channel], fit: FitResult | None, rotor_radius_m: float
) -> tuple[BandGap, ...]:
    window = fit.window_s if fit is not None else WINDOW_S
    before = np.concatenate([gap_series(ch, None, window) for ch in channels])
    after = (
        np.concatenate(
            [gap_series(ch, r, window) for ch, r in zip(channels, fit.residual_after, strict=True)]
        )
        if fit is not None
        else before
    )
    zr = np.concatenate([ch.height_m for ch in channels]) / rotor_radius_m
    out = []
    for lo, hi in itertools.pairwise(Z_OVER_R_EDGES):
        sel = (zr >= lo) & (zr < hi)
        if sel.sum() >= 10:
            out.append(
                BandGap(
                    lo,
                    hi,
                    int(sel.sum()),
                    float(np.sqrt(np.mean(before[sel] ** 2))),
                    float(np.sqrt(np.mean(after[sel] ** 2))),
                )
            )
    return tuple(out)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _fit_json(fit: FitResult) -> dict[str, Any]:
    return {
        "effect": fit.effect,
        "family": fit.family,
        "channel": fit.channel,
        "params": {k: float(v) for k, v in fit.params.items()},
        "ci95": {k: [_finite(a), _finite(b)] for k, (a, b) in fit.ci95.items()},
        "closure_test": float(fit.closure_test),
        "gap_before": float(fit.gap_before),
        "gap_after": float(fit.gap_after),
        "gap_window_s": float(fit.window_s),
        "members": [m.effect for m in fit.members],
        "shares_of_closure": [float(x) for x in fit.shares],
    }


def stochastic_json(fit: StochasticFit | None) -> dict[str, Any] | None:
    """The random altimeter fault process: plugin parameters, evidence, per-band statistics."""
    if fit is None:
        return None
    return {
        "recognised": bool(fit.recognised),
        "plugin": fit.fragment,
        "episodes_train": fit.episodes_train,
        "episodes_test": fit.episodes_test,
        "height_dependent": bool(fit.height_dependent),
        "time_scheduled": bool(fit.time_scheduled),
        "schedule_p_value": fit.schedule_p_value,
        "lr_statistic": _finite(fit.lr_statistic),
        "lr_p_value": fit.lr_p_value,
        "wasserstein_m": {
            "before": fit.w_before_m,
            "after": fit.w_after_m,
            "floor": fit.w_floor_m,
            "null_limit": fit.w_null_limit_m,
        },
        "closure": fit.closure,
        "closure_of_removable": fit.closure_of_removable,
        "bands": [
            {
                "z_over_R": [b.lo, _finite(b.hi)],
                "exposure_s": b.exposure_s,
                "onsets": b.onsets,
                "onset_rate_hz": b.rate_hz,
                "mean_peak_m": b.mean_peak_m,
                "mean_duration_s": b.mean_duration_s,
                "w_before_m": b.w_before_m,
                "w_after_m": b.w_after_m,
            }
            for b in fit.bands
        ],
    }


def to_json(report: GapReport) -> dict[str, Any]:
    """The documented JSON: where, ranking, verdict (plus channels, thrust map, notes)."""
    main = report.main_where
    d = report.diagnosis
    v = d.verdict
    where = {
        "channel": main.channel if main else "",
        "z_over_R_band": list(main.band) if main and main.band else [],
        "band_at_hold": bool(main.band_at_hold) if main else False,
        "windows": [[w.t0_s, w.t1_s] for w in main.windows] if main else [],
        "windows_detail": [
            {"log": w.log, "t0": w.t0_s, "t1": w.t1_s, "mean": w.mean, "p_value": w.p_value}
            for w in (main.windows if main else ())
        ],
        "z_over_R_means_R": "rotor radius r",
    }
    ranking = [{**_fit_json(r.fit), "weight": r.weight, "delta_ic": r.delta_ic} for r in d.ranking]
    return {
        "where": where,
        "ranking": ranking,
        "verdict": {
            "family": v.family,
            "effect": v.effect,
            "channel": v.channel,
            "status": v.status,
            "explained": v.explained,
            "closure_test": v.closure_test,
            "combination": [_fit_json(f) for f in v.combination],
            "unexplained_channels": list(v.unexplained_channels),
            "reasons": list(v.reasons),
            "stochastic": stochastic_json(v.stochastic),
        },
        "effect_bands": [
            {
                "effect": b.effect,
                "channel": b.channel,
                "z_over_R_band": list(b.band) if b.band else [],
                "bins": [list(x) for x in b.bins],
                "worse_outside": [[lo, _finite(hi)] for lo, hi in b.worse_outside],
            }
            for b in report.effect_bands
        ],
        "channels": {
            name: {
                "unit": w.unit,
                "gap_rms": w.gap_rms,
                "significant": w.significant,
                "z_over_R_band": list(w.band) if w.band else [],
                "z_bins": [
                    {
                        "lo": b.lo,
                        "hi": _finite(b.hi),
                        "n": b.n,
                        "mean": b.mean,
                        "p_value": b.p_value,
                    }
                    for b in w.z_bins
                ],
                "windows": [[x.t0_s, x.t1_s] for x in w.windows],
            }
            for name, w in report.where.items()
        },
        "how_much": {
            c: [
                {"z_over_R": [g.lo, _finite(g.hi)], "before": g.before, "after": g.after}
                for g in bands
            ]
            for c, bands in report.how_much.items()
        },
        "thrust_map": None
        if report.thrust is None
        else {
            "max_thrust_n": report.thrust.max_thrust_n,
            "ci95_n": list(report.thrust.ci95_n),
            "hover_thrust_cmd": report.thrust.hover_thrust_cmd,
            "estimated": not report.thrust.given,
            "per_flight_n": dict(report.thrust.per_flight_n),
            "heterogeneity_p": report.thrust.heterogeneity_p,
        },
        "train": list(report.train),
        "test": list(report.test),
        "skipped_plugins": dict(report.library.skipped),
        "notes": list(report.notes),
        "columns_from": {name: dict(c) for name, c in report.columns_from.items()},
    }
