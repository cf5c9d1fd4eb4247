"""Where the ``inner_model`` command's roughness comes from on the SITL (issue 23).

Flies one ``gcs fly`` bebop-hover flight of an inner_model row (``--params`` JSON on top of the
row's, e.g. ``'{"smooth_band_m_s": 0}'``) and records the law's state after every step (the
plugin's ``update`` is wrapped here, nothing in the law changes): the fault displacement
estimate D and its two increments (the model mismatch (v_model - y_i) dt and the pull to the
Kalman delta), the delay the bank chose, the injection c and the PD part. Then prints, over
the RMSE window (from 3 s after the step):

- the total variation (TV, sum |dv| per second) of the command, of c and of the PD part;
- the delay bank's switches, the anchor's share, the outer step's spacing (vision jitter);
- y_i against the true vertical speed (is it y_i noise?) and the band powers of the model
  mismatch and of d/dt of the true fault (is it the vehicle's real motion?);
- an open-loop replay of the recorded D through other injections (lag, two-stage lag, rate
  limit, play, ``inner_model_l1``'s play on the whole command): TV of (recorded PD part + c)
  and RMS of the deficit D - injected.

Usage: python benchmarks/bench_inner_model_parts.py [--row inner_model_smooth] [--seed 1]
       [--params '{}'] [--gcs-latency-ms 15] [--out runs/inner_model_parts]
"""

from __future__ import annotations

import argparse
import asyncio
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import signal

from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once
from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers.inner_model import InnerModelFTC

BANDS_HZ = ((0.0, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 4.0), (4.0, 8.0))


def record_parts(overrides: dict[str, Any]) -> list[dict[str, float]]:
    """Wrap ``InnerModelFTC`` so every smoothed instance takes ``overrides`` and logs a row
    per step; the rows (filled during the flight)."""
    rows: list[dict[str, float]] = []
    init, update = InnerModelFTC.__init__, InnerModelFTC.update

    def wrapped_init(self: InnerModelFTC, **kw: Any) -> None:
        init(self, **{**kw, **overrides})

    def wrapped_update(
        self: InnerModelFTC, meas: AltitudeMeasurements, ref: Reference, detection: Detection
    ) -> float:
        t0, d0, inj0 = self._t_s, self.effect_m, self._injected_m
        w = update(self, meas, ref, detection)
        dt = 0.0 if t0 is None else max(0.0, meas.t_s - t0)
        v_model = self.bank.models[self.bank.best].v_m_s
        mismatch = (v_model - meas.y_i_m_s) * dt
        c = (self._injected_m - inj0) / dt if dt > 0 else 0.0
        rows.append(
            {
                "t": meas.t_s,
                "dt": dt,
                "y_i": meas.y_i_m_s,
                "y_v": meas.y_v_m,
                "v_model": v_model,
                "D": self.effect_m,
                "mismatch_inc": mismatch,
                "anchor_inc": self.effect_m - d0 - mismatch,
                "delay": self.bank.delay_s,
                "fault": float(detection.fault),
                "c": c,
                "pd": w - c,
                "w": w,
            }
        )
        return w

    InnerModelFTC.__init__ = wrapped_init  # type: ignore[method-assign, assignment]
    InnerModelFTC.update = wrapped_update  # type: ignore[method-assign]
    return rows


def tv(x: np.ndarray, duration_s: float) -> float:
    return float(np.sum(np.abs(np.diff(x)))) / duration_s


def band_powers(x: np.ndarray, fs: float) -> str:
    f, p = signal.welch(x, fs=fs, nperseg=min(128, len(x)))
    return " ".join(
        f"{np.trapezoid(p[(f >= a) & (f < b)], f[(f >= a) & (f < b)]):8.1e}" for a, b in BANDS_HZ
    )


def replay(
    t: np.ndarray, d: np.ndarray, lag_s: float, stages: int = 1, rate: float = 0.0,
    band: float = 0.0, max_comp: float = 0.8, pd_part: np.ndarray | None = None,
    command_band: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """c and the deficit D - injected of an injection following the recorded D: ``stages``
    first-order lags of lag_s / stages, then a rate limit ``rate`` [m/s^2] and a play ``band``
    [m/s] on c (0: none), clipped to +-max_comp; with ``command_band`` > 0 also
    ``inner_model_l1``'s play on the whole command c + ``pd_part`` (the held-back part
    charged to c, so carried in the deficit)."""
    goals = np.full(stages - 1, d[0])
    injected, c_prev, w_prev = d[0], 0.0, 0.0
    cs, deficit = np.zeros(len(t)), np.zeros(len(t))
    tau = lag_s / stages
    for k in range(1, len(t)):
        h = t[k] - t[k - 1]
        goal = d[k]
        for s in range(stages - 1):
            goals[s] += (goal - goals[s]) * min(1.0, h / tau)
            goal = goals[s]
        c = (goal - injected) / max(h, tau)
        if rate > 0.0:
            c = min(max(c, c_prev - rate * h), c_prev + rate * h)
        c = min(max(c_prev, c - band), c + band)
        c = max(-max_comp, min(max_comp, c))
        if command_band > 0.0 and pd_part is not None:
            w = min(max(w_prev, c + pd_part[k] - command_band), c + pd_part[k] + command_band)
            c, w_prev = w - pd_part[k], w
        injected += c * h
        c_prev, cs[k], deficit[k] = c, c, d[k] - injected
    return cs, deficit


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--row", default="inner_model_smooth")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--params", default="{}", help="inner_model parameters to override, JSON")
    ap.add_argument("--gcs-latency-ms", type=float, default=15.0, help="pace the SITL")
    ap.add_argument("--out", type=Path, default=Path("runs/inner_model_parts"))
    a = ap.parse_args()
    rows = record_parts(json.loads(a.params))
    settings = load_settings(
        overrides={
            "clock.speed_factor": 2.0,
            "scenario.duration_s": 30.0,
            "rerun.mode": "off",
            "link.heartbeat_timeout_s": 30.0,
            "clock.gcs_latency_s": a.gcs_latency_ms / 1e3,
        }
    )
    out = a.out / f"{a.row}-s{a.seed}"
    r = asyncio.run(fly_once(settings, FlyRequest(a.row, a.seed), out))
    print(
        f"{a.row} seed {a.seed}: RMSE {r.get('rmse')} TV {r.get('cmd_tv_m_s2')} "
        f"clamp {r.get('cmd_clamp_s')} s {r.get('error') or ''}"
    )
    parts = pd.DataFrame(rows)
    parts.to_csv(out / "parts.csv", index=False)
    flight = pd.read_csv(out / "flight.csv")
    step = float(flight["t"][flight["z_ref"] < flight["z_ref"].iloc[0] - 1e-6].iloc[0])
    w = parts[parts["t"] >= step + 3.0].reset_index(drop=True)
    fw = flight[flight["t"] >= step + 3.0]
    span = float(w["t"].iloc[-1] - w["t"].iloc[0])
    fs = 1.0 / float(w["dt"].median())
    print(
        f"window {span:.1f} s, {len(w)} steps, step spacing median {w['dt'].median():.3f} s "
        f"(10-90 % {w['dt'].quantile(0.1):.3f}-{w['dt'].quantile(0.9):.3f})"
    )
    print(
        f"TV [m/s per s]: command {tv(w['w'].to_numpy(), span):.3f}, "
        f"c {tv(w['c'].to_numpy(), span):.3f}, PD part {tv(w['pd'].to_numpy(), span):.3f}"
    )
    print(
        f"delay bank: {int((w['delay'].diff().fillna(0) != 0).sum())} switches, delays "
        f"{sorted(set(np.round(w['delay'], 3)))} s; D's increments as rates, RMS: mismatch "
        f"{(w['mismatch_inc'] / w['dt']).std():.4f}, "
        f"anchor {(w['anchor_inc'] / w['dt']).std():.4f} m/s"
    )
    noise = fw["vz"] - fw["truth_vz"]
    mismatch_rate = (w["mismatch_inc"] / w["dt"]).to_numpy()
    print(f"y_i - true vz: RMS {noise.std():.4f} m/s; model mismatch RMS {mismatch_rate.std():.4f}")
    bands = " ".join(f"{f'{lo:g}-{hi:g} Hz':>8s}" for lo, hi in BANDS_HZ)
    ddelta = np.gradient(fw["delta_true"].to_numpy(), fw["t"].to_numpy())
    print(f"band power [(m/s)^2]         {bands}")
    print(f"  model mismatch (v_model-y_i) {band_powers(mismatch_rate, fs)}")
    print(f"  d/dt true fault              {band_powers(ddelta, fs)}")
    print(f"  y_i - true vz                {band_powers(noise.to_numpy(), fs)}")
    t, d, pd_part = parts["t"].to_numpy(), parts["D"].to_numpy(), parts["pd"].to_numpy()
    win = t >= step + 3.0
    print("open-loop replay of the recorded D (PD part as flown):")
    for lag, stages, rate, band, command_band in (
        (0.35, 1, 0.0, 0.0, 0.0), (0.5, 1, 0.0, 0.0, 0.0), (0.5, 2, 0.0, 0.0, 0.0),
        (0.35, 1, 0.5, 0.0, 0.0), (0.3, 1, 0.0, 0.02, 0.0), (0.35, 1, 0.0, 0.01, 0.0),
        (0.35, 1, 0.0, 0.02, 0.0), (0.15, 1, 0.0, 0.0, 0.07), (0.2, 1, 0.0, 0.0, 0.06),
        (0.3, 1, 0.0, 0.0, 0.04), (0.1, 1, 0.0, 0.0, 0.07),
    ):  # fmt: skip
        c, deficit = replay(t, d, lag, stages, rate, band, pd_part=pd_part,
                            command_band=command_band)  # fmt: skip
        print(
            f"  lag {lag:.2f} s x{stages} rate limit {rate:g} play {band:g} "
            f"command play {command_band:g}: TV "
            f"{tv((pd_part + c)[win], span):.3f}, deficit RMS "
            f"{np.sqrt(np.mean(deficit[win] ** 2)):.4f} m"
        )


if __name__ == "__main__":
    main()
