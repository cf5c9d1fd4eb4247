"""A short markdown report with PNG plots of one or more flights (matplotlib, no display)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


@dataclass(frozen=True, slots=True)
class FlightSeries:
    """Time series of one flight for plotting (arrays of equal length, SI, z up)."""

    label: str
    t_s: np.ndarray
    columns: Mapping[str, np.ndarray]
    metrics: Mapping[str, float | int | bool | str] = field(default_factory=dict)


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return "n/a" if math.isnan(value) else f"{value:.4f}"
    return str(value)


def _plot_flight(series: FlightSeries, path: Path) -> None:
    cols = series.columns
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for name, style in (("z_ref", "k--"), ("alt", "r-"), ("z_vision", "b-"), ("truth_z", "g-")):
        if name in cols:
            axes[0].plot(series.t_s, cols[name], style, lw=1, label=name)
    axes[0].set_ylabel("altitude [m]")
    axes[0].legend(loc="upper right", fontsize=8)
    if "delta_true" in cols:
        axes[1].plot(series.t_s, cols["delta_true"], "m-", lw=1, label="true fault delta")
    if "fault_flag" in cols:
        axes[1].fill_between(
            series.t_s,
            0,
            np.nan_to_num(cols["fault_flag"]) * 0.1,
            color="orange",
            alpha=0.4,
            step="post",
            label="fault flag (x0.1)",
        )
    axes[1].set_ylabel("fault [m]")
    axes[1].legend(loc="upper right", fontsize=8)
    if "vz_cmd" in cols:
        axes[2].plot(series.t_s, cols["vz_cmd"], "k-", lw=1, label="vz_cmd")
    axes[2].set_ylabel("command [m/s]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right", fontsize=8)
    fig.suptitle(series.label)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_report(
    path: Path, title: str, flights: Sequence[FlightSeries], notes: Sequence[str] = ()
) -> Path:
    """Write ``path`` (markdown) and one PNG per flight beside it; returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = sorted({k for f in flights for k in f.metrics})
    lines = [f"# {title}", ""]
    if keys:
        lines += ["| flight | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
        for f in flights:
            lines.append(
                f"| {f.label} | " + " | ".join(_fmt(f.metrics.get(k, "")) for k in keys) + " |"
            )
        lines.append("")
    for f in flights:
        png = path.with_name(f"{path.stem}-{f.label}.png")
        _plot_flight(f, png)
        lines += [f"## {f.label}", "", f"![{f.label}]({png.name})", ""]
    lines += [f"- {n}" for n in notes]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
