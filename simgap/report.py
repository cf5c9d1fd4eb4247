"""The diagnosis as files: markdown report, PNG plots and JSON.

Plots: ``heatmap.png`` (mean residual per z/R x vertical-speed bin, one panel per channel),
``overlay.png`` (the gap series of the test logs before and after the winning effect(s)),
``ranking.png`` (weights of the ranked effects with their test closure).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from simgap.pipeline import GapReport, to_json
from simgap.where import VZ_EDGES_M_S, Z_OVER_R_EDGES, gap_series

TOP_RANKED = 12


def write_json(report: GapReport, path: str | Path) -> None:
    Path(path).write_text(json.dumps(to_json(report), indent=2), encoding="utf-8")


def _fmt(x: float, digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "inf" if x is not None and x > 0 else "-"
    return f"{x:.{digits}g}"


def _params(fit: dict[str, Any]) -> str:
    parts = []
    for k, v in fit["params"].items():
        lo, hi = fit["ci95"].get(k, [None, None])
        ci = f" [{_fmt(lo)}, {_fmt(hi)}]" if lo is not None and hi is not None and lo != hi else ""
        parts.append(f"{k}={_fmt(v, 4)}{ci}")
    return ", ".join(parts)


def _stochastic_lines(s: dict[str, Any] | None) -> list[str]:
    """The random altimeter fault process: fitted plugin, episode statistics, closure."""
    if s is None:
        return []
    p = s["plugin"]["params"]
    w = s["wasserstein_m"]
    word = "recognised" if s["recognised"] else "episodes found but not recognised"
    if s["time_scheduled"]:
        p_s = s["schedule_p_value"]
        word += (
            f"; onsets aligned in flight time across flights beyond what the fitted random "
            f"process gives on the same heights (p={p_s:.2g}): a time-scheduled fault, not "
            "this plugin"
        )
    lines = [
        f"- random altimeter faults ({word}): `stochastic_ge` rate_hz={p['rate_hz']:.3g}, "
        f"magnitude_m={p['magnitude_m']:.3g}, zone/full z/(4r)={p['zone_z_over_r']:.3g}/"
        f"{p['full_z_over_r']:.3g}, duration {p['min_duration_s']:.2g}-{p['max_duration_s']:.2g}"
        f" s; {s['episodes_train']} train / {s['episodes_test']} test episodes; grows near the "
        f"ground: {'yes' if s['height_dependent'] else 'not shown'} (LR p={s['lr_p_value']:.2g})",
        f"  - in distribution (Wasserstein, test logs): {_fmt(w['before'])} -> "
        f"{_fmt(w['after'])} m (floor of the process itself {_fmt(w['floor'])} m), closure "
        f"{100 * s['closure']:.0f} %, of the removable part "
        f"{100 * s['closure_of_removable']:.0f} %",
        "",
        "  | z/R | free s | onsets | rate 1/s | mean peak m | mean dur s | W before | W after |",
        "  |---|---|---|---|---|---|---|---|",
    ]
    for b in s["bands"]:
        lo, hi = b["z_over_R"]
        lines.append(
            f"  | {lo:g}..{_fmt(hi)} | {b['exposure_s']:.0f} | {b['onsets']} | "
            f"{b['onset_rate_hz']:.2f} | {b['mean_peak_m']:.3f} | {b['mean_duration_s']:.1f} | "
            f"{_fmt(b['w_before_m'])} | {_fmt(b['w_after_m'])} |"
        )
    return [*lines, ""]


def markdown(report: GapReport, plots: dict[str, str] | None = None) -> str:
    """The report text (plots referenced by file name)."""
    j = to_json(report)
    v = j["verdict"]
    veh, frame = report.vehicle, report.vehicle.airframe
    lines = ["# Sim-to-real gap diagnosis", ""]
    lines += [
        f"- train logs: {', '.join(report.train)}",
        f"- test logs: {', '.join(report.test)}",
        f"- vehicle: {frame.mass_kg:g} kg, rotor radius r = {frame.rotor_radius_m:g} m, arm "
        f"{frame.arm_length_m:g} m, {frame.n_rotors} rotors; simulator GE model "
        f"`{veh.ground_effect}`, motor lag {frame.motor_time_constant_s:g} s "
        "(z/R below uses R = r)",
    ]
    if report.thrust is not None:
        t = report.thrust
        how = (
            "given"
            if t.given
            else f"estimated from {t.n_samples} samples at z/r >= {t.min_z_over_r:g}"
        )
        lines.append(
            f"- thrust map: T_max = {t.max_thrust_n:.3f} N "
            f"(95 % {t.ci95_n[0]:.3f}..{t.ci95_n[1]:.3f}), "
            f"hover thrust_cmd = {t.hover_thrust_cmd:.3f} ({how})"
        )
        if t.per_flight_n:
            per = ", ".join(f"{k} {v:.2f}" for k, v in t.per_flight_n.items())
            lines.append(
                f"  - the flights' own far-from-ground maps differ (Cochran's Q p = "
                f"{t.heterogeneity_p:.2g}): each flight's residual uses its own T_max [N]: {per}"
            )
    lines += ["", "## Verdict", ""]
    if v["status"] == "no_gap":
        lines.append("No channel holds a significant gap: the simulator matches these logs.")
    else:
        lines.append(
            f"**{v['family']}** (`{v['effect']}`) on the **{v['channel']}** channel: "
            f"{v['status']}, closure on the test logs {100 * v['closure_test']:.0f} %."
        )
        for c in v["unexplained_channels"]:
            cw = j["channels"][c]
            lines.append(
                f"- **{c}**: significant gap (RMS {_fmt(cw['gap_rms'])} {cw['unit']}, z/R band "
                f"{cw['z_over_R_band'] or '-'}, {len(cw['windows'])} window(s)) that no effect "
                "of the library explains"
            )
        for f in v["combination"]:
            lines.append(
                f"- `{f['effect']}` ({f['family']}, {f['channel']}): "
                f"gap {_fmt(f['gap_before'])} -> "
                f"{_fmt(f['gap_after'])}, closure {100 * f['closure_test']:.0f} %; {_params(f)}"
            )
            if f["shares_of_closure"]:
                shares = ", ".join(
                    f"{m} {100 * x:.0f} %"
                    for m, x in zip(f["members"], f["shares_of_closure"], strict=True)
                )
                lines.append(f"  - share of the closure: {shares}")
        lines += _stochastic_lines(v["stochastic"])
        lines += [f"- why: {r}" for r in v["reasons"]]
        for b in j["effect_bands"]:
            lines.append(
                f"- effect band of `{b['effect']}` ({b['channel']}): z/R "
                f"{b['z_over_R_band'] or '-'} (changes the prediction by more than the noise "
                f"floor where the gap is significant); worse outside it: "
                f"{b['worse_outside'] or 'nowhere'}"
            )
    w = j["where"]
    lines += ["", "## Where", ""]
    lines.append(
        f"Gap held by channel **{w['channel'] or '-'}**, z/R band {w['z_over_R_band'] or '-'}"
        f"{' (of the hold samples, |vz| < 0.1 m/s)' if w['band_at_hold'] else ''}, "
        f"{len(w['windows'])} flagged window(s)."
    )
    lines += [
        "",
        "| channel | unit | gap RMS | significant | z/R band | windows |",
        "|---|---|---|---|---|---|",
    ]
    for name, c in j["channels"].items():
        lines.append(
            f"| {name} | {c['unit']} | {_fmt(c['gap_rms'])} | {c['significant']} | "
            f"{c['z_over_R_band'] or '-'} | {len(c['windows'])} |"
        )
    main = report.main_where
    if main is not None:
        lines += ["", f"Residual of {main.channel} by z/R (block-bootstrap SE, Bonferroni p):", ""]
        lines += ["| z/R | n | mean | SE | p | flagged |", "|---|---|---|---|---|---|"]
        for b in main.z_bins:
            lines.append(
                f"| {b.label} | {b.n} | {_fmt(b.mean)} | {_fmt(b.se)} | {_fmt(b.p_value)} | "
                f"{'yes' if b.significant else ''} |"
            )
        if w["windows_detail"]:
            shown = ", ".join(
                f"{d['log']} {d['t0']:.1f}-{d['t1']:.1f} s" for d in w["windows_detail"][:10]
            )
            lines += ["", f"Windows: {shown}" + (" ..." if len(w["windows_detail"]) > 10 else "")]
    lines += ["", "## Which", ""]
    lines += [
        "| effect | family | channel | weight | dIC | closure_test | parameters (95 % CI) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in j["ranking"][:TOP_RANKED]:
        lines.append(
            f"| {r['effect']} | {r['family']} | {r['channel']} | {r['weight']:.3f} | "
            f"{r['delta_ic']:.1f} | {100 * r['closure_test']:.0f} % | {_params(r)} |"
        )
    lines += ["", "## How much (test logs, per z/R band)", ""]
    lines += ["| channel | z/R | before | after |", "|---|---|---|---|"]
    for c, bands in j["how_much"].items():
        for b in bands:
            lo, hi = b["z_over_R"]
            lines.append(f"| {c} | {lo:g}..{_fmt(hi)} | {_fmt(b['before'])} | {_fmt(b['after'])} |")
    if plots:
        lines += ["", "## Plots", ""]
        lines += [f"![{k}]({p})" for k, p in plots.items()]
    notes = list(report.notes) + [f"{k}: {v}" for k, v in report.library.skipped.items()]
    if notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    lines += [
        "",
        "Method: residual channels kept apart (dynamics / altimeter / vision); bins and windows "
        "tested against a moving-block bootstrap; candidates fitted on the train logs "
        "(least squares), scored on the test logs; weights are Akaike weights with a prior "
        "uniform over families; explained >= 80 % closure, partial >= 50 %.",
    ]
    return "\n".join(lines) + "\n"


def plot_heatmap(report: GapReport, path: Path) -> None:
    names = list(report.channels_test)
    fig, axes = plt.subplots(1, len(names), figsize=(4.5 * len(names), 3.4), squeeze=False)
    zr_edges = np.array([e for e in Z_OVER_R_EDGES if math.isfinite(e)] + [32.0])
    vz_edges = np.clip(np.array(VZ_EDGES_M_S), -1.0, 1.0)
    r = report.vehicle.airframe.rotor_radius_m
    for ax, name in zip(axes[0], names, strict=True):
        chs = report.channels_test[name]
        zr = np.concatenate([c.height_m for c in chs]) / r
        vz = np.clip(np.concatenate([c.vz_m_s for c in chs]), -0.99, 0.99)
        res = np.concatenate([gap_series(c) for c in chs])
        total, _, _ = np.histogram2d(zr, vz, [zr_edges, vz_edges], weights=res)
        count, _, _ = np.histogram2d(zr, vz, [zr_edges, vz_edges])
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        lim = np.nanmax(np.abs(mean)) if np.isfinite(mean).any() else 1.0
        im = ax.pcolormesh(
            np.arange(len(zr_edges)), vz_edges, mean.T, cmap="coolwarm", vmin=-lim, vmax=lim
        )
        ax.set_xticks(np.arange(len(zr_edges)), [f"{e:g}" for e in zr_edges], fontsize=7)
        ax.set_xlabel("z/R (R = rotor radius)")
        ax.set_ylabel("vz [m/s]")
        ax.set_title(f"{name} residual [{chs[0].unit}]")
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_overlay(report: GapReport, path: Path) -> None:
    v = report.diagnosis.verdict
    channel = v.channel or next(iter(report.channels_test))
    chs = report.channels_test[channel]
    fit = next((f for f in v.combination if f.channel == channel), None)
    fig, axes = plt.subplots(len(chs), 1, figsize=(9, 2.4 * len(chs)), squeeze=False)
    for i, (ax, ch) in enumerate(zip(axes[:, 0], chs, strict=True)):
        window = fit.window_s if fit is not None else 1.0
        ax.plot(ch.t, gap_series(ch, None, window), label="before (nominal simulator)", lw=1.0)
        if fit is not None:
            after = gap_series(ch, fit.residual_after[i], window)
            ax.plot(ch.t, after, label=f"after + {fit.effect}", lw=1.0)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(f"{channel} [{ch.unit}]")
        ax.set_title(ch.log, fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_ranking(report: GapReport, path: Path) -> None:
    ranked = report.diagnosis.ranking[:TOP_RANKED]
    labels = [f"{r.fit.effect} ({r.fit.channel})" for r in ranked]
    weights = [r.weight for r in ranked]
    fig, ax = plt.subplots(figsize=(7, 0.35 * len(ranked) + 1.2))
    y = np.arange(len(ranked))[::-1]
    ax.barh(y, weights, color="tab:blue")
    for yi, r in zip(y, ranked, strict=True):
        ax.text(
            min(r.weight, 0.8) + 0.02,
            yi,
            f"closure {100 * r.fit.closure_test:.0f} %",
            va="center",
            fontsize=7,
        )
    ax.set_yticks(y, labels, fontsize=7)
    ax.set_xlim(0, 1.0)
    ax.set_xlabel("weight (Akaike, family-uniform prior)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(report: GapReport, out_dir: str | Path) -> Path:
    """Write report.md, the PNG plots and report.json into ``out_dir``; returns report.md."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plots = {
        "residual vs z/R": "heatmap.png",
        "before/after": "overlay.png",
        "ranking": "ranking.png",
    }
    plot_heatmap(report, out / plots["residual vs z/R"])
    plot_overlay(report, out / plots["before/after"])
    plot_ranking(report, out / plots["ranking"])
    write_json(report, out / "report.json")
    md = out / "report.md"
    md.write_text(markdown(report, plots), encoding="utf-8")
    return md
