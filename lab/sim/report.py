"""Campaigns over controllers and seeds, their summary, the rich table and the JSON record."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from rich.markup import escape
from rich.table import Table

from gcs.scenarios import Improvement, Scenario
from lab.sim.runner import RunResult, run_scenario

STAT_HEADERS = {
    "rmse": "RMSE",
    "max_abs_error": "max |e|",
    "mean_error": "mean e",
    "std_error": "std e",
}
"""Table headers of the height-error statistics (e = z_ref - z, metres)."""


def run_campaign(
    spec: Scenario, controllers: Sequence[str], seeds: Sequence[int]
) -> dict[str, list[RunResult]]:
    """Every controller row on every seed (same seed -> same random draws for every row)."""
    return {c: [run_scenario(spec, c, seed=s) for s in seeds] for c in controllers}


def improvement_pct(value: float, base: float, how: Improvement) -> float:
    """The thesis's improvement of ``value`` over ``base`` in percent (see ``Improvement``)."""
    if how == "ratio":
        return 100.0 * (base / value - 1.0)
    return 100.0 * (1.0 - value / base)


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


def summarize(results: dict[str, list[RunResult]], spec: Scenario) -> dict[str, Any]:
    """Per row: the seed means of every statistic (``<stat>_stats``: mean/std/min/max over
    seeds), precision and recall per sample and per episode (means over the seeds where
    they are defined, see ``gcs.record.run_metrics``); against ``spec.baseline``:
    ``improvement_pct`` of the mean RMSE in the thesis's definition (``spec.improvement``),
    ``reduction_pct`` = 1 - x / base of each shown statistic's mean,
    ``improvement_pct_stats`` of the per-seed paired RMSE improvement, and ``better_seeds``
    (seeds with a lower RMSE than the baseline)."""
    base = results.get(spec.baseline)
    out: dict[str, Any] = {}
    for key, runs in results.items():
        m = [r.metrics for r in runs]
        entry: dict[str, Any] = {"label": spec.row_label(key)}
        for stat in ("rmse", "max_abs_error", "mean_error", "std_error", "rmse_full"):
            s = _stats([getattr(x, f"{stat}_m") for x in m])
            entry[stat], entry[f"{stat}_stats"] = s["mean"], s
        for score in ("precision", "recall", "episode_precision", "episode_recall"):
            entry[score] = _stats([getattr(x, score) for x in m])["mean"]
        entry["seeds"] = [r.seed for r in runs]
        out[key] = entry
    if base is None:
        return out
    b = out[spec.baseline]
    for key, runs in results.items():
        if key == spec.baseline:
            continue
        e = out[key]
        e["improvement_pct"] = improvement_pct(e["rmse"], b["rmse"], spec.improvement)
        e["reduction_pct"] = {s: improvement_pct(e[s], b[s], "reduction") for s in spec.stats}
        paired = [
            improvement_pct(r.metrics.rmse_m, rb.metrics.rmse_m, spec.improvement)
            for r, rb in zip(runs, base, strict=True)
        ]
        e["improvement_pct_stats"] = _stats(paired)
        e["better_seeds"] = sum(
            r.metrics.rmse_m < rb.metrics.rmse_m for r, rb in zip(runs, base, strict=True)
        )
    return out


def thesis_improvements(spec: Scenario) -> dict[str, float]:
    """The thesis's own RMSE improvements over the baseline, from its table (e.g. 24.41 % and
    38.06 % for Table 5.4, 39 % for Table 5.3)."""
    base = spec.thesis.get(spec.baseline, {}).get("rmse")
    return {
        key: improvement_pct(values["rmse"], base, spec.improvement)
        for key, values in spec.thesis.items()
        if key != spec.baseline and base is not None and "rmse" in values
    }


def thesis_record(spec: Scenario) -> dict[str, Any]:
    """The thesis's numbers for ``spec``: its table, its improvements and their definition."""
    return {
        "source": spec.thesis_source,
        **{k: dict(v) for k, v in spec.thesis.items()},
        "improvement_pct": thesis_improvements(spec),
        "improvement_definition": (
            "rmse_baseline / rmse - 1"
            if spec.improvement == "ratio"
            else "1 - rmse / rmse_baseline"
        ),
    }


def _fmt(x: float | None, spec: str) -> str:
    return "—" if x is None or not math.isfinite(x) else format(x, spec)


def render_table(summary: dict[str, Any], spec: Scenario, title: str, n_seeds: int) -> Table:
    """Measured statistics (``spec.stats``, seed mean ± sd) of each row with the thesis's
    numbers on the line below, the RMSE improvement over the baseline in the thesis's
    definition, seeds better than the baseline, detection precision and recall."""
    spread = n_seeds > 1
    how = "base / x - 1" if spec.improvement == "ratio" else "1 - x / base"
    table = Table(
        title=title,
        caption=f"e = z_ref - z; vs {spec.baseline}: RMSE improvement {how} (the thesis's "
        f"definition); better: seeds with a lower RMSE than {spec.baseline}",
    )
    table.add_column("controller", justify="left")
    for stat in spec.stats:
        header = escape(f"{STAT_HEADERS[stat]} [m]") + (" mean ± sd" if spread else "")
        table.add_column(header, justify="right")
    for col in (f"vs {spec.baseline}", "better", "precision", "recall", "ep. prec.", "ep. rec."):
        table.add_column(col, justify="right")
    thesis_imp = thesis_improvements(spec)
    for key, e in summary.items():
        cells = [e["label"]]
        for stat in spec.stats:
            value = _fmt(e[stat], "+.4f" if stat == "mean_error" else ".4f")
            if spread:
                value += f" ± {_fmt(e[f'{stat}_stats']['std'], '.4f')}"
            cells.append(value)
        imp = e.get("improvement_pct")
        cells += [
            "—" if imp is None else f"{_fmt(imp, '+.1f')} %",
            "—" if "better_seeds" not in e else f"{e['better_seeds']}/{n_seeds}",
            _fmt(e["precision"], ".2f"),
            _fmt(e["recall"], ".2f"),
            _fmt(e["episode_precision"], ".2f"),
            _fmt(e["episode_recall"], ".2f"),
        ]
        table.add_row(*cells)
        if key in spec.thesis:
            t_imp = thesis_imp.get(key)
            table.add_row(
                f"  thesis {spec.thesis_source}",
                *(_fmt(spec.thesis[key].get(stat), "+.4f" if stat == "mean_error" else ".4f")
                  for stat in spec.stats),
                "—" if t_imp is None else f"{t_imp:+.1f} %", "", "", "", "", "",
                style="dim",
            )  # fmt: skip
    return table
