"""Accuracy against command smoothness of the bebop-hover rows, in-process (lock-step, seeded:
the same numbers on a busy machine), issue 23.

For every row (and ``inner_model`` with each ``--smooth`` lag): the RMSE of z_ref - true z
from the scenario's ``rmse_from_s`` (seed mean), its reduction against PD and FTC 1, and the
quality of the v_z command sent over the same window (``gcs.record.command_quality``, the
law's command through the guard's 0.5 m/s clamp): total variation per second and its ratio to
PD's, time at the clamp, RMS above the inner loop's bandwidth.

``--vehicle reduced_z``: the thesis's z model (``gcs sim bebop-hover``); ``rigid_body``: the
6-DOF SITL vehicle flying ``gcs fly``'s plan (``gcs sim bebop-hover --vehicle rigid_body``;
vision = true height + noise, no SLAM, no link).

Usage: python benchmarks/bench_smoothness.py [--seeds 10] [--vehicle reduced_z|rigid_body]
       [--rows pd,ftc1,inner_model,inner_model_smooth,inner_model_l1] [--smooth 0.15,0.3,0.6]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from types import MappingProxyType

import numpy as np

from gcs.record.command_quality import command_quality, inner_loop_bandwidth_hz
from gcs.scenarios import ControllerSpec, Scenario, bebop_hover
from lab.sim.runner import run_scenario

CLAMP_M_S = 0.5  # safety.max_vz_m_s (config.yaml)


def with_lags(spec: Scenario, lags_s: list[float]) -> tuple[Scenario, list[str]]:
    """``spec`` plus an ``inner_model`` row per injection lag; the new rows' names."""
    base = spec.controllers["inner_model"]
    rows = dict(spec.controllers)
    names = []
    for lag in lags_s:
        name = f"smooth_{lag:g}s"
        params = MappingProxyType({**base.params, "smooth_s": lag})
        rows[name] = ControllerSpec(
            "inner_model", params, name, base.detector, base.detector_params
        )
        names.append(name)
    return dataclasses.replace(spec, controllers=MappingProxyType(rows)), names


def score_row(spec: Scenario, row: str, seeds: range, bandwidth_hz: float) -> dict[str, float]:
    """Seed means of RMSE [m], TV [m/s per s], clamp time [s] and HF RMS [m/s] of one row."""
    out = []
    for seed in seeds:
        r = run_scenario(spec, row, seed=seed)
        t = r.series["t"]
        w = t >= spec.rmse_from_s
        vz = np.clip(r.series["vz_cmd"][w], -CLAMP_M_S, CLAMP_M_S)
        q = command_quality(t[w], vz, CLAMP_M_S, bandwidth_hz)
        out.append((r.metrics.rmse_m, q.tv_m_s2, q.clamp_s, q.hf_rms_m_s))
    rmse, tv, clamp, hf = np.mean(out, axis=0)
    return {"rmse": rmse, "tv": tv, "clamp_s": clamp, "hf": hf}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--vehicle", choices=("reduced_z", "rigid_body"), default="reduced_z")
    ap.add_argument("--rows", default="pd,ftc1,inner_model,inner_model_smooth,inner_model_l1")
    ap.add_argument("--smooth", default="", help="extra inner_model lags [s], comma-separated")
    a = ap.parse_args()
    spec = bebop_hover()
    if a.vehicle == "rigid_body":
        from lab.sim.rigid_twin import fly_twin  # the fly mission's modules: only here

        spec = fly_twin(spec, None, None)
    lags = [float(x) for x in a.smooth.split(",") if x.strip()]
    spec, extra = with_lags(spec, lags)
    rows = [r.strip() for r in a.rows.split(",") if r.strip()] + extra
    bandwidth = inner_loop_bandwidth_hz(10.0, 10.0)  # config.yaml's inner loop
    print(f"{spec.name}, seeds 0-{a.seeds - 1}, RMSE and command from {spec.rmse_from_s:g} s")
    head = (
        f"{'row':22s} {'RMSE [m]':>9s} {'vs pd':>7s} {'vs ftc1':>7s} {'TV':>7s} {'x pd':>5s} "
        f"{'clamp s':>7s} {'hf m/s':>7s} {'wall s':>6s}"
    )
    print(head + "\n" + "-" * len(head))
    scores: dict[str, dict[str, float]] = {}
    for row in rows:
        t0 = time.monotonic()
        s = scores[row] = score_row(spec, row, range(a.seeds), bandwidth)
        pd_, ftc1 = scores.get("pd"), scores.get("ftc1")
        vs_pd = f"{100 * (s['rmse'] / pd_['rmse'] - 1):+.0f}%" if pd_ else "-"
        vs_ftc1 = f"{100 * (s['rmse'] / ftc1['rmse'] - 1):+.0f}%" if ftc1 else "-"
        x_pd = f"{s['tv'] / pd_['tv']:.2f}" if pd_ else "-"
        print(
            f"{row:22s} {s['rmse']:9.4f} {vs_pd:>7s} {vs_ftc1:>7s} {s['tv']:7.3f} {x_pd:>5s} "
            f"{s['clamp_s']:7.2f} {s['hf']:7.4f} {time.monotonic() - t0:6.1f}",
            flush=True,
        )
    print(
        "vs pd / vs ftc1: RMSE change against the row's; TV: total variation of the sent v_z "
        "[m/s per s], x pd its ratio to PD's; clamp s: time at the 0.5 m/s clamp (seed mean); "
        f"hf: v_z RMS above the inner loop's {bandwidth:.2f} Hz bandwidth"
    )


if __name__ == "__main__":
    main()
