"""The whole diagnosis of train and test flights: channels, where, which, how much.

``diagnose(train, test, vehicle, seed)`` returns a :class:`GapReport`; ``to_json`` gives the
documented JSON shape (where / ranking / verdict, plus detail).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gcs.diagnose.candidates import Library, build_library
from gcs.diagnose.channels import (
    Channel,
    FlightSignals,
    build_channels,
    estimate_vehicle_thrust,
    flight_signals,
)
from gcs.diagnose.closed_loop import closed_loop_channel
from gcs.diagnose.fit import Diagnosis, FitResult, rank_and_decide
from gcs.diagnose.logs import FlightLog, MissingColumnsError
from gcs.diagnose.vehicle import ThrustMapEstimate, VehicleDescription
from gcs.diagnose.where import WINDOW_S, Z_OVER_R_EDGES, ChannelWhere, gap_series, locate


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
) -> GapReport:
    """Diagnose the gap between the nominal simulator and the logs."""
    if not train or not test:
        raise ValueError("need at least one train log and one test log")
    rng = np.random.default_rng(seed)
    notes: list[str] = [s for g in (*train, *test) if (s := g.dropped_summary())]
    sig_train = [flight_signals(g, vehicle) for g in train]
    sig_test = [flight_signals(g, vehicle) for g in test]
    thrust = _thrust_map(sig_train, vehicle, notes)
    ch_train = _channels(sig_train, vehicle, thrust)
    ch_test = _channels(sig_test, vehicle, thrust)
    if not ch_test or not ch_train:
        raise MissingColumnsError(
            "no residual channel can be formed: the dynamics channel needs thrust_cmd and a "
            "height (truth_z best); the altimeter channel needs alt and truth_z or z_vision; "
            "the vision channel needs z_vision and truth_z"
        )
    for name in sorted(set(ch_train) ^ set(ch_test)):
        notes.append(
            f"channel {name} exists only in the {'train' if name in ch_train else 'test'} logs"
        )
    where = {
        name: locate([*ch_train.get(name, ()), *ch_test[name]], vehicle.rotor_radius_m, rng)
        for name in ch_test
    }
    library = build_library(vehicle, ch_train)
    diagnosis = rank_and_decide(library, ch_train, ch_test, where)
    how_much = {
        c: _band_gaps(ch_test[c], after_for(c, diagnosis), vehicle.rotor_radius_m) for c in ch_test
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
    )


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
        replay = closed_loop_channel(sig, vehicle, thrust.max_thrust_n if thrust else None)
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
    }


def to_json(report: GapReport) -> dict[str, Any]:
    """The documented JSON: where, ranking, verdict (plus channels, thrust map, notes)."""
    main = report.main_where
    d = report.diagnosis
    v = d.verdict
    where = {
        "channel": main.channel if main else "",
        "z_over_R_band": list(main.band) if main and main.band else [],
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
        },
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
        },
        "train": list(report.train),
        "test": list(report.test),
        "skipped_plugins": dict(report.library.skipped),
        "notes": list(report.notes),
    }
