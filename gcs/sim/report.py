"""Campaigns over controllers and seeds, their summary, the rich table and the JSON record."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from rich.table import Table

from gcs.sim.runner import RunResult, run_scenario
from gcs.sim.scenarios import ScenarioSpec

THESIS_TABLE_5_4 = {"pd": 0.0214, "ftc1": 0.0172, "ftc2": 0.0155}
"""Thesis Table 5.4: RMSE [m] of the simulated strategies (one run)."""
THESIS_IMPROVEMENT_PCT = {"ftc1": 24.41, "ftc2": 38.06}
"""Thesis 5.2.3: improvement of the RMSE over the PD, in percent."""


def run_campaign(
    spec: ScenarioSpec, controllers: Sequence[str], seeds: Sequence[int]
) -> dict[str, list[RunResult]]:
    """Every controller on every seed (same seed -> same faults for every controller)."""
    return {c: [run_scenario(spec, c, seed=s) for s in seeds] for c in controllers}


def _stats(values: Sequence[float]) -> dict[str, float]:
    arr = np.asarray(values, dtype=np.float64)
    finite = arr[np.isfinite(arr)]
    if finite.size == 0:
        return {"mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
    return {
        "mean": float(finite.mean()),
        "std": float(finite.std(ddof=1)) if finite.size > 1 else 0.0,
        "min": float(finite.min()),
        "max": float(finite.max()),
    }


def summarize(results: dict[str, list[RunResult]], baseline: str = "pd") -> dict[str, Any]:
    """Per controller: RMSE statistics over seeds, the paired improvement over ``baseline``
    (per seed: 100 (1 - rmse / rmse_baseline), then mean/std), precision and recall."""
    base = results.get(baseline)
    out: dict[str, Any] = {}
    for name, runs in results.items():
        rmse = [r.metrics.rmse_m for r in runs]
        entry: dict[str, Any] = {
            "rmse": _stats(rmse)["mean"],
            "rmse_stats": _stats(rmse),
            "rmse_full": _stats([r.metrics.rmse_full_m for r in runs])["mean"],
            "max_abs_error": _stats([r.metrics.max_abs_error_m for r in runs])["mean"],
            "precision": _stats([r.metrics.precision for r in runs])["mean"],
            "recall": _stats([r.metrics.recall for r in runs])["mean"],
            "seeds": [r.seed for r in runs],
        }
        if base is not None and name != baseline:
            gains = [
                100.0 * (1.0 - r.metrics.rmse_m / b.metrics.rmse_m)
                for r, b in zip(runs, base, strict=True)
            ]
            entry["improvement_pct"] = _stats(gains)["mean"]
            entry["improvement_pct_stats"] = _stats(gains)
        out[name] = entry
    return out


def _fmt(x: float | None, spec: str) -> str:
    return "—" if x is None or not math.isfinite(x) else format(x, spec)


def render_table(summary: dict[str, Any], title: str, n_seeds: int) -> Table:
    """Measured RMSE and improvement next to the thesis's Table 5.4 numbers."""
    table = Table(title=title)
    spread = n_seeds > 1
    for col in ("controller", "RMSE [m]" + (" mean ± sd" if spread else ""), "thesis RMSE",
                "vs PD" + (" mean ± sd" if spread else ""), "thesis vs PD",
                "RMSE 0-end [m]", "precision", "recall"):  # fmt: skip
        table.add_column(col, justify="left" if col == "controller" else "right")
    for name, e in summary.items():
        rmse = _fmt(e["rmse"], ".4f")
        imp = e.get("improvement_pct")
        imp_s = _fmt(imp, "+.1f") + (" %" if imp is not None else "")
        if spread:
            rmse += f" ± {_fmt(e['rmse_stats']['std'], '.4f')}"
            if imp is not None:
                imp_s = f"{_fmt(imp, '+.1f')} ± {_fmt(e['improvement_pct_stats']['std'], '.1f')} %"
        thesis_imp = THESIS_IMPROVEMENT_PCT.get(name)
        table.add_row(
            name,
            rmse,
            _fmt(THESIS_TABLE_5_4.get(name), ".4f"),
            imp_s,
            "—" if thesis_imp is None else f"+{thesis_imp:.1f} %",
            _fmt(e["rmse_full"], ".4f"),
            _fmt(e["precision"], ".2f"),
            _fmt(e["recall"], ".2f"),
        )
    return table


def thesis_record() -> dict[str, Any]:
    return {**THESIS_TABLE_5_4, "improvement_pct": THESIS_IMPROVEMENT_PCT}
