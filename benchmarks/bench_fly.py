"""Closed-loop benchmark of ``gcs fly`` on the built-in SITL (issue 4's numbers).

Flies the bebop-hover mission over loopback UDP for every seed and controller row (each row
is one of ``gcs.scenarios.bebop_hover``'s: pd / ftc1 / ftc2 with the thesis's detector,
ftc1_kf and inner_model the product's), then prints one table:

- RMSE of z_ref - truth_z in the fly window (from 3 s after the step, ``FlightPlan``) and
  in a settled window (from ``--settled-after`` s after the step, where PD's own step
  response has decayed below 3 mm), seed mean +- sd, and the reduction 1 - x / pd of the
  means (the thesis's ratio pd / x - 1 in brackets), with seeds better than PD;
- detection against the SITL's fault truth (ALT_DELTA, |delta| >= 0.05 m), pooled over all
  flights of the row: per sample and per episode (definitions in ``gcs.record.run_metrics``);
- command quality (``gcs.record.command_quality``, over the RMSE window): total variation of
  the sent v_z per second (seed mean, and its ratio to PD's), time at the guard's clamp
  (seed mean) and the command's RMS above the inner loop's bandwidth (seed mean);
- SLAM: ATE (m and % of the path), altitude RMSE, median time of one ``track`` call and the
  frame rate it allows; frame-to-setpoint latency: median of the per-flight medians, and the
  largest per-flight 95th percentile.

Usage: python benchmarks/bench_fly.py [--seeds 10] [--controllers pd,ftc1,inner_model]
       [--speed 2] [--hold 30] [--out runs/bench_fly] [--json bench_fly.json]
       [--gcs-latency-ms 15]

``--gcs-latency-ms``: pace the SITL by the ground station (``clock.gcs_latency_s``,
``sitl.pacing``): on a busy machine the flights slow down instead of flying with the extra
latency (the latency columns are then wall time, not what the vehicle saw).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from core.settings import load_settings
from gcs.app.flight_data import FlightPlan
from gcs.app.fly import FlyRequest, fly_once
from gcs.record.run_metrics import episode_scores
from gcs.scenarios import EPISODE_THRESHOLD_M


def flight_record(result: dict[str, Any], settled_after_s: float) -> dict[str, Any]:
    """The fly JSON entry plus what the flight CSV gives: the settled-window RMSE and the
    detection counts for pooling."""
    rec = dict(result)
    csv = Path(result["files"]["csv"])
    df = pd.read_csv(csv) if csv.is_file() and csv.stat().st_size > 0 else pd.DataFrame()
    if df.empty or not {"t", "z_ref", "truth_z", "delta_true", "fault_flag"} <= set(df):
        rec.update(rmse_settled=math.nan, counts=None)
        return rec
    low = df["z_ref"] < df["z_ref"].iloc[0] - 1e-6
    step_t = float(df["t"][low].iloc[0]) if low.any() else math.inf
    window = df[df["t"] >= step_t + settled_after_s]
    err = (window["z_ref"] - window["truth_z"]).dropna()
    rec["rmse_settled"] = float(np.sqrt(np.mean(err**2))) if len(err) else math.nan
    ok = df["delta_true"].notna()
    present = (df["delta_true"][ok].abs() >= EPISODE_THRESHOLD_M).to_numpy()
    flagged = (df["fault_flag"][ok] > 0.5).to_numpy()
    ep_p, ep_r, n_faults, n_flags = episode_scores(flagged, present)
    rec["counts"] = {
        "tp": int(np.sum(flagged & present)),
        "flagged": int(flagged.sum()),
        "present": int(present.sum()),
        "fault_episodes": n_faults,
        "hit_fault_episodes": 0 if math.isnan(ep_r) else round(ep_r * n_faults),
        "flag_episodes": n_flags,
        "true_flag_episodes": 0 if math.isnan(ep_p) else round(ep_p * n_flags),
    }
    return rec


def _ratio(num: float, den: float) -> float:
    return num / den if den else math.nan


def _finite(values: list[Any]) -> np.ndarray:
    arr = np.array([math.nan if v is None else float(v) for v in values])
    return arr[np.isfinite(arr)]


def _mean_sd(values: list[Any]) -> tuple[float, float]:
    arr = _finite(values)
    if arr.size == 0:
        return math.nan, math.nan
    return float(arr.mean()), float(arr.std(ddof=1)) if arr.size > 1 else 0.0


def _stat(fn: Any, values: list[Any]) -> float:
    """``fn`` of the finite values, NaN when there are none (every flight failed)."""
    arr = _finite(values)
    return float(fn(arr)) if arr.size else math.nan


def summarize(flights: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per controller row: RMSE statistics, pooled detection scores, SLAM and latency."""
    rows: dict[str, dict[str, Any]] = {}
    for name in dict.fromkeys(f["controller"] for f in flights):
        fs = [f for f in flights if f["controller"] == name]
        c = [f["counts"] for f in fs if f.get("counts")]
        tot = {k: sum(x[k] for x in c) for k in c[0]} if c else {}
        rmse, rmse_sd = _mean_sd([f.get("rmse") for f in fs])
        settled, settled_sd = _mean_sd([f.get("rmse_settled") for f in fs])
        ate = _finite([f.get("slam_ate") for f in fs])
        ate_pct = 100.0 * _finite([f.get("slam_ate_fraction") for f in fs])
        track_ms = _finite([f.get("slam_track_median_ms") for f in fs])
        rows[name] = {
            "flights": len(fs),
            "landed": sum(bool(f.get("landed")) for f in fs),
            "seeds": [f["seed"] for f in fs],
            "rmse": rmse,
            "rmse_sd": rmse_sd,
            "rmse_settled": settled,
            "rmse_settled_sd": settled_sd,
            "precision": _ratio(tot.get("tp", 0), tot.get("flagged", 0)),
            "recall": _ratio(tot.get("tp", 0), tot.get("present", 0)),
            "episode_precision": _ratio(
                tot.get("true_flag_episodes", 0), tot.get("flag_episodes", 0)
            ),
            "episode_recall": _ratio(
                tot.get("hit_fault_episodes", 0), tot.get("fault_episodes", 0)
            ),
            "fault_episodes": tot.get("fault_episodes", 0),
            "cmd_tv_m_s2": _mean_sd([f.get("cmd_tv_m_s2") for f in fs])[0],
            "cmd_clamp_s": _mean_sd([f.get("cmd_clamp_s") for f in fs])[0],
            "cmd_hf_rms_m_s": _mean_sd([f.get("cmd_hf_rms_m_s") for f in fs])[0],
            "slam_ate_m": float(np.mean(ate)) if ate.size else math.nan,
            "slam_ate_pct": float(np.mean(ate_pct)) if ate_pct.size else math.nan,
            "slam_z_rmse_m": _stat(np.mean, [f.get("slam_z_rmse") for f in fs]),
            "slam_track_ms": float(np.median(track_ms)) if track_ms.size else math.nan,
            "latency_median_ms": _stat(np.median, [f.get("median_latency_ms") for f in fs]),
            "latency_p95_ms": _stat(np.max, [f.get("p95_latency_ms") for f in fs]),
        }
    base = rows.get("pd")
    by_seed = {(f["controller"], f["seed"]): f for f in flights}
    for name, r in rows.items():
        if base is None or name == "pd":
            continue
        r["cmd_tv_vs_pd"] = _ratio(r["cmd_tv_m_s2"], base["cmd_tv_m_s2"])
        for key in ("rmse", "rmse_settled"):
            r[f"{key}_reduction_pct"] = 100.0 * (1.0 - r[key] / base[key])
            r[f"{key}_thesis_ratio_pct"] = 100.0 * (base[key] / r[key] - 1.0)
            pairs = [
                (by_seed[(name, s)].get(key), by_seed[("pd", s)].get(key))
                for s in r["seeds"]
                if ("pd", s) in by_seed
            ]
            r[f"{key}_better_seeds"] = sum(
                a is not None and b is not None and a < b for a, b in pairs
            )
    return rows


def render(rows: dict[str, dict[str, Any]], settled_after_s: float) -> str:
    def f(x: Any, spec: str) -> str:
        return "-" if x is None or not math.isfinite(x) else format(x, spec)

    head = (
        f"{'row':8s} {'n':>3s} {'RMSE +3s [m]':>16s} {'vs pd':>16s} {'better':>6s} "
        f"{f'RMSE +{settled_after_s:g}s [m]':>16s} {'vs pd':>16s} {'better':>6s} "
        f"{'P':>5s} {'R':>5s} {'epP':>5s} {'epR':>5s} {'eps':>4s} "
        f"{'TV':>6s} {'xPD':>5s} {'clamp s':>7s} {'hf m/s':>7s} "
        f"{'ATE m':>7s} {'ATE %':>6s} {'z m':>7s} {'track ms':>8s} {'fps':>5s} "
        f"{'lat med':>7s} {'lat p95':>7s}"
    )
    lines = [head, "-" * len(head)]
    for name, r in rows.items():

        def vs(key: str, r: dict[str, Any] = r) -> str:
            red = r.get(f"{key}_reduction_pct")
            if red is None:
                return "-"
            return f"{f(red, '+.1f')}% ({f(r[f'{key}_thesis_ratio_pct'], '+.0f')}%)"

        def better(key: str, r: dict[str, Any] = r) -> str:
            b = r.get(f"{key}_better_seeds")
            return "-" if b is None else f"{b}/{r['flights']}"

        fps = 1e3 / r["slam_track_ms"] if r["slam_track_ms"] > 0 else math.nan
        lines.append(
            f"{name:8s} {r['flights']:3d} "
            f"{f(r['rmse'], '.4f') + ' ± ' + f(r['rmse_sd'], '.4f'):>16s} {vs('rmse'):>16s} "
            f"{better('rmse'):>6s} "
            f"{f(r['rmse_settled'], '.4f') + ' ± ' + f(r['rmse_settled_sd'], '.4f'):>16s} "
            f"{vs('rmse_settled'):>16s} {better('rmse_settled'):>6s} "
            f"{f(r['precision'], '.2f'):>5s} {f(r['recall'], '.2f'):>5s} "
            f"{f(r['episode_precision'], '.2f'):>5s} {f(r['episode_recall'], '.2f'):>5s} "
            f"{r['fault_episodes']:4d} "
            f"{f(r['cmd_tv_m_s2'], '.3f'):>6s} {f(r.get('cmd_tv_vs_pd', 1.0), '.2f'):>5s} "
            f"{f(r['cmd_clamp_s'], '.2f'):>7s} {f(r['cmd_hf_rms_m_s'], '.4f'):>7s} "
            f"{f(r['slam_ate_m'], '.4f'):>7s} {f(r['slam_ate_pct'], '.2f'):>6s} "
            f"{f(r['slam_z_rmse_m'], '.4f'):>7s} {f(r['slam_track_ms'], '.1f'):>8s} "
            f"{f(fps, '.0f'):>5s} {f(r['latency_median_ms'], '.1f'):>7s} "
            f"{f(r['latency_p95_ms'], '.1f'):>7s}"
        )
    lines.append(
        "vs pd: reduction 1 - x/pd of the seed means (thesis ratio pd/x - 1); P/R: per-sample "
        "precision/recall, epP/epR per episode, pooled over the row's flights; eps: fault "
        "episodes (|delta| >= 0.05 m); TV: sent v_z total variation [m/s per s], xPD its "
        "ratio to pd's; clamp s: time at the guard's v_z clamp; hf: v_z RMS above the inner "
        "loop's bandwidth; track ms: median SLAM track call; latency: frame "
        "complete -> setpoint sent [ms]"
    )
    return "\n".join(lines)


def _jsonable(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_jsonable(v) for v in x]
    return x


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--controllers", default="pd,ftc1,inner_model")
    ap.add_argument("--speed", type=float, default=2.0, help="SITL speed factor")
    ap.add_argument("--hold", type=float, default=30.0, help="hold at 0.48 m [s]")
    ap.add_argument("--settled-after", type=float, default=8.0, help="[s] after the step")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_fly"))
    ap.add_argument("--json", type=Path, default=Path("bench_fly.json"))
    ap.add_argument("--gcs-latency-ms", type=float, default=None, help="pace the SITL")
    args = ap.parse_args()
    latency_s = None if args.gcs_latency_ms is None else args.gcs_latency_ms / 1e3
    settings = load_settings(
        overrides={
            "clock.speed_factor": args.speed,
            "scenario.duration_s": args.hold,
            "rerun.mode": "off",
            "link.heartbeat_timeout_s": 30.0,  # the SITL starts slowly on a loaded machine
            "clock.gcs_latency_s": latency_s,
        }
    )
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    flights: list[dict[str, Any]] = []
    t0 = time.monotonic()
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        for c in controllers:
            result = asyncio.run(fly_once(settings, FlyRequest(c, seed), args.out / f"{c}-s{seed}"))
            rec = flight_record(result, args.settled_after)
            rec.pop("events", None)
            flights.append(rec)
            print(
                f"[{time.monotonic() - t0:6.0f} s] {c:8s} seed {seed:3d}: rmse {rec.get('rmse')} "
                f"settled {rec['rmse_settled']:.4f} TV {rec.get('cmd_tv_m_s2')} "
                f"landed {rec.get('landed')} "
                f"P {rec.get('precision')} R {rec.get('recall')} {rec.get('error') or ''}",
                flush=True,
            )
            record = {
                "settings": {
                    "speed_factor": args.speed,
                    "gcs_latency_s": latency_s,
                    "hold_s": args.hold,
                    "rmse_after_step_s": FlightPlan().rmse_after_step_s,
                    "settled_after_step_s": args.settled_after,
                    "truth_threshold_m": EPISODE_THRESHOLD_M,
                },
                "summary": summarize(flights),
                "flights": flights,
            }
            args.json.write_text(json.dumps(_jsonable(record), indent=2) + "\n", encoding="utf-8")
    print(render(summarize(flights), args.settled_after))
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
