"""Accuracy and command quality of several laws over seeds of one scenario, as the law tests
compare them (``benchmarks/bench_smoothness.py`` prints the same figures)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.record.command_quality import command_quality, inner_loop_bandwidth_hz
from gcs.scenarios import Scenario
from lab.sim.runner import run_scenario

CLAMP_M_S = 0.5  # the safety guard's default v_z clamp


@dataclass(frozen=True)
class Scores:
    """Per law: mean RMSE [m], mean v_z total variation [m/s per s], summed clamp time [s]."""

    rmse: dict[str, float]
    tv: dict[str, float]
    clamp: dict[str, float]


def score_laws(spec: Scenario, laws: tuple[str, ...], seeds: int) -> Scores:
    """Fly each law on seeds 0..``seeds``-1 and score its hold (after ``rmse_from_s``)."""
    bandwidth = inner_loop_bandwidth_hz(10.0, 10.0)
    rmse: dict[str, float] = {}
    tv: dict[str, float] = {}
    clamp: dict[str, float] = {}
    for c in laws:
        runs = [run_scenario(spec, c, seed=s) for s in range(seeds)]
        rmse[c] = float(np.mean([r.metrics.rmse_m for r in runs]))
        qs = []
        for r in runs:
            t = r.series["t"]
            w = t >= spec.rmse_from_s
            vz = np.clip(r.series["vz_cmd"][w], -CLAMP_M_S, CLAMP_M_S)
            qs.append(command_quality(t[w], vz, CLAMP_M_S, bandwidth))
        tv[c] = float(np.mean([q.tv_m_s2 for q in qs]))
        clamp[c] = float(np.sum([q.clamp_s for q in qs]))
    return Scores(rmse, tv, clamp)
