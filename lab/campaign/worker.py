"""One campaign run in a worker process: task -> one results row (plain Python values)."""

from __future__ import annotations

import dataclasses
import json
import time
from typing import Any

import numpy as np

from gcs.record.run_metrics import RunMetrics
from lab.campaign.expand import RunTask
from lab.campaign.overrides import build_spec
from lab.sim.runner import run_scenario

INPUT_COLUMNS = ("run_key", "scenario", "controller", "seed")
SCORE_COLUMNS = tuple(f.name for f in dataclasses.fields(RunMetrics))
METRIC_COLUMNS = (*SCORE_COLUMNS, "effort_rms_m_s", "min_height_m")
"""Per-run scores: gcs.record.run_metrics.RunMetrics, plus effort_rms_m_s (RMS of the velocity
command vz_cmd over the statistics window, m/s) and min_height_m (lowest true height once the outer
loop is active; 0 means the vehicle touched the floor)."""
TIMING_COLUMNS = ("wall_s",)
"""Not part of the result's identity: the run's wall-clock time in the worker."""


def column_value(value: Any) -> Any:
    """A grid value as a Parquet cell: scalars as they are, anything else as JSON."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return json.dumps(value)


def execute(task: RunTask) -> dict[str, Any]:
    """Run ``task`` and return its row: inputs, grid columns, metrics, timing."""
    t0 = time.perf_counter()
    spec = build_spec(task.scenario, dict(task.overrides))
    result = run_scenario(spec, task.controller, seed=task.seed)
    s = result.series
    window = s["t"] >= spec.rmse_from_s - 1e-9
    active = s["t"] >= spec.outer_start_s - 1e-9
    row: dict[str, Any] = {
        "run_key": task.key,
        "scenario": task.scenario,
        "controller": task.controller,
        "seed": task.seed,
    }
    row.update({path: column_value(v) for path, v in task.point})
    metrics = result.metrics.as_dict()
    row.update({k: metrics[k] for k in SCORE_COLUMNS})
    row["effort_rms_m_s"] = float(np.sqrt(np.mean(s["vz_cmd"][window] ** 2)))
    row["min_height_m"] = float(np.min(s["truth_z"][active]))
    row["wall_s"] = time.perf_counter() - t0
    return row
