"""A campaign's summary beside its table: ``summary.csv``, a rich table, and the plots
``rmse_by_controller.png`` (spread over seeds and grid points) and ``rmse_vs_<param>.png`` for
every numeric grid parameter (mean +- sd per controller)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
from rich.table import Table

from lab.campaign.worker import INPUT_COLUMNS, METRIC_COLUMNS, TIMING_COLUMNS


def grid_columns(df: pd.DataFrame) -> list[str]:
    """The input columns that come from the grid (neither fixed inputs nor results)."""
    known = set(INPUT_COLUMNS) | set(METRIC_COLUMNS) | set(TIMING_COLUMNS)
    return [c for c in df.columns if c not in known]


def summarize(df: pd.DataFrame) -> pd.DataFrame:
    """Per scenario, grid point and controller: runs, RMSE mean/sd/min/max, mean max |e|,
    detection precision/recall (means where defined), mean effort, lowest height."""
    keys = ["scenario", *grid_columns(df), "controller"]
    g = df.groupby(keys, sort=False, dropna=False)
    out = g.agg(
        runs=("rmse_m", "size"),
        rmse_mean=("rmse_m", "mean"),
        rmse_sd=("rmse_m", "std"),
        rmse_min=("rmse_m", "min"),
        rmse_max=("rmse_m", "max"),
        max_abs_error_mean=("max_abs_error_m", "mean"),
        precision=("precision", "mean"),
        recall=("recall", "mean"),
        episode_recall=("episode_recall", "mean"),
        effort_rms_mean=("effort_rms_m_s", "mean"),
        min_height=("min_height_m", "min"),
    )
    return out.reset_index()


def _fmt(x: object, spec: str = ".4f") -> str:
    if isinstance(x, float):
        return "—" if math.isnan(x) else format(x, spec)
    return str(x)


def render(summary: pd.DataFrame, title: str) -> Table:
    table = Table(title=title, caption="e = z_ref - z in metres; RMSE mean ± sd over seeds")
    grid = [c for c in summary.columns if c not in _SUMMARY_VALUES and c != "controller"]
    for col in [*grid, "controller"]:
        table.add_column(col)
    for col in ("runs", "RMSE [m]", "min..max", "max|e|", "prec.", "recall", "effort"):
        table.add_column(col, justify="right")
    for _, r in summary.iterrows():
        table.add_row(
            *(_fmt(r[c], "g") for c in grid),
            str(r["controller"]),
            str(r["runs"]),
            f"{_fmt(r['rmse_mean'])} ± {_fmt(r['rmse_sd'])}",
            f"{_fmt(r['rmse_min'])}..{_fmt(r['rmse_max'])}",
            _fmt(r["max_abs_error_mean"]),
            _fmt(r["precision"], ".2f"),
            _fmt(r["recall"], ".2f"),
            _fmt(r["effort_rms_mean"], ".3f"),
        )
    return table


_SUMMARY_VALUES = {
    "runs", "rmse_mean", "rmse_sd", "rmse_min", "rmse_max", "max_abs_error_mean",
    "precision", "recall", "episode_recall", "effort_rms_mean", "min_height",
}  # fmt: skip


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def plot_rmse_by_controller(df: pd.DataFrame, path: Path) -> Path:
    """One panel per scenario: RMSE box plot per controller with every run as a dot."""
    scenarios = list(dict.fromkeys(df["scenario"]))
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 4), squeeze=False)
    for ax, sc in zip(axes[0], scenarios, strict=True):
        sub = df[df["scenario"] == sc]
        names = list(dict.fromkeys(sub["controller"]))
        data = [sub.loc[sub["controller"] == c, "rmse_m"].to_numpy() for c in names]
        ax.boxplot(data, tick_labels=names, showmeans=True)
        for i, d in enumerate(data, start=1):
            ax.plot([i] * len(d), d, ".", alpha=0.4, color="tab:blue")
        ax.set_title(sc)
        ax.set_ylabel("RMSE [m]")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_rmse_vs(df: pd.DataFrame, column: str, path: Path) -> Path:
    """One panel per scenario: mean RMSE +- sd against ``column``, one line per controller
    (averaged over seeds and the other grid parameters)."""
    scenarios = list(dict.fromkeys(df["scenario"]))
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 4), squeeze=False)
    for ax, sc in zip(axes[0], scenarios, strict=True):
        sub = df[df["scenario"] == sc]
        for ctrl in dict.fromkeys(sub["controller"]):
            g = sub[sub["controller"] == ctrl].groupby(column)["rmse_m"]
            mean, sd = g.mean(), g.std().fillna(0.0)
            ax.plot(mean.index, mean.to_numpy(), "o-", label=ctrl)
            ax.fill_between(mean.index, (mean - sd).to_numpy(), (mean + sd).to_numpy(), alpha=0.2)
        ax.set_title(sc)
        ax.set_xlabel(column)
        ax.set_ylabel("RMSE [m]")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_summary(df: pd.DataFrame, out_dir: Path) -> tuple[pd.DataFrame, list[Path]]:
    """summary.csv and the plots in ``out_dir``; returns the summary and the files written."""
    summary = summarize(df)
    csv = out_dir / "summary.csv"
    summary.to_csv(csv, index=False)
    files = [csv, plot_rmse_by_controller(df, out_dir / "rmse_by_controller.png")]
    for col in grid_columns(df):
        if pd.api.types.is_numeric_dtype(df[col]) and df[col].nunique() > 1:
            files.append(plot_rmse_vs(df, col, out_dir / f"rmse_vs_{_safe(col)}.png"))
    return summary, files
