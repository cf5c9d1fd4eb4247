"""Table-pass benchmark (issue 7's numbers): ``gcs fly --scenario table-pass`` over loopback UDP
on the built-in SITL (SLAM on the downward camera, CNN / FoE on the forward camera, the range
jump over the table), next to the in-process 6-DOF run of the same law (vision = true height
+ 5 mm noise, no link) as the baseline measured in the same run.

For every case (thesis 5.3: 0.3 m gap at 0.7 m; 6.3: a 1 m table under a 1.5 m flight), law
and seed: height error z_ref - true z over the table (RMSE and peak), the climb above the
flight height, the dip after the table, SLAM's ATE over and past the table (m and % of that
path), the share of table time the gate was on, the landing, pass / FAIL against issue
15's targets (climb < 0.15 m, exit dip < 0.1 m, ATE <= 2 %), and the GCS's worst handling lag:
how far behind the vehicle's clock its telemetry was handled (from the .tlog: handling wall
time vs ATTITUDE time_boot_ms, both from their first sample; a stalled GCS sends its commands
that late too). Prints the seed means (+- sd) per case and law.

Usage: python benchmarks/bench_table_pass.py [--cases 5.3 6.3] [--laws uncorrected pd
       ftc-residual ftc-cnn] [--seeds 2] [--speed 1] [--out runs/bench_table_pass]
       [--json table_pass.json] [--gcs-latency-ms 15] [--camera-rate-hz 30]

``--gcs-latency-ms``: pace the SITL by the ground station (``clock.gcs_latency_s``,
``sitl.pacing``; the latency column is then wall time, not what the vehicle saw).
``--camera-rate-hz``: the cameras' frame rate (``camera.rate_hz``, 15 Hz by default): the outer
loop steps on each downward frame, so it is also the rate at which a jump can be acted on.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from pymavlink import mavutil

from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once
from gcs.app.scenario_flights import FLY_TABLE_X0_M
from gcs.ge_vision.table_cases import CASES
from lab.ge_vision.table_pass import run_table_pass

KEYS = (
    *("rmse", "max_error", "climb_m", "exit_dip_m", "gate_fraction", "slam_ate_table_fraction"),
    "cmd_after_edge_tv_m_s2",
    "after_edge_reversal_tv_m_s2",
    "first_react_vz_m_s",
)
TARGETS = {"climb_m": 0.15, "exit_dip_m": 0.1, "slam_ate_table_fraction": 0.02}
"""Issue 15's targets per flight: climb < 0.15 m, exit dip < 0.1 m, SLAM ATE over and past the
table <= 2 % of that path."""
MARGIN_TARGETS = {"climb_m": 0.10, "exit_dip_m": 0.08}
"""Issue 23's (with margin): climb < 0.10 m, exit dip < 0.08 m."""


def verdict(flight: dict[str, Any], targets: dict[str, float] = TARGETS) -> str:
    """'pass' or 'FAIL (...)' naming the missed ``targets`` of one flight."""
    missed = []
    for key, limit in targets.items():
        v = flight.get(key)
        ok = v is not None and math.isfinite(v) and (v <= limit if "ate" in key else v < limit)
        if not ok:
            missed.append(key)
    return "pass" if not missed else f"FAIL ({', '.join(missed)})"


def mean_sd(values: list[float | None]) -> tuple[float, float]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], float)
    if not len(v):
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0


def fmt(flight: dict[str, Any], key: str, spec: str = ".3f") -> str:
    v = flight.get(key)
    return "-" if v is None or not math.isfinite(v) else f"{v:{spec}}"


def reversal_tv_m_s2(t_s: np.ndarray, vz_m_s: np.ndarray) -> float:
    """Total variation of ``vz_m_s`` [m/s] over ``t_s`` [s] beyond one rise to its largest
    magnitude and one fall to its last value, per second [m/s per s]: what is left when the
    release at the far edge (0 -> +1 m/s -> 0, monotone on each side) is taken out, i.e. the
    command's reversals (nan for fewer than 2 rows)."""
    if len(t_s) < 2 or not t_s[-1] > t_s[0]:
        return math.nan
    peak = vz_m_s[int(np.argmax(np.abs(vz_m_s)))]
    monotone = abs(peak - vz_m_s[0]) + abs(vz_m_s[-1] - peak)
    return float(np.sum(np.abs(np.diff(vz_m_s))) - monotone) / float(t_s[-1] - t_s[0])


def after_edge_reversals(csv: Path, x1_m: float) -> float:
    """:func:`reversal_tv_m_s2` of the sent v_z of the flight log ``csv`` past x = ``x1_m``."""
    df = pd.read_csv(csv)
    after = df[df["x"] > x1_m]
    return reversal_tv_m_s2(after["t"].to_numpy(float), after["vz_cmd"].to_numpy(float))


REACT_M_S = 0.3
"""A step whose v_z command exceeds this [m/s] in magnitude reacts to the near edge's jump."""


def first_reaction_vz(csv: Path, x0_m: float) -> float:
    """y_i [m/s] of the flight log ``csv`` at the first step within 0.4 m past the table's near
    edge ``x0_m`` whose command reacts (|v_z cmd| > REACT_M_S): how fast the vehicle was
    already climbing when the outer loop first acted on the jump (nan if none did)."""
    df = pd.read_csv(csv)
    near = df[(df["x"] > x0_m - 0.2) & (df["x"] < x0_m + 0.4) & (df["vz_cmd"].abs() > REACT_M_S)]
    return float(near["vz"].iloc[0]) if len(near) else math.nan


def handling_lag_s(tlog: Path) -> float:
    """Worst lag [s] of the GCS's handling of ATTITUDE behind the vehicle clock in ``tlog``."""
    conn = mavutil.mavlink_connection(str(tlog), dialect="common")
    offset, worst = None, 0.0
    while (msg := conn.recv_match(type="ATTITUDE")) is not None:
        lag = conn._timestamp - msg.time_boot_ms / 1e3
        offset = lag if offset is None else offset
        worst = max(worst, lag - offset)
    return worst


def in_process(case: str, law: str, seed: int) -> dict[str, float]:
    c = dataclasses.replace(CASES[case], table_x0_m=FLY_TABLE_X0_M)
    r = run_table_pass(c, law, seed)
    return {
        "rmse": r.rmse_m,
        "max_error": r.peak_m,
        "climb_m": r.climb_m,
        "exit_dip_m": r.exit_dip_m,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", default=["5.3", "6.3"])
    p.add_argument("--laws", nargs="+", default=["uncorrected", "pd", "ftc-residual", "ftc-cnn"])
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--speed", type=float, default=1.0, help="SITL speed factor")
    p.add_argument("--out", type=Path, default=Path("runs/bench_table_pass"))
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--gcs-latency-ms", type=float, default=None, help="pace the SITL")
    p.add_argument("--camera-rate-hz", type=float, default=None, help="camera.rate_hz")
    a = p.parse_args()
    camera = {} if a.camera_rate_hz is None else {"camera.rate_hz": a.camera_rate_hz}
    settings = load_settings(
        overrides={
            "clock.speed_factor": a.speed,
            "rerun.mode": "off",
            "link.heartbeat_timeout_s": 30.0,
            "clock.gcs_latency_s": None if a.gcs_latency_ms is None else a.gcs_latency_ms / 1e3,
            **camera,
        }
    )
    flights: list[dict[str, Any]] = []
    for case in a.cases:
        for law in a.laws:
            for seed in range(a.seeds):
                req = FlyRequest(law, seed, scenario="table-pass", case=case)
                r = asyncio.run(fly_once(settings, req, a.out / f"{case}-{law}-s{seed}"))
                r["case"], r["in_process"] = case, in_process(case, law, seed)
                tlog = r.get("files", {}).get("tlog")
                r["handling_lag_s"] = handling_lag_s(Path(tlog)) if tlog else None
                csv = r.get("files", {}).get("csv")
                table = dataclasses.replace(CASES[case], table_x0_m=FLY_TABLE_X0_M).table
                if csv:
                    r["after_edge_reversal_tv_m_s2"] = after_edge_reversals(Path(csv), table.x1_m)
                    r["first_react_vz_m_s"] = first_reaction_vz(Path(csv), table.x0_m)
                flights.append(r)
                print(
                    f"{case} {law:16s} s{seed}: RMSE {fmt(r, 'rmse')} climb {fmt(r, 'climb_m')} "
                    f"exit dip {fmt(r, 'exit_dip_m')} SLAM ATE {fmt(r, 'slam_ate_table_m')} m = "
                    f"{100 * (r.get('slam_ate_table_fraction') or math.nan):.1f} % of "
                    f"{fmt(r, 'slam_path_table_m', '.2f')} m; landed {r.get('landed')}; "
                    f"handling lag max {fmt(r, 'handling_lag_s', '.2f')} s; y_i at the first "
                    f"reacting step {fmt(r, 'first_react_vz_m_s')} m/s; v_z TV after the "
                    f"edge {fmt(r, 'cmd_after_edge_tv_m_s2')} (reversals "
                    f"{fmt(r, 'after_edge_reversal_tv_m_s2')}) m/s per s: {verdict(r)}, "
                    f"margin {verdict(r, MARGIN_TARGETS)} {r.get('error') or ''}",
                    flush=True,
                )
    head = (
        f"{'case':4s} {'law':16s} {'n':>2s} {'RMSE [m]':>15s} {'peak [m]':>15s} "
        f"{'climb [m]':>15s} {'exit dip [m]':>15s} {'ATE %':>5s} {'gated':>5s} {'landed':>6s} "
        f"{'pass':>4s} {'mrgn':>4s} {'TV aft':>6s} {'rev':>5s} {'lat ms':>6s} | "
        f"{'in-process RMSE / peak / climb / dip':>36s}"
    )
    print("\n" + head + "\n" + "-" * len(head))
    rows = []
    for case in a.cases:
        for law in a.laws:
            fs = [f for f in flights if f["case"] == case and f["controller"] == law]
            stats = {k: mean_sd([f.get(k) for f in fs]) for k in KEYS}
            ref = {k: mean_sd([f["in_process"][k] for f in fs])[0] for k in fs[0]["in_process"]}
            lat = mean_sd([f.get("median_latency_ms") for f in fs])[0]
            landed = sum(bool(f.get("landed")) for f in fs)
            passed = sum(verdict(f) == "pass" for f in fs)
            margin = sum(verdict(f, MARGIN_TARGETS) == "pass" for f in fs)
            rows.append(
                {
                    "case": case,
                    "law": law,
                    **stats,
                    "in_process": ref,
                    "landed": landed,
                    "passed": passed,
                    "passed_margin": margin,
                }
            )

            def ms(k: str, spec: str, stats: dict = stats) -> str:
                m, s = stats[k]
                return "-" if not math.isfinite(m) else f"{m:{spec}} ± {s:{spec}}"

            print(
                f"{case:4s} {law:16s} {len(fs):2d} {ms('rmse', '.3f'):>15s} "
                f"{ms('max_error', '.3f'):>15s} {ms('climb_m', '.3f'):>15s} "
                f"{ms('exit_dip_m', '.3f'):>15s} "
                f"{100 * stats['slam_ate_table_fraction'][0]:5.1f} "
                f"{stats['gate_fraction'][0]:5.2f} {landed:>3d}/{len(fs):<2d} "
                f"{passed:>2d}/{len(fs):<1d} {margin:>2d}/{len(fs):<1d} "
                f"{stats['cmd_after_edge_tv_m_s2'][0]:6.3f} "
                f"{stats['after_edge_reversal_tv_m_s2'][0]:5.3f} {lat:6.1f} | "
                f"{ref['rmse']:10.3f} {ref['max_error']:7.3f} {ref['climb_m']:7.3f} "
                f"{ref['exit_dip_m']:7.3f}"
            )
    print(
        "error = z_ref - true z over the table; climb: highest true z over the table minus the "
        "flight height; exit dip: flight height minus the lowest z after the table; ATE %: "
        "SLAM's ATE from the table's near edge to the end of the hold over that true path; "
        "gated: share of table rows with the gate on; pass: flights meeting climb < 0.15 m, "
        "exit dip < 0.1 m and ATE <= 2 %; mrgn: climb < 0.10 m and exit dip < 0.08 m "
        "(issue 23); TV aft: sent v_z total variation after the far edge [m/s per s], rev: "
        "the part of it beyond one rise and fall (the release), i.e. reversals; lat: "
        "median frame-to-setpoint latency"
    )
    if a.json is not None:
        a.json.write_text(json.dumps({"rows": rows, "flights": flights}, indent=2, default=str))
        print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
